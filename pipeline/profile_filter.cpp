#include "pipeline/profile_filter.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>

namespace lscan::pipeline {

namespace {

constexpr int kMaxRadius = 64;
constexpr int kMaxSmoothing = 16;
constexpr int kRing = 64;  // a power of two above 2 kMaxSmoothing + 1

// Slot-0 points that passed the gates (kDiscontinuous ones are still neighbours: the decision of
// one line must not depend on the decisions already taken for the lines before it).
bool passedGates(const StripeProfile& profile, int i) {
  return profile.status[i] == PointStatus::kValid ||
         profile.status[i] == PointStatus::kDiscontinuous;
}

/// One past the last line of the segment starting at `start`: consecutive valid slot-0 points whose
/// positions step by at most max_step_px. Returns `start` when slot 0 of `start` is not valid.
int segmentEnd(const StripeProfile& profile, int start, double max_step_px) {
  const int lines = profile.line_count;
  const int k = profile.slots_per_line;
  if (!profile.valid(start * k)) return start;
  double previous = profile.position_px[static_cast<std::size_t>(start * k)];
  int l = start + 1;
  for (; l < lines; ++l) {
    const int i = l * k;
    if (!profile.valid(i)) break;
    const double position = profile.position_px[static_cast<std::size_t>(i)];
    if (std::abs(position - previous) > max_step_px) break;
    previous = position;
  }
  return l;
}

/// Calls f(begin, end) for every segment [begin, end) segmentEnd cuts, in line order. f may change
/// the lines of its own segment (the next segment is cut after it returns).
template <class F>
void forEachSegment(const StripeProfile& profile, double max_step_px, const F& f) {
  for (int start = 0; start < profile.line_count;) {
    const int end = segmentEnd(profile, start, max_step_px);
    if (end == start) {  // no valid point at `start`
      ++start;
      continue;
    }
    f(start, end);
    start = end;
  }
}

/// The median test of line l's slot 0, with the rescue by a later candidate.
void checkContinuity(StripeProfile& profile, int l, int radius, const ProfileFilterOptions& options,
                     ProfileFilterStats& stats) {
  const int lines = profile.line_count;
  const int slots = profile.slots_per_line;
  const int i0 = profile.index(l);
  if (!profile.valid(i0)) return;
  std::array<double, 2 * kMaxRadius> window{};  // only for points of short segments: rare
  int n = 0;
  for (int j = std::max(0, l - radius); j <= std::min(lines - 1, l + radius); ++j) {
    if (j != l && passedGates(profile, profile.index(j)))
      window[n++] = profile.position_px[profile.index(j)];
  }
  if (n == 0 || n < options.min_continuity_neighbours) return;
  // Fast accept, exact: when more than half the neighbours lie within max_deviation_px of the
  // point, so does their median (both middle values for an even count).
  const double p0 = profile.position_px[i0];
  int within = 0;
  for (int j = 0; j < n; ++j) within += std::abs(window[j] - p0) <= options.max_deviation_px;
  if (2 * within > n) return;
  std::nth_element(window.begin(), window.begin() + n / 2, window.begin() + n);
  double median = window[n / 2];
  if (n % 2 == 0)
    median = 0.5 * (median + *std::max_element(window.begin(), window.begin() + n / 2));
  if (std::abs(profile.position_px[i0] - median) <= options.max_deviation_px) return;
  // Nearest later candidate within the threshold, if any.
  int rescue = -1;
  double best = options.max_deviation_px;
  for (int k = 1; k < slots; ++k) {
    const int ik = profile.index(l, k);
    const double d = std::abs(profile.position_px[ik] - median);
    if (profile.valid(ik) && d <= best) {
      best = d;
      rescue = ik;
    }
  }
  if (rescue >= 0) {
    profile.swapSlots(i0, rescue);
    ++stats.rescued;
  } else {
    profile.status[i0] = PointStatus::kDiscontinuous;
    ++stats.discontinuous;
  }
}

/// Step 4 on one segment [begin, end): each position becomes the mean of the original positions
/// within +-h lines, h = min(radius, lines to the segment's ends), so the window is symmetric and
/// a straight stripe is unchanged.
void smoothSegment(StripeProfile& profile, int begin, int end, int radius) {
  static_assert(2 * kMaxSmoothing + 1 < kRing);
  const int k = profile.slots_per_line;
  std::array<double, kRing> past;  // original position of line j at past[j & (kRing - 1)]
  std::array<double, kMaxSmoothing + 1> inverse;
  for (int h = 0; h <= radius; ++h) inverse[static_cast<std::size_t>(h)] = 1.0 / (2 * h + 1);
  double* position = profile.position_px.data();
  const auto store = [&](int l, double value) {
    past[static_cast<std::size_t>(l & (kRing - 1))] = position[l * k];
    position[l * k] = value;
  };
  // Line l's window summed from the original positions; returns the sum, stores the mean.
  const auto smoothFromWindow = [&](int l) {
    const int h = std::min({radius, l - begin, end - 1 - l});
    double window = 0.0;
    for (int j = l - h; j <= l + h; ++j) {
      window += j < l ? past[static_cast<std::size_t>(j & (kRing - 1))] : position[j * k];
    }
    store(l, window * inverse[static_cast<std::size_t>(h)]);
    return window;
  };
  // The lines with a full window (h == radius) are [begin + radius, end - 1 - radius]: the first
  // sums its window, the others update that sum by one line in and one line out.
  const int full_begin = begin + radius, full_last = end - 1 - radius;
  int l = begin;
  for (; l < end && l < full_begin; ++l) smoothFromWindow(l);
  if (l <= full_last) {
    double sum = smoothFromWindow(l++);
    const double inverse_full = inverse[static_cast<std::size_t>(radius)];
    for (; l <= full_last; ++l) {
      sum += position[(l + radius) * k] -
             past[static_cast<std::size_t>((l - radius - 1) & (kRing - 1))];
      store(l, sum * inverse_full);
    }
  }
  for (; l < end; ++l) smoothFromWindow(l);
}

// Whether no slot of a one-slot profile fails a gate (the usual case; branch-free, so the
// compiler vectorises it), so that step 1 changes nothing.
bool passesEveryGate(const StripeProfile& profile, const ProfileFilterOptions& options) {
  const std::size_t n = static_cast<std::size_t>(profile.line_count);
  const PointStatus* status = profile.status.data();
  const std::uint8_t* peak = profile.peak_intensity.data();
  const std::uint16_t* saturated = profile.saturated_count.data();
  const float* width = profile.width_px.data();
  const int min_peak = options.min_peak_intensity;
  const bool reject_saturated = options.reject_saturated;
  const double min_width = options.min_width_px, max_width = options.max_width_px;
  int fails = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const bool fail = (peak[i] < min_peak) | (reject_saturated & (saturated[i] > 0)) |
                      (width[i] < min_width) | (width[i] > max_width);
    fails |= static_cast<int>(fail & (status[i] == PointStatus::kValid));
  }
  return fails == 0;
}

// Step 1 on line l: the gates on every slot, then a good later candidate moved forward when slot 0
// failed.
void gateLine(StripeProfile& profile, int l, const ProfileFilterOptions& options,
              ProfileFilterStats& stats) {
  const int slots = profile.slots_per_line;
  const int i0 = profile.index(l);
  for (int i = i0; i < i0 + slots; ++i) {
    if (!profile.valid(i)) continue;
    if (profile.peak_intensity[i] < options.min_peak_intensity) {
      profile.status[i] = PointStatus::kLowIntensity;
      ++stats.low_intensity;
    } else if (options.reject_saturated && profile.saturated(i)) {
      profile.status[i] = PointStatus::kSaturated;
      ++stats.saturated;
    } else if (profile.width_px[i] < options.min_width_px ||
               profile.width_px[i] > options.max_width_px) {
      profile.status[i] = PointStatus::kBadWidth;
      ++stats.bad_width;
    }
  }
  if (profile.valid(i0)) return;
  for (int k = 1; k < slots; ++k) {
    if (profile.valid(i0 + k)) {
      profile.swapSlots(i0, i0 + k);
      break;
    }
  }
}

// Step 2 on the segments found by segmentEnd.
void checkShortSegments(StripeProfile& profile, int radius, const ProfileFilterOptions& options,
                        ProfileFilterStats& stats) {
  if (radius <= 0) return;
  forEachSegment(profile, options.max_step_px, [&](int start, int end) {
    if (end - start < radius) {
      for (int l = start; l < end; ++l) checkContinuity(profile, l, radius, options, stats);
    }
  });
}

// Steps 3 and 4 with the segments recomputed before each, and the count of kept points.
void finishMultiPass(StripeProfile& profile, const ProfileFilterOptions& options,
                     ProfileFilterStats& stats) {
  const int lines = profile.line_count;
  // 3. Segments shorter than min_segment_lines.
  if (options.min_segment_lines > 1) {
    forEachSegment(profile, options.max_step_px, [&](int start, int end) {
      if (end - start < options.min_segment_lines) {
        for (int l = start; l < end; ++l) profile.status[profile.index(l)] = PointStatus::kIsolated;
        stats.isolated += end - start;
      }
    });
  }

  // 4. Smoothing along the segments.
  const int smoothing = std::min(options.smoothing_radius, kMaxSmoothing);
  if (smoothing > 0) {
    forEachSegment(profile, options.max_step_px,
                   [&](int start, int end) { smoothSegment(profile, start, end, smoothing); });
  }

  for (int l = 0; l < lines; ++l) stats.kept += profile.valid(profile.index(l)) ? 1 : 0;
}

void checkOptions(const ProfileFilterOptions& options) {
  assert(options.continuity_radius >= 0 && options.min_segment_lines >= 1);
  assert(options.max_step_px > 0.0);
  assert(options.smoothing_radius >= 0 && options.smoothing_radius <= kMaxSmoothing);
  static_cast<void>(options);
}

// Segments [begin, end) of consecutive lines, as segmentEnd cuts them.
struct Segment {
  int begin, end;
};
constexpr int kMaxSegments = 512;  // more (a very noisy profile): the multi-pass path

}  // namespace

ProfileFilterStats filterProfileMultiPass(StripeProfile& profile,
                                          const ProfileFilterOptions& options) {
  checkOptions(options);
  ProfileFilterStats stats;
  const int lines = profile.line_count;
  for (int l = 0; l < lines; ++l) stats.input += profile.valid(profile.index(l)) ? 1 : 0;
  for (int l = 0; l < lines; ++l) gateLine(profile, l, options, stats);  // 1.
  checkShortSegments(profile, std::min(options.continuity_radius, kMaxRadius), options, stats);
  finishMultiPass(profile, options, stats);
  return stats;
}

ProfileFilterStats filterProfile(StripeProfile& profile, const ProfileFilterOptions& options) {
  checkOptions(options);
  ProfileFilterStats stats;
  const int lines = profile.line_count;
  const int slots = profile.slots_per_line;

  // Step 1 (skipped when it would change nothing), then the segments of step 2, cut once.
  const bool gates_change_nothing = slots == 1 && passesEveryGate(profile, options);
  if (!gates_change_nothing) {
    for (int l = 0, i0 = 0; l < lines; ++l, i0 += slots) {
      if (profile.valid(i0)) ++stats.input;
      gateLine(profile, l, options, stats);
    }
  }
  std::array<Segment, kMaxSegments> segments;
  int segment_count = 0;
  bool overflow = false;
  int in_segments = 0;  // every valid slot-0 point lies in exactly one segment
  forEachSegment(profile, options.max_step_px, [&](int begin, int end) {
    in_segments += end - begin;
    if (segment_count < kMaxSegments) {
      segments[static_cast<std::size_t>(segment_count++)] = {begin, end};
    } else {
      overflow = true;
    }
  });
  if (gates_change_nothing) stats.input = in_segments;

  // Step 2 on the short segments (their checks change their own lines only, so the segments cut
  // before the checks are the ones the multi-pass path cuts as it goes).
  const int radius = std::min(options.continuity_radius, kMaxRadius);
  if (overflow) {
    checkShortSegments(profile, radius, options, stats);
  } else if (radius > 0) {
    for (int s = 0; s < segment_count; ++s) {
      const Segment& g = segments[static_cast<std::size_t>(s)];
      if (g.end - g.begin >= radius) continue;
      for (int l = g.begin; l < g.end; ++l) checkContinuity(profile, l, radius, options, stats);
    }
  }
  if (overflow || stats.rescued > 0 || stats.discontinuous > 0) {
    finishMultiPass(profile, options, stats);  // step 2 changed the segments: cut them again
    return stats;
  }

  // Steps 3 and 4 on the same segments: removing a short segment leaves the others as they are
  // (its lines become invalid, and a segment already ended before it or starts after it).
  const int smoothing = std::min(options.smoothing_radius, kMaxSmoothing);
  for (int s = 0; s < segment_count; ++s) {
    const Segment& g = segments[static_cast<std::size_t>(s)];
    const int length = g.end - g.begin;
    if (length < options.min_segment_lines) {
      for (int l = g.begin; l < g.end; ++l) profile.status[profile.index(l)] = PointStatus::kIsolated;
      stats.isolated += length;
      continue;
    }
    stats.kept += length;
    if (smoothing > 0) smoothSegment(profile, g.begin, g.end, smoothing);
  }
  return stats;
}

}  // namespace lscan::pipeline
