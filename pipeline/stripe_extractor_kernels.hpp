#pragma once
// Private to lscan_pipeline: the sub-pixel step of StripeExtractor for the kStrongest policy, eight
// image lines at a time (one float lane per line). The body (stripe_extractor_kernels.inc) is
// compiled twice: for the x86-64 baseline (stripe_extractor.cpp) and with -mavx2
// (stripe_extractor_avx2.cpp, called only when the CPU has AVX2). It uses only the compiler's
// vector operations (no FMA, no library calls), so both give bit-identical results.
//
// Per line with a coarse peak p (the first maximum of the line, value m), the window w[j] =
// I(p - H + j), j = 0 .. 2H, is read once (H = window_half); with c = H:
//   - width: the full width at half maximum, crossings interpolated linearly (as refine());
//   - saturated: pixels >= saturation_level inside the FWHM run (when m >= saturation_level);
//   - centroid: sums of w = max(0, I - threshold) and w * j over j = -hw .. hw around c;
//   - Steger: r'(x), r''(x) at x = c - 1, c, c + 1 from the symmetric halves of the sampled
//     Gaussian-derivative kernels, the zero of r' in [c - 1, c] or [c, c + 1] on the cubic Hermite
//     interpolant (one Newton step from the secant root), and a ridge test r'' < 0.
// Lines this fast path does not cover get kLaneScalar and are refined by the scalar code: windows
// crossing the image border, plateaus of 3 or more equal maxima (saturation: the scalar code
// starts from the plateau's middle), and Steger zeros further than one pixel from the peak.

#include <cstddef>
#include <cstdint>
#include <limits>

namespace lscan::pipeline::detail {

inline constexpr int kRefineMaxLanes = 8;
inline constexpr int kRefineMaxWindow = 127;  // 2 * window_half + 1 at most
inline constexpr int kRefineMaxRadius = 24;   // Steger kernel radius at most (ceil(4 * 6))
inline constexpr int kRefineWidthWalk = 10;   // FWHM walk, as refine()

enum RefineLaneStatus : std::uint8_t {
  kLaneOk = 0,
  kLaneFailed = 1,  // no ridge (Steger) or no weight (centroid): kRefineFailed
  kLaneScalar = 2,  // refine with the scalar code
  kLaneNoPeak = 3,  // maximum below min_peak_intensity
};

struct RefineParams {
  const std::uint8_t* data = nullptr;
  std::ptrdiff_t line_step = 0;   // bytes between neighbouring lines
  std::ptrdiff_t along_step = 0;  // bytes between neighbouring pixels of a line
  int along_count = 0;            // pixels per line
  int window_half = 0;            // H: the window is p - H .. p + H
  bool steger = true;             // else gray centroid
  int radius = 0;                 // Steger kernel radius R (<= kRefineMaxRadius, R + 2 <= H)
  float g1[kRefineMaxRadius + 1] = {};  // G'(-k) for k = 0 .. R (odd: G'(k) = -G'(-k))
  float g2[kRefineMaxRadius + 1] = {};  // G''(k) for k = 0 .. R (even)
  int centroid_half = 0;                // hw
  int centroid_threshold = 0;
  int saturation_level = 255;
  int min_peak_intensity = 1;
};

// Outputs per line, arrays of at least `lines` entries. position = peak + num / den.
struct RefineOutputs {
  std::uint8_t* status = nullptr;
  float* num = nullptr;
  float* den = nullptr;
  float* width = nullptr;
  std::uint16_t* saturated = nullptr;
};

// Lines 0 .. lines-1 with their coarse maxima and peak positions.
void refineLinesBaseline(const RefineParams& params, const std::uint8_t* max_value,
                         const std::uint16_t* peak, int lines, const RefineOutputs& out);
void refineLinesAvx2(const RefineParams& params, const std::uint8_t* max_value,
                     const std::uint16_t* peak, int lines, const RefineOutputs& out);

}  // namespace lscan::pipeline::detail
