#include "pipeline/stripe_profile.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <utility>

namespace lscan::pipeline {

void StripeProfile::reset(ScanAxis scan_axis, int lines, int slots) {
  assert(lines >= 0 && slots >= 1);
  axis = scan_axis;
  line_count = lines;
  slots_per_line = slots;
  const std::size_t n = static_cast<std::size_t>(lines) * slots;
  position_px.resize(n);
  width_px.resize(n);
  peak_intensity.resize(n);
  saturated_count.resize(n);
  status.resize(n);
  candidate_count.resize(lines);
  std::fill(status.begin(), status.end(), PointStatus::kNoPeak);
  std::fill(candidate_count.begin(), candidate_count.end(), std::uint8_t{0});
}

int StripeProfile::validCount() const {
  int n = 0;
  for (int l = 0; l < line_count; ++l) n += valid(index(l)) ? 1 : 0;
  return n;
}

void StripeProfile::swapSlots(int i, int j) {
  std::swap(position_px[i], position_px[j]);
  std::swap(width_px[i], width_px[j]);
  std::swap(peak_intensity[i], peak_intensity[j]);
  std::swap(saturated_count[i], saturated_count[j]);
  std::swap(status[i], status[j]);
}

void appendStripeWidths(const StripeProfile& profile, std::vector<double>& widths) {
  for (int line = 0; line < profile.line_count; ++line) {
    const int i = profile.index(line);
    if (profile.valid(i) && !profile.saturated(i) && std::isfinite(profile.width_px[i])) {
      widths.push_back(profile.width_px[i]);
    }
  }
}

}  // namespace lscan::pipeline
