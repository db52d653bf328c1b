#pragma once
/// Per-profile filtering of extracted stripe points, in place (statuses change, nothing moves
/// except candidate swaps). Steps, in order:
///  1. gates on every slot: peak intensity, saturation (optional), width (FWHM);
///  2. continuity on slot 0: a point whose position deviates from the median of its neighbours'
///     slot-0 positions (continuity_radius lines each side, points that passed the gates) by more
///     than max_deviation_px is removed. When the profile has several candidates per line and a
///     later candidate lies within the threshold, the nearest such candidate is swapped into slot 0
///     instead ("rescued"). This removes the weaker reflection stripe when the policy picked it;
///  3. isolated points: slot-0 points are cut into segments of consecutive lines whose positions
///     step by at most max_step_px; segments shorter than min_segment_lines are removed.
/// Only slot 0 is used downstream (triangulation); other slots only feed the rescue of step 2.
/// Does not allocate.

#include "pipeline/stripe_profile.hpp"

namespace lscan::pipeline {

struct ProfileFilterOptions {
  int min_peak_intensity = 40;    ///< gate: brightest pixel of the peak
  bool reject_saturated = false;  ///< gate: drop points with saturated pixels
  double min_width_px = 1.0;      ///< gate: FWHM (a Gaussian stripe has FWHM = 2.355 sigma)
  double max_width_px = 15.0;
  int continuity_radius = 10;         ///< neighbours each side for the running median (0: off);
                                      ///< runs of wrong points up to radius - 1 long are removed
  int min_continuity_neighbours = 2;  ///< fewer valid neighbours: the point is kept as it is
  double max_deviation_px = 3.0;      ///< allowed distance from the running median
  int min_segment_lines = 5;          ///< shorter segments are removed (1: off)
  double max_step_px = 2.0;           ///< largest position step between neighbours in a segment
};

/// Counts per reason; points are slot-0 points except for the gates, which count every slot.
struct ProfileFilterStats {
  int input = 0;          ///< valid slot-0 points before filtering
  int kept = 0;           ///< valid slot-0 points after filtering
  int low_intensity = 0;  ///< slots removed by the intensity gate
  int saturated = 0;      ///< slots removed for saturation
  int bad_width = 0;      ///< slots removed by the width gate
  int discontinuous = 0;  ///< slot-0 points removed by continuity
  int rescued = 0;        ///< slot-0 points replaced by a continuous candidate
  int isolated = 0;       ///< slot-0 points removed as short segments
};

ProfileFilterStats filterProfile(StripeProfile& profile, const ProfileFilterOptions& options = {});

}  // namespace lscan::pipeline
