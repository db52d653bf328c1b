#pragma once
// Private to lscan_pipeline: the sub-pixel step of StripeExtractor for the kStrongest policy, four,
// eight or sixteen image lines at a time (one float lane per line), writing the profile directly.
// The body (stripe_extractor_kernels.inc) is compiled three times: for the x86-64 baseline
// (stripe_extractor.cpp), with -mavx2 (stripe_extractor_avx2.cpp) and with -mavx512f -mavx512bw
// -ffp-contract=off (stripe_extractor_avx512.cpp), the last two called only when the CPU has those
// instruction sets. It uses only the compiler's vector operations (no FMA, no library calls;
// selects pick one of two values exactly), so all give bit-identical results.
//
// Per line with a coarse peak p (the first maximum of the line, value m), the pixels
// w[j] = I(p - A + j), j = 0 .. 2A, are read once (A = reach: what the vector path needs, below
// the scalar path's window_half); with c = A:
//   - width: the full width at half maximum, crossings interpolated linearly (as refine()); the
//     pixels bracketing each crossing are picked during the walk, which stops when every lane's
//     run has ended;
//   - saturated: pixels >= saturation_level inside the FWHM run, counted during the walk;
//   - centroid: sums of w = max(0, I - threshold) and w * j over j = -hw .. hw around c;
//   - Steger: r'(x), r''(x) at x = c - 1, c, c + 1 from the symmetric halves of the sampled
//     Gaussian-derivative kernels, the zero of r' in [c - 1, c] or [c, c + 1] on the cubic Hermite
//     interpolant (one Newton step from the secant root), and a ridge test r'' < 0.
// Lines this fast path does not cover are listed for the scalar code (refine()): windows of
// +-window_half crossing the image border (the scalar path's test, so that a line takes the same
// path whatever A is), plateaus of 3 or more equal maxima (saturation: the scalar code starts
// from the plateau's middle), and Steger zeros further than one pixel from the peak.

#include <cstddef>
#include <cstdint>
#include <limits>

namespace lscan::pipeline::detail {

inline constexpr int kRefineMaxLanes = 16;
inline constexpr int kRefineMaxWindow = 127;  // 2 * window_half + 1 at most
inline constexpr int kRefineMaxRadius = 24;   // Steger kernel radius at most (ceil(4 * 6))
inline constexpr int kRefineWidthWalk = 10;   // FWHM walk, as refine()
inline constexpr int kRefineMaxSpread = 16;   // lanes whose windows start closer are read together

// The PointStatus values the kernel writes (checked against stripe_profile.hpp in
// stripe_extractor.cpp; this header stays free of it so the AVX2 unit instantiates no inline
// function of the library).
inline constexpr std::uint8_t kProfileValid = 0;
inline constexpr std::uint8_t kProfileRefineFailed = 2;

struct RefineParams {
  const std::uint8_t* data = nullptr;
  std::ptrdiff_t line_step = 0;         // bytes between neighbouring lines
  std::ptrdiff_t along_step = 0;        // bytes between neighbouring pixels of a line
  int along_count = 0;                  // pixels per line
  int window_half = 0;                  // H: lines whose p - H .. p + H leave the image go scalar
  int reach = 0;                        // A: pixels read each side of p (<= H)
  bool steger = true;                   // else gray centroid
  int radius = 0;                       // Steger kernel radius R (<= kRefineMaxRadius, R + 1 <= A)
  float g1[kRefineMaxRadius + 1] = {};  // G'(-k) for k = 0 .. R (odd: G'(k) = -G'(-k))
  float g2[kRefineMaxRadius + 1] = {};  // G''(k) for k = 0 .. R (even)
  int centroid_half = 0;                // hw (<= A)
  int centroid_threshold = 0;
  int saturation_level = 255;
  int min_peak_intensity = 1;
};

// The profile's arrays (one slot per line, index = line; `lines` entries each), as
// StripeProfile::reset() left them. Lines without a peak (maximum below min_peak_intensity) keep
// status kNoPeak and candidate_count 0. Every other line gets candidate_count 1 and either its
// point (position = peak + num / den in double, width, intensity, saturated count, status
// kProfileValid), or status kProfileRefineFailed (nothing else written, as refine()), or its
// index in scalar_lines (the caller refines those).
struct RefineOutputs {
  double* position = nullptr;
  float* width = nullptr;
  std::uint8_t* intensity = nullptr;
  std::uint16_t* saturated = nullptr;
  std::uint8_t* status = nullptr;  // PointStatus values
  std::uint8_t* candidate_count = nullptr;
  std::uint16_t* scalar_lines = nullptr;
};

// Lines 0 .. lines-1 with their coarse maxima and peak positions. Returns the number of entries
// written to out.scalar_lines.
int refineLinesBaseline(const RefineParams& params, const std::uint8_t* max_value,
                        const std::uint16_t* peak, int lines, const RefineOutputs& out);
int refineLinesAvx2(const RefineParams& params, const std::uint8_t* max_value,
                    const std::uint16_t* peak, int lines, const RefineOutputs& out);
int refineLinesAvx512(const RefineParams& params, const std::uint8_t* max_value,
                      const std::uint16_t* peak, int lines, const RefineOutputs& out);

}  // namespace lscan::pipeline::detail
