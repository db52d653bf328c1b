#pragma once
/// The stripe points of one frame: at most one point per image line (column or row) in slot 0, and
/// for the keep-all-candidates policy further candidates in slots 1..K-1, best first.
/// Struct of arrays, sized once for an image and reused for every frame (no per-frame allocation).
///
/// Positions follow the pixel convention: the centre of pixel (u, v) is at (u, v). Per column the
/// line is the column u and the position is the sub-pixel row v; per row the line is the row v and
/// the position is the sub-pixel column u.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "pipeline/coarse_peak.hpp"

namespace lscan::pipeline {

/// What became of a slot. Counted per reason by the stages that set them.
enum class PointStatus : std::uint8_t {
  kValid = 0,
  kNoPeak,         ///< no candidate above the extractor's threshold in this slot
  kRefineFailed,   ///< the sub-pixel step found no ridge (e.g. Steger saw no zero crossing)
  kLowIntensity,   ///< removed by the filter's intensity gate
  kSaturated,      ///< removed by the filter because pixels were saturated (when asked to)
  kBadWidth,       ///< removed by the filter's width gate
  kDiscontinuous,  ///< removed: too far from the running median of its neighbours
  kIsolated,       ///< removed: in a segment shorter than the minimum length
};

struct StripeProfile {
  ScanAxis axis = ScanAxis::kPerColumn;
  int line_count = 0;      ///< image columns (per column) or rows (per row)
  int slots_per_line = 1;  ///< K: 1, or the number of candidates kept per line

  // One entry per slot, index line * slots_per_line + k.
  std::vector<double> position_px;             ///< sub-pixel position along the line
  std::vector<float> width_px;                 ///< FWHM of the peak; +inf when wider than ~21 px
  std::vector<std::uint8_t> peak_intensity;    ///< brightest pixel of the peak (the score)
  std::vector<std::uint16_t> saturated_count;  ///< pixels at the saturation level in the peak
  std::vector<PointStatus> status;
  // One entry per line.
  std::vector<std::uint8_t> candidate_count;  ///< candidates found (may exceed K)

  /// Sizes the arrays (allocates only when they grow) and marks every slot kNoPeak.
  void reset(ScanAxis scan_axis, int lines, int slots);

  int index(int line, int k = 0) const { return line * slots_per_line + k; }
  bool valid(int i) const { return status[i] == PointStatus::kValid; }
  bool saturated(int i) const { return saturated_count[i] > 0; }
  /// Image line of slot i.
  int line(int i) const { return i / slots_per_line; }
  /// (u, v) of slot i in pixels.
  Eigen::Vector2d pixel(int i) const {
    const double l = line(i);
    return axis == ScanAxis::kPerColumn ? Eigen::Vector2d(l, position_px[i])
                                        : Eigen::Vector2d(position_px[i], l);
  }
  /// Number of valid slot-0 points.
  int validCount() const;
  /// Swaps the contents of two slots (all fields).
  void swapSlots(int i, int j);
};

/// Widths (FWHM, px) of the valid, unsaturated slot-0 points of `profile` with a finite width,
/// appended to `widths` (to take their median over several frames).
void appendStripeWidths(const StripeProfile& profile, std::vector<double>& widths);

}  // namespace lscan::pipeline
