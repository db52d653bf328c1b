#include "pipeline/stripe_extractor.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <limits>

#include "pipeline/stripe_extractor_kernels.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace lscan::pipeline {

namespace detail {

// 4 bytes -> 4 floats of the baseline's sub-pixel kernel.
#if defined(__SSE2__)
#define LSCAN_REFINE_LOAD(dst, src)                                                     \
  do {                                                                                  \
    int bytes4_;                                                                        \
    __builtin_memcpy(&bytes4_, (src), sizeof(bytes4_));                                 \
    const __m128i zero4_ = _mm_setzero_si128();                                         \
    const __m128 floats4_ = _mm_cvtepi32_ps(_mm_unpacklo_epi16(                         \
        _mm_unpacklo_epi8(_mm_cvtsi32_si128(bytes4_), zero4_), zero4_));                \
    __builtin_memcpy(&(dst), &floats4_, sizeof(floats4_));                              \
  } while (0)
#else
#define LSCAN_REFINE_LOAD(dst, src)                                                    \
  do {                                                                                 \
    for (int lane4_ = 0; lane4_ < 4; ++lane4_) (dst)[lane4_] = (src)[lane4_];           \
  } while (0)
#endif
// mask ? a : b as bit operations (SSE2 has no blend, and GCC lowers a vector ?: there lane by
// lane). A macro: functions taking vectors would change the ABI between the two translation units.
#define LSCAN_SELECT(mask, a, b)                                              \
  __builtin_bit_cast(RefineV, ((mask) & __builtin_bit_cast(RefineVi, (a))) | \
                                  (~(mask) & __builtin_bit_cast(RefineVi, (b))))
#if defined(__SSE2__)
#define LSCAN_REFINE_MASK(mask) _mm_movemask_ps(__builtin_bit_cast(__m128, (mask)))
#else
#define LSCAN_REFINE_MASK(mask) \
  (((mask)[0] & 1) | ((mask)[1] & 2) | ((mask)[2] & 4) | ((mask)[3] & 8))
#endif
#define LSCAN_REFINE_LINES refineLinesBaseline
#define LSCAN_REFINE_LANES 4
#include "pipeline/stripe_extractor_kernels.inc"

}  // namespace detail

namespace {

constexpr int kMaxCandidates =
    16;                          // candidates examined per line (more are dropped, weakest first)
constexpr int kPlateauHalf = 4;  // plateaus of equal maxima up to 9 px find their middle
constexpr int kWidthWalk = 10;   // FWHM up to ~21 px (wider: reported as about 21 px)
constexpr int kStegerMaxSteps = 2;  // 2-pixel steps Steger may take from the peak to the zero
constexpr int kBufferSize = 128;    // profile samples read around a peak

// 1 / d for d = 0..255 (entry 0 unused): divisions by pixel differences without a division.
constexpr std::array<double, 256> makeReciprocals() {
  std::array<double, 256> r{};
  for (int d = 1; d < 256; ++d) r[d] = 1.0 / d;
  return r;
}
constexpr std::array<double, 256> kReciprocal = makeReciprocals();

// Pixels of one image line.
struct LineAccess {
  const std::uint8_t* base;
  std::ptrdiff_t step;
  int count;
  std::uint8_t at(int a) const { return base[a * step]; }
};

LineAccess lineAccess(const ImageView& image, ScanAxis axis, int line) {
  if (axis == ScanAxis::kPerColumn) return {image.data + line, image.stride_bytes, image.height};
  return {image.row(line), 1, image.width};
}

// Root in [0, 1] of the cubic Hermite interpolant with values y0 >= 0 > y1 and slopes m0, m1.
double hermiteRoot(double y0, double y1, double m0, double m1) {
  // One Newton step from the secant root: below 5e-5 px from the exact root of the cubic for
  // smoothed widths sqrt(sigma^2 + steger_sigma^2) >= 1.2 px (checked offline; 2 steps: 1e-10).
  double t = y0 / (y0 - y1);
  for (int it = 0; it < 1; ++it) {
    const double t2 = t * t, t3 = t2 * t;
    const double h = (2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + t) * m0 + (-2 * t3 + 3 * t2) * y1 +
                     (t3 - t2) * m1;
    const double dh = (6 * t2 - 6 * t) * y0 + (3 * t2 - 4 * t + 1) * m0 + (-6 * t2 + 6 * t) * y1 +
                      (3 * t2 - 2 * t) * m1;
    if (dh == 0.0) break;
    t -= h / dh;
  }
  return std::clamp(t, 0.0, 1.0);
}

}  // namespace

struct StripeExtractor::Peak {
  double position = 0.0;
  float width = 0.0f;
  std::uint8_t intensity = 0;
  std::uint16_t saturated = 0;
};

double stegerSigmaForStripeWidth(double fwhm_px) {
  if (!std::isfinite(fwhm_px) || fwhm_px <= 0.0) return 1.5;
  return std::clamp(fwhm_px / 2.3548, 1.0, 6.0);
}

StripeExtractor::StripeExtractor(int width, int height, const StripeExtractorOptions& options)
    : width_(width), height_(height), options_(options) {
  assert(width >= 1 && width <= 65535 && height >= 1 && height <= 65535);
  assert(options.centroid_half_window_px >= 1 && options.centroid_half_window_px <= 32);
  assert(options.steger_sigma_px >= 0.5 && options.steger_sigma_px <= 6.0);
  assert(options.max_candidates >= 1 && options.max_candidates <= kMaxCandidates);
  assert(options.min_peak_separation_px >= 1 && options.neighbour_radius >= 1);
  assert(options.min_peak_intensity >= 1);
  assert(simdLevelSupported(options.simd));
  coarse_.resize(options.axis, width, height, options.coarse_block_px,
                 options.policy != PeakPolicy::kStrongest);  // findCandidates reads block_max

  const double s = options.steger_sigma_px;
  kernel_radius_ = static_cast<int>(std::ceil(4.0 * s));
  kernel_.resize(2 * kernel_radius_ + 1);
  const double norm = 1.0 / (std::sqrt(2.0 * M_PI) * s);
  for (int k = -kernel_radius_; k <= kernel_radius_; ++k) {
    const double g = norm * std::exp(-0.5 * k * k / (s * s));
    // r(x) = sum_i I_i G(x - i), so r'(a) = sum_k I_(a+k) G'(-k) and likewise r''.
    kernel_[k + kernel_radius_] = {k / (s * s) * g, (k * k / (s * s * s * s) - 1.0 / (s * s)) * g};
  }
  const int method_half = options.method == SubpixelMethod::kGrayCentroid
                              ? options.centroid_half_window_px
                              : kernel_radius_ + 2 * kStegerMaxSteps + 1;
  window_half_ = kPlateauHalf + std::max(method_half, kWidthWalk + 1);
  assert(2 * window_half_ + 1 <= kBufferSize);
  static_assert(kWidthWalk == detail::kRefineWidthWalk);
  static_assert(kBufferSize - 1 <= detail::kRefineMaxWindow);
  assert(kernel_radius_ <= detail::kRefineMaxRadius);

  // The vector path reads only what it uses: the FWHM walk and the pixel after it, the plateau
  // test, and the method's taps around the peak and its two neighbours.
  reach_ =
      std::max({kWidthWalk + 1, 2,
                options.method == SubpixelMethod::kGrayCentroid ? options.centroid_half_window_px
                                                                : kernel_radius_ + 1});
  assert(reach_ + 4 <= window_half_);  // the kernel reads 3 rows past its span
  scalar_lines_.resize(static_cast<std::size_t>(coarse_.line_count));
}

void StripeExtractor::storePeak(StripeProfile& profile, int i, const Peak& peak) {
  profile.position_px[i] = peak.position;
  profile.width_px[i] = peak.width;
  profile.peak_intensity[i] = peak.intensity;
  profile.saturated_count[i] = peak.saturated;
  profile.status[i] = PointStatus::kValid;
}

int StripeExtractor::slotsPerLine() const {
  return options_.policy == PeakPolicy::kKeepAll ? options_.max_candidates : 1;
}

bool StripeExtractor::refine(const ImageView& image, int line, int coarse_position,
                             Peak& peak) const {
  // One strided read of the window around the coarse peak; then fixed-length, branch-free loops.
  const LineAccess px = lineAccess(image, options_.axis, line);
  const int n = px.count;
  const int hb = window_half_;
  const int first = coarse_position - hb;  // along-line position of b[0]
  const int count = 2 * hb + 1;
  std::array<std::uint8_t, kBufferSize> b;  // pixels, 0 outside the image
  if (first >= 0 && first + count <= n) {
    const std::uint8_t* q = px.base + first * px.step;
    for (int j = 0; j < count; ++j, q += px.step) b[j] = *q;
  } else {
    for (int j = 0; j < count; ++j) b[j] = first + j >= 0 && first + j < n ? px.at(first + j) : 0;
  }
  const int m = b[hb];
  // Middle of a plateau of equal maxima (saturation), at most 2 * kPlateauHalf + 1 long.
  int run = 0;
  if (b[hb + 1] == m) {
    for (int j = 1, on = 1; j <= 2 * kPlateauHalf; ++j) run += (on &= b[hb + j] == m);
  }
  const int c = hb + run / 2;  // buffer index of the peak

  // Full width at half maximum (pixels with 2 I > m on both sides), and the saturated pixels in it.
  int left = 0, right = 0;
  for (int j = 1, lon = 1, ron = 1; j <= kWidthWalk; ++j) {
    left += (lon &= 2 * b[c - j] > m);
    right += (ron &= 2 * b[c + j] > m);
  }
  int saturated = 0;
  if (m >= options_.saturation_level) {
    for (int j = -left; j <= right; ++j) saturated += b[c + j] >= options_.saturation_level;
  }
  const double half = 0.5 * m;
  double x_left = c - left - 0.5, x_right = c + right + 0.5;  // lower bounds when not found
  // Linear interpolation of the crossings; hi > half >= lo, so hi - lo is in 1..255.
  if (left < kWidthWalk) {
    const int lo = b[c - left - 1], hi = b[c - left];
    x_left = (c - left - 1) + (half - lo) * kReciprocal[hi - lo];
  }
  if (right < kWidthWalk) {
    const int lo = b[c + right + 1], hi = b[c + right];
    x_right = (c + right) + (hi - half) * kReciprocal[hi - lo];
  }
  // A walk that found no half-maximum crossing gives only a lower bound: the width is unbounded
  // (+inf), so that a plateau wider than the walk (an all-saturated column) fails any width gate.
  peak.width = left < kWidthWalk && right < kWidthWalk
                   ? static_cast<float>(x_right - x_left)
                   : std::numeric_limits<float>::infinity();
  peak.intensity = static_cast<std::uint8_t>(m);
  peak.saturated = static_cast<std::uint16_t>(saturated);

  if (options_.method == SubpixelMethod::kGrayCentroid) {
    const int hw = options_.centroid_half_window_px;
    const int threshold = options_.centroid_threshold;
    int sum_w = 0, sum_wj = 0;  // exact: at most 65 pixels * 255 * 32
    for (int j = -hw; j <= hw; ++j) {
      const int w = std::max(0, b[c + j] - threshold);
      sum_w += w;
      sum_wj += w * j;
    }
    if (sum_w == 0) return false;
    peak.position = first + c + static_cast<double>(sum_wj) / sum_w;
    return true;
  }

  // Steger: the smoothed profile's derivatives from samples c - H .. c + H, H = R + 2 S + 1.
  const int radius = kernel_radius_;
  const int taps = 2 * radius + 1;
  const int sh = radius + 2 * kStegerMaxSteps + 1;
  std::array<double, kBufferSize> s;
  for (int j = 0; j <= 2 * sh; ++j) s[j] = b[c - sh + j];
  // (r', r'') at a - 1, a, a + 1 in one pass (a relative to c): interleaved kernels, one 2-lane
  // sum per position.
  const Eigen::Array2d* h = kernel_.data();
  const auto derivativesAround = [&](int a, Eigen::Array2d& lo, Eigen::Array2d& mid,
                                     Eigen::Array2d& hi) {
    const double* p = s.data() + (sh + a - 1 - radius);
    Eigen::Array2d acc_lo = Eigen::Array2d::Zero(), acc_mid = acc_lo, acc_hi = acc_lo;
    for (int k = 0; k < taps; ++k) {
      acc_lo += p[k] * h[k];
      acc_mid += p[k + 1] * h[k];
      acc_hi += p[k + 2] * h[k];
    }
    lo = acc_lo, mid = acc_mid, hi = acc_hi;
  };
  // Find a with r'(a) >= 0 > r'(a + 1), from the peak: usually [-1, 0] or [0, 1].
  Eigen::Array2d lo, mid, hi;
  int a = 0;
  derivativesAround(a, lo, mid, hi);
  for (int steps = 0;; ++steps) {
    if (mid[0] >= 0.0 && hi[0] < 0.0) break;  // [a, a + 1]
    if (lo[0] >= 0.0 && mid[0] < 0.0) {       // [a - 1, a]
      hi = mid, mid = lo;
      --a;
      break;
    }
    if (steps == kStegerMaxSteps) return false;
    a += mid[0] >= 0.0 ? 2 : -2;  // r' > 0: the ridge lies further along
    derivativesAround(a, lo, mid, hi);
  }
  const double d_a = mid[0], d_b = hi[0], dd_a = mid[1], dd_b = hi[1];
  const double t = hermiteRoot(d_a, d_b, dd_a, dd_b);
  if ((1.0 - t) * dd_a + t * dd_b >= 0.0) return false;  // not a ridge
  peak.position = first + c + a + t;
  return true;
}

int StripeExtractor::findCandidates(const ImageView& image, int line, Peak* candidates,
                                    int capacity) const {
  const LineAccess px = lineAccess(image, options_.axis, line);
  const int lines = coarse_.line_count;
  const std::uint8_t* bm = coarse_.block_max.data() + line;
  const int nb = coarse_.block_count;
  int count = 0;
  for (int b = 0; b < nb; ++b) {
    const std::uint8_t v = bm[static_cast<std::ptrdiff_t>(b) * lines];
    if (v < options_.min_peak_intensity) continue;
    const int left = b > 0 ? bm[static_cast<std::ptrdiff_t>(b - 1) * lines] : -1;
    const int right = b + 1 < nb ? bm[static_cast<std::ptrdiff_t>(b + 1) * lines] : -1;
    if (!(v > left && v >= right)) continue;  // first block of a local maximum
    int a = b * coarse_.block_len;
    const int a_end = std::min(px.count, a + coarse_.block_len);
    while (a < a_end - 1 && px.at(a) != v) ++a;
    Peak peak;
    if (!refine(image, line, a, peak)) continue;
    // Merge with a close candidate (keep the brighter), else add (replacing the weakest if full).
    int merged = -1;
    for (int i = 0; i < count; ++i) {
      if (std::abs(candidates[i].position - peak.position) < options_.min_peak_separation_px) {
        merged = i;
        break;
      }
    }
    if (merged >= 0) {
      if (peak.intensity > candidates[merged].intensity) candidates[merged] = peak;
    } else if (count < capacity) {
      candidates[count++] = peak;
    } else {
      int weakest = 0;
      for (int i = 1; i < count; ++i)
        if (candidates[i].intensity < candidates[weakest].intensity) weakest = i;
      if (peak.intensity > candidates[weakest].intensity) candidates[weakest] = peak;
    }
  }
  // Brightest first; equal brightness keeps the order along the line.
  std::stable_sort(candidates, candidates + count,
                   [](const Peak& x, const Peak& y) { return x.intensity > y.intensity; });
  return count;
}

void StripeExtractor::extract(const ImageView& image, StripeProfile& profile) {
  assert(image.width == width_ && image.height == height_);
  findCoarsePeaks(image, options_.simd, coarse_);
  refinePeaks(image, profile);
}

void StripeExtractor::refinePeaks(const ImageView& image, StripeProfile& profile) {
  assert(image.width == width_ && image.height == height_);
  const int lines = coarse_.line_count;
  const int slots = slotsPerLine();
  profile.reset(options_.axis, lines, slots);

  const auto store = [&profile](int i, const Peak& peak) { storePeak(profile, i, peak); };

  if (options_.policy == PeakPolicy::kStrongest) {
    extractStrongest(image, profile);
    return;
  }

  std::array<Peak, kMaxCandidates> candidates;
  std::array<int, 2 * 64> neighbours;
  const int radius = std::min(options_.neighbour_radius, 64);
  for (int line = 0; line < lines; ++line) {
    if (coarse_.max_value[line] < options_.min_peak_intensity) continue;
    const int count = findCandidates(image, line, candidates.data(), kMaxCandidates);
    profile.candidate_count[line] = static_cast<std::uint8_t>(count);
    if (count == 0) {
      profile.status[profile.index(line)] = PointStatus::kRefineFailed;
      continue;
    }
    if (options_.policy == PeakPolicy::kKeepAll) {
      for (int k = 0; k < std::min(count, slots); ++k) store(profile.index(line, k), candidates[k]);
      continue;
    }
    // kNearestToNeighbours: the median of the neighbouring lines' coarse peaks is the reference.
    int best = 0;
    if (count > 1) {
      int n = 0;
      for (int l = std::max(0, line - radius); l <= std::min(lines - 1, line + radius); ++l) {
        if (l != line && coarse_.max_value[l] >= options_.min_peak_intensity)
          neighbours[n++] = coarse_.peak[l];
      }
      if (n > 0) {
        std::nth_element(neighbours.begin(), neighbours.begin() + n / 2, neighbours.begin() + n);
        const double reference = neighbours[n / 2];
        for (int k = 1; k < count; ++k) {
          if (std::abs(candidates[k].position - reference) <
              std::abs(candidates[best].position - reference))
            best = k;
        }
      }
    }
    store(profile.index(line), candidates[best]);
  }
}

void StripeExtractor::extractStrongest(const ImageView& image, StripeProfile& profile) {
  static_assert(static_cast<std::uint8_t>(PointStatus::kValid) == detail::kProfileValid);
  static_assert(static_cast<std::uint8_t>(PointStatus::kRefineFailed) ==
                detail::kProfileRefineFailed);
  static_assert(sizeof(PointStatus) == 1);
  assert(profile.slots_per_line == 1);
  const int lines = coarse_.line_count;
  detail::RefineParams params;
  params.data = image.data;
  const bool per_column = options_.axis == ScanAxis::kPerColumn;
  params.line_step = per_column ? 1 : image.stride_bytes;
  params.along_step = per_column ? image.stride_bytes : 1;
  params.along_count = coarse_.along_count;
  params.window_half = window_half_;
  params.reach = reach_;
  params.steger = options_.method == SubpixelMethod::kSteger;
  params.radius = kernel_radius_;
  for (int k = 0; k <= kernel_radius_; ++k) {
    // kernel_[R + k] = (G'(-k), G''(-k)); G'' is even.
    params.g1[k] = static_cast<float>(kernel_[kernel_radius_ + k][0]);
    params.g2[k] = static_cast<float>(kernel_[kernel_radius_ + k][1]);
  }
  params.centroid_half = options_.centroid_half_window_px;
  params.centroid_threshold = options_.centroid_threshold;
  params.saturation_level = options_.saturation_level;
  params.min_peak_intensity = options_.min_peak_intensity;
  // PointStatus is one byte (asserted above): the kernel writes its values as bytes.
  const detail::RefineOutputs out{profile.position_px.data(),
                                  profile.width_px.data(),
                                  profile.peak_intensity.data(),
                                  profile.saturated_count.data(),
                                  reinterpret_cast<std::uint8_t*>(profile.status.data()),
                                  profile.candidate_count.data(),
                                  scalar_lines_.data()};
  int scalar = 0;
  if (options_.simd == SimdLevel::kAvx512) {
#if defined(LSCAN_PIPELINE_HAVE_AVX2_TU)
    scalar = detail::refineLinesAvx512(params, coarse_.max_value.data(), coarse_.peak.data(),
                                       lines, out);
#endif
  } else if (options_.simd == SimdLevel::kAvx2) {
#if defined(LSCAN_PIPELINE_HAVE_AVX2_TU)
    scalar =
        detail::refineLinesAvx2(params, coarse_.max_value.data(), coarse_.peak.data(), lines, out);
#endif
  } else {
    scalar = detail::refineLinesBaseline(params, coarse_.max_value.data(), coarse_.peak.data(),
                                         lines, out);
  }

  // The lines the kernel left to the scalar double path.
  for (int k = 0; k < scalar; ++k) {
    const int line = scalar_lines_[static_cast<std::size_t>(k)];
    const int i = profile.index(line);
    Peak peak;
    if (refine(image, line, coarse_.peak[line], peak)) {
      storePeak(profile, i, peak);
    } else {
      profile.status[i] = PointStatus::kRefineFailed;
    }
  }
}

}  // namespace lscan::pipeline
