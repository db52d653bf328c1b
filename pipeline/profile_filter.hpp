#pragma once
/// Per-profile filtering of extracted stripe points, in place (statuses change, nothing moves
/// except candidate swaps). Steps, in order:
///  1. gates on every slot: peak intensity, saturation (optional), width (FWHM);
///  2. continuity on slot 0: the points are cut into segments of consecutive lines whose positions
///     step by at most max_step_px. Segments of at least continuity_radius lines are the stripe
///     and kept as they are (no median: this is what makes the filter cheap, and it keeps the true
///     points on both sides of a depth jump). A point of a shorter segment is compared with the
///     median of its neighbours' slot-0 positions (continuity_radius lines each side, points that
///     passed the gates) and removed when it deviates by more than max_deviation_px. When the
///     profile has several candidates per line and a later candidate lies within the threshold,
///     the nearest such candidate is swapped into slot 0 instead ("rescued"). This removes the
///     reflection stripe when the policy picked it: runs of wrong points up to continuity_radius - 1
///     lines long, with the true stripe around them;
///  3. isolated points: the segments of step 2 (after rescues) shorter than min_segment_lines are
///     removed;
///  4. smoothing along the profile: in each segment (as in step 2, after step 3), a slot-0
///     position becomes the mean of the positions within +-smoothing_radius lines, the window
///     shrunk symmetrically near the segment's ends, so a straight stripe stays exactly where it
///     is while per-line noise (speckle, shot noise) drops by about sqrt(2 r + 1).
/// Only slot 0 is used downstream (triangulation); other slots only feed the rescue of step 2.
/// Does not allocate. Cost: O(lines x slots) for the gates, segments and smoothing (a running
/// sum), plus for each point of a short segment only (reflections, stripe ends) a count of its
/// neighbours within max_deviation_px, and a median of up to 2 x continuity_radius values when
/// that count is not a majority. In the usual case (step 2 changes nothing) steps 1 to 4 share one
/// cut into segments, made during the gates' pass; else steps 3 and 4 cut again, as written.

#include "pipeline/stripe_profile.hpp"

namespace lscan::pipeline {

struct ProfileFilterOptions {
  int min_peak_intensity = 40;    ///< gate: brightest pixel of the peak
  bool reject_saturated = false;  ///< gate: drop points with saturated pixels
  double min_width_px = 1.0;      ///< gate: FWHM (a Gaussian stripe has FWHM = 2.355 sigma)
  double max_width_px = 15.0;
  int continuity_radius = 10;  ///< neighbours each side for the median, and the segment length
                               ///< from which a segment is trusted (0: no continuity test)
  int min_continuity_neighbours = 2;  ///< fewer valid neighbours: the point is kept as it is
  double max_deviation_px = 3.0;      ///< allowed distance from the running median
  int min_segment_lines = 5;          ///< shorter segments are removed (1: off)
  double max_step_px = 2.0;  ///< largest position step between neighbours in a segment (> 0)
  int smoothing_radius = 2;  ///< step 4: lines each side of the mean (0: off; at most 16)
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

/// filterProfile done as the steps above read, one pass per step with the segments cut again
/// before each: the same statuses, positions and stats, slower. The reference of the tests.
ProfileFilterStats filterProfileMultiPass(StripeProfile& profile,
                                          const ProfileFilterOptions& options = {});

}  // namespace lscan::pipeline
