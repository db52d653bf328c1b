#include "pipeline/profile_filter.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>

namespace lscan::pipeline {

namespace {

constexpr int kMaxRadius = 64;

// Slot-0 points that passed the gates (kDiscontinuous ones are still neighbours: the decision of
// one line must not depend on the decisions already taken for the lines before it).
bool passedGates(const StripeProfile& profile, int i) {
  return profile.status[i] == PointStatus::kValid ||
         profile.status[i] == PointStatus::kDiscontinuous;
}

}  // namespace

ProfileFilterStats filterProfile(StripeProfile& profile, const ProfileFilterOptions& options) {
  assert(options.continuity_radius >= 0 && options.min_segment_lines >= 1);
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

  // 2. Continuity against the running median of the neighbours.
  const int radius = std::min(options.continuity_radius, kMaxRadius);
  std::array<double, 2 * kMaxRadius> window;
  for (int l = 0; l < lines && radius > 0; ++l) {
    const int i0 = profile.index(l);
    if (!profile.valid(i0)) continue;
    int n = 0;
    for (int j = std::max(0, l - radius); j <= std::min(lines - 1, l + radius); ++j) {
      if (j != l && passedGates(profile, profile.index(j)))
        window[n++] = profile.position_px[profile.index(j)];
    }
    if (n < options.min_continuity_neighbours) continue;
    std::nth_element(window.begin(), window.begin() + n / 2, window.begin() + n);
    double median = window[n / 2];
    if (n % 2 == 0)
      median = 0.5 * (median + *std::max_element(window.begin(), window.begin() + n / 2));
    if (std::abs(profile.position_px[i0] - median) <= options.max_deviation_px) continue;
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

  // 3. Segments shorter than min_segment_lines.
  if (options.min_segment_lines > 1) {
    int start = -1;  // first line of the current segment
    for (int l = 0; l <= lines; ++l) {
      const bool ok = l < lines && profile.valid(profile.index(l));
      const bool joins = ok && start >= 0 &&
                         std::abs(profile.position_px[profile.index(l)] -
                                  profile.position_px[profile.index(l - 1)]) <= options.max_step_px;
      if (start >= 0 && !joins) {
        if (l - start < options.min_segment_lines) {
          for (int j = start; j < l; ++j) profile.status[profile.index(j)] = PointStatus::kIsolated;
          stats.isolated += l - start;
        }
        start = -1;
      }
      if (ok && start < 0) start = l;
    }
  }

  for (int l = 0; l < lines; ++l) stats.kept += profile.valid(profile.index(l)) ? 1 : 0;
  return stats;
}

}  // namespace lscan::pipeline
