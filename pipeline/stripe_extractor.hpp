#pragma once
/// Laser stripe extraction from Mono8 frames: one sub-pixel point per image column (default, for
/// the paper's near-horizontal stripe) or per row.
///
/// Two steps: the coarse peak of every line in one vectorised pass over the frame
/// (pipeline/coarse_peak.hpp), then a sub-pixel step that reads only a window around each peak:
///  - kGrayCentroid: the gray centroid (the paper's ref. [3]) of the pixels above a threshold in a
///    window around the peak, weights I - threshold.
///  - kSteger: Steger's ridge centre (Steger 1998, "An unbiased detector of curvilinear
///    structures"): the profile is smoothed with a Gaussian of sigma steger_sigma_px, and the
///    centre is the zero of its first derivative where the second derivative is negative. The
///    derivatives are exact convolutions with sampled Gaussian derivative kernels at the two pixels
///    bracketing the zero; the zero is located on their cubic Hermite interpolant by Newton steps.
///    The normal is the line direction (the column for per-column scans), which is unbiased for
///    straight stripes at any tilt; the 2x2-Hessian normal is not estimated.
/// Saturated peaks (a plateau of equal maxima, up to 9 px) start from the plateau's middle.
/// The sub-pixel step reads one window of about +-15 px around each coarse peak (pixels outside
/// the image count as 0, so stripes within that distance of the border are biased); FWHM widths
/// are measured up to about 21 px; a wider peak (a saturated plateau) reports +inf, which fails
/// the profile filter's width gate.
///
/// Several peaks in a line (reflections) are resolved by PeakPolicy. Each point carries its peak
/// intensity, FWHM width and the number of saturated pixels (pipeline/stripe_profile.hpp).
///
/// For kStrongest the sub-pixel step runs on sixteen (AVX-512), eight (AVX2) or four (the baseline
/// vector unit) lines at a time in float, by `simd`; all give the same bits. It reads only the
/// pixels it uses (+-11 px for the defaults) and writes the profile directly; lines it does not
/// cover (near the border, saturated plateaus, Steger zeros more than a pixel from the peak) take
/// the scalar double path, which the other policies use throughout. The two agree within 1e-6 px
/// (tests/pipeline).
///
/// A StripeExtractor holds scratch buffers: use one per thread. extract() does not allocate.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "calib/image.hpp"
#include "pipeline/coarse_peak.hpp"
#include "pipeline/stripe_profile.hpp"

namespace lscan::pipeline {

enum class SubpixelMethod : std::uint8_t { kGrayCentroid, kSteger };

/// What to do when a line holds several separated peaks (e.g. a reflection of the stripe).
enum class PeakPolicy : std::uint8_t {
  kStrongest,            ///< the brightest pixel of the line (fast path: no candidate search)
  kNearestToNeighbours,  ///< the candidate nearest the median of neighbouring lines' peaks
  kKeepAll,              ///< up to max_candidates candidates, brightest first, in slots 0..K-1
};

struct StripeExtractorOptions {
  ScanAxis axis = ScanAxis::kPerColumn;
  SubpixelMethod method = SubpixelMethod::kSteger;
  PeakPolicy policy = PeakPolicy::kStrongest;
  std::uint8_t min_peak_intensity = 40;  ///< a line whose maximum is below gets no point
  std::uint8_t saturation_level = 255;   ///< pixels >= this count as saturated
  int centroid_half_window_px = 7;       ///< centroid window: peak +- this (<= 32)
  std::uint8_t centroid_threshold = 20;  ///< centroid weights are I - threshold for I > threshold
  double steger_sigma_px = 1.5;          ///< Gaussian smoothing of Steger's method (0.5..6)
  int max_candidates = 3;                ///< K of kKeepAll (1..16)
  int min_peak_separation_px = 8;        ///< closer candidates merge into the stronger one
  int neighbour_radius = 16;             ///< lines each side for kNearestToNeighbours (<= 64)
  int coarse_block_px = 8;  ///< block length of the coarse search; peaks closer than about two
                            ///< blocks are seen as one candidate
  SimdLevel simd = detectSimdLevel();  ///< instruction set of the coarse search
};

/// Steger's smoothing derived from the stripe's own width: the matched filter, sigma = FWHM /
/// 2.3548 (the 1-sigma of a Gaussian stripe of that width), which also meets Steger's condition
/// for a bar-shaped (saturated) profile of that width (sigma >= FWHM / (2 sqrt 3)); at least 1 px
/// (the Hermite root's accuracy needs a smoothed width of 1.2 px) and at most 6 px. A non-finite
/// or non-positive width gives 1.5 px.
double stegerSigmaForStripeWidth(double fwhm_px);

class StripeExtractor {
 public:
  /// Precondition: width, height in [1, 65535]; options within the documented ranges and
  /// simdLevelSupported(options.simd).
  StripeExtractor(int width, int height, const StripeExtractorOptions& options = {});

  /// Extracts the stripe of `image` (of the constructor's size) into `profile`, which is reset to
  /// this extractor's axis, line count and slot count (allocating only on first use).
  void extract(const ImageView& image, StripeProfile& profile);
  /// The sub-pixel step of extract() alone, from coarsePeaks() (which must come from `image`, as
  /// after extract(image, ...)): extract() = findCoarsePeaks() + refinePeaks(). For benchmarks.
  void refinePeaks(const ImageView& image, StripeProfile& profile);

  const StripeExtractorOptions& options() const { return options_; }
  /// The coarse peaks of the last extract() (for diagnostics and tests); their block maxima are kept
  /// only for the multi-peak policies (kStrongest does not read them: CoarsePeaks::keep_block_max).
  const CoarsePeaks& coarsePeaks() const { return coarse_; }
  /// Slots per line of the profiles this extractor writes.
  int slotsPerLine() const;

 private:
  struct Peak;
  bool refine(const ImageView& image, int line, int coarse_position, Peak& peak) const;
  int findCandidates(const ImageView& image, int line, Peak* candidates, int capacity) const;

  int width_;
  int height_;
  StripeExtractorOptions options_;
  CoarsePeaks coarse_;
  void extractStrongest(const ImageView& image, StripeProfile& profile);
  static void storePeak(StripeProfile& profile, int i, const Peak& peak);

  int kernel_radius_ = 0;
  int window_half_ = 0;                      ///< pixels the scalar path reads each side of a peak
  int reach_ = 0;                            ///< pixels the vector path reads each side (<= above)
  std::vector<Eigen::Array2d> kernel_;       ///< (G'(-k), G''(-k)), k = -R..R
  std::vector<std::uint16_t> scalar_lines_;  ///< lines the vector kernel leaves to refine()
};

}  // namespace lscan::pipeline
