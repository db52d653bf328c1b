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
  const auto original = [&](int j, int l) {  // line j's position before smoothing, at line l
    return j < l ? past[static_cast<std::size_t>(j & (kRing - 1))] : position[j * k];
  };
  double sum = 0.0;  // running sum of the full windows (h == radius)
  bool running = false;
  for (int l = begin; l < end; ++l) {
    const int h = std::min({radius, l - begin, end - 1 - l});
    double value;
    if (h == radius && running) {
      sum += position[(l + h) * k] - past[static_cast<std::size_t>((l - h - 1) & (kRing - 1))];
      value = sum * inverse[static_cast<std::size_t>(h)];
    } else {
      double window = 0.0;
      for (int j = l - h; j <= l + h; ++j) window += original(j, l);
      value = window * inverse[static_cast<std::size_t>(h)];
      if (h == radius) {
        sum = window;
        running = true;
      }
    }
    past[static_cast<std::size_t>(l & (kRing - 1))] = position[l * k];
    position[l * k] = value;
  }
}

}  // namespace

ProfileFilterStats filterProfile(StripeProfile& profile, const ProfileFilterOptions& options) {
  assert(options.continuity_radius >= 0 && options.min_segment_lines >= 1);
  assert(options.max_step_px > 0.0);
  assert(options.smoothing_radius >= 0 && options.smoothing_radius <= kMaxSmoothing);
  ProfileFilterStats stats;
  const int lines = profile.line_count;
  const int slots = profile.slots_per_line;
  for (int l = 0; l < lines; ++l) stats.input += profile.valid(profile.index(l)) ? 1 : 0;

  // 1. Gates on every slot.
  for (int i = 0; i < lines * slots; ++i) {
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
  // A line whose slot 0 failed a gate may still hold a good later candidate: move it forward.
  for (int l = 0; l < lines && slots > 1; ++l) {
    if (profile.valid(profile.index(l))) continue;
    for (int k = 1; k < slots; ++k) {
      if (profile.valid(profile.index(l, k))) {
        profile.swapSlots(profile.index(l), profile.index(l, k));
        break;
      }
    }
  }

  // 2. Continuity: short segments against the median of their neighbours.
  const int radius = std::min(options.continuity_radius, kMaxRadius);
  for (int start = 0; start < lines && radius > 0;) {
    const int end = segmentEnd(profile, start, options.max_step_px);
    if (end == start) {  // no valid point at `start`
      ++start;
      continue;
    }
    if (end - start < radius) {
      for (int l = start; l < end; ++l) checkContinuity(profile, l, radius, options, stats);
    }
    start = end;
  }

  // 3. Segments shorter than min_segment_lines.
  if (options.min_segment_lines > 1) {
    for (int start = 0; start < lines;) {
      const int end = segmentEnd(profile, start, options.max_step_px);
      if (end == start) {
        ++start;
        continue;
      }
      if (end - start < options.min_segment_lines) {
        for (int l = start; l < end; ++l) profile.status[profile.index(l)] = PointStatus::kIsolated;
        stats.isolated += end - start;
      }
      start = end;
    }
  }

  // 4. Smoothing along the segments.
  const int smoothing = std::min(options.smoothing_radius, kMaxSmoothing);
  for (int start = 0; start < lines && smoothing > 0;) {
    const int end = segmentEnd(profile, start, options.max_step_px);
    if (end == start) {
      ++start;
      continue;
    }
    smoothSegment(profile, start, end, smoothing);
    start = end;
  }

  for (int l = 0; l < lines; ++l) stats.kept += profile.valid(profile.index(l)) ? 1 : 0;
  return stats;
}

}  // namespace lscan::pipeline
