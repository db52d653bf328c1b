// Stripe extraction against analytic stripes with known sub-pixel centres (synthetic_stripe.hpp):
// a Gaussian cross-section integrated over each pixel, random centre per column.
#include "pipeline/stripe_extractor.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <vector>

#include "synthetic_stripe.hpp"

namespace lscan::pipeline {
namespace {

struct Errors {
  int valid = 0;
  double max_abs = 0.0;
  double rms = 0.0;
};

Errors compare(const StripeProfile& profile, const std::vector<double>& truth) {
  Errors e;
  double sum2 = 0.0;
  for (int l = 0; l < profile.line_count; ++l) {
    const int i = profile.index(l);
    if (!profile.valid(i)) continue;
    const double d = profile.position_px[i] - truth[l];
    ++e.valid;
    sum2 += d * d;
    e.max_abs = std::max(e.max_abs, std::abs(d));
  }
  e.rms = e.valid > 0 ? std::sqrt(sum2 / e.valid) : 0.0;
  return e;
}

const char* name(SubpixelMethod m) { return m == SubpixelMethod::kSteger ? "steger" : "centroid"; }

struct Frame {
  GrayImage image;
  std::vector<double> centre;
};

Frame renderFrame(int width, int height, double sigma, double amplitude, double noise_dn,
                  std::uint32_t seed, double background = 10.0) {
  Frame f;
  f.centre = test::randomCentres(width, 40.0, height - 40.0, seed);
  test::Canvas canvas(width, height, background);
  test::addStripeAcrossColumns(canvas, f.centre, sigma, amplitude);
  f.image = test::quantize(canvas, noise_dn, seed + 1000);
  return f;
}

Errors run(const Frame& f, SubpixelMethod method, StripeProfile& profile) {
  StripeExtractorOptions options;
  options.method = method;
  StripeExtractor extractor(f.image.width, f.image.height, options);
  extractor.extract(f.image.view(), profile);
  return compare(profile, f.centre);
}

// Accuracy measured by these tests (1280 columns per case, random centre per column, Gaussian
// sigma 1.0-2.5 px integrated over pixels, 200 DN peak, 10 DN background, 8-bit rounding):
//   noise-free        centroid max 0.015 px (rms <= 0.007), Steger max 0.008 px (rms <= 0.003)
//   2 DN noise        centroid max 0.075 px (rms <= 0.023), Steger max 0.076 px (rms <= 0.021)
//   saturated (600 DN peak clipped to 255, 2 DN noise)
//                     centroid max 0.067 px (rms <= 0.030), Steger max 0.099 px (rms <= 0.049)
//   FWHM width        within 0.22 px of 2.3548 sqrt(sigma^2 + 1/12)
// The bounds below sit just above these numbers.
TEST(StripeExtractor, NoiseFreeSubpixelAccuracy) {
  std::uint32_t seed = 10;
  for (double sigma : {1.0, 1.5, 2.0, 2.5}) {
    const Frame f = renderFrame(1280, 200, sigma, 200.0, 0.0, seed++);
    for (SubpixelMethod method : {SubpixelMethod::kGrayCentroid, SubpixelMethod::kSteger}) {
      StripeProfile profile;
      const Errors e = run(f, method, profile);
      std::cout << "noise-free sigma " << sigma << " " << name(method) << ": max " << e.max_abs
                << " rms " << e.rms << " px\n";
      EXPECT_EQ(e.valid, 1280);
      EXPECT_LT(e.max_abs, method == SubpixelMethod::kSteger ? 0.01 : 0.02) << sigma;
    }
  }
}

TEST(StripeExtractor, NoisySubpixelAccuracy) {
  std::uint32_t seed = 20;
  for (double sigma : {1.0, 1.5, 2.0, 2.5}) {
    const Frame f = renderFrame(1280, 200, sigma, 200.0, 2.0, seed++);
    for (SubpixelMethod method : {SubpixelMethod::kGrayCentroid, SubpixelMethod::kSteger}) {
      StripeProfile profile;
      const Errors e = run(f, method, profile);
      std::cout << "noise 2 DN sigma " << sigma << " " << name(method) << ": max " << e.max_abs
                << " rms " << e.rms << " px\n";
      EXPECT_EQ(e.valid, 1280);
      EXPECT_LT(e.rms, 0.03) << sigma;
      EXPECT_LT(e.max_abs, 0.1) << sigma;
    }
  }
}

TEST(StripeExtractor, SaturatedStripesStayCentredAndAreFlagged) {
  std::uint32_t seed = 30;
  for (double sigma : {1.0, 2.0}) {
    const Frame f = renderFrame(1280, 200, sigma, 600.0, 2.0, seed++);
    for (SubpixelMethod method : {SubpixelMethod::kGrayCentroid, SubpixelMethod::kSteger}) {
      StripeProfile profile;
      const Errors e = run(f, method, profile);
      std::cout << "saturated sigma " << sigma << " " << name(method) << ": max " << e.max_abs
                << " rms " << e.rms << " px\n";
      EXPECT_EQ(e.valid, 1280);
      EXPECT_LT(e.max_abs, 0.15);
      EXPECT_LT(e.rms, 0.06);
      for (int l = 0; l < profile.line_count; ++l) {
        EXPECT_TRUE(profile.saturated(l));
        EXPECT_GE(profile.saturated_count[l], 2);
        EXPECT_EQ(profile.peak_intensity[l], 255);
      }
    }
  }
}

TEST(StripeExtractor, WidthIsTheFullWidthAtHalfMaximum) {
  // A pixel-integrated Gaussian has variance sigma^2 + 1/12, FWHM = 2.3548 sqrt(sigma^2 + 1/12).
  std::uint32_t seed = 40;
  for (double sigma : {1.0, 1.5, 2.5}) {
    const Frame f = renderFrame(1280, 200, sigma, 200.0, 0.0, seed++, 0.0);
    StripeProfile profile;
    run(f, SubpixelMethod::kSteger, profile);
    const double expected = 2.3548 * std::sqrt(sigma * sigma + 1.0 / 12.0);
    double worst = 0.0;
    for (int l = 0; l < profile.line_count; ++l)
      worst = std::max(worst, std::abs(profile.width_px[l] - expected));
    std::cout << "FWHM sigma " << sigma << ": worst |width - " << expected << "| = " << worst
              << " px\n";
    EXPECT_LT(worst, 0.25);
    for (int l = 0; l < profile.line_count; ++l) EXPECT_EQ(profile.saturated_count[l], 0);
  }
}

TEST(StripeExtractor, PerRowOnTheTransposeEqualsPerColumn) {
  const Frame f = renderFrame(300, 160, 1.8, 180.0, 2.0, 50);
  const GrayImage t = test::transpose(f.image);
  for (SubpixelMethod method : {SubpixelMethod::kGrayCentroid, SubpixelMethod::kSteger}) {
    StripeExtractorOptions options;
    options.method = method;
    StripeExtractor columns(f.image.width, f.image.height, options);
    options.axis = ScanAxis::kPerRow;
    StripeExtractor rows(t.width, t.height, options);
    StripeProfile a, b;
    columns.extract(f.image.view(), a);
    rows.extract(t.view(), b);
    ASSERT_EQ(b.axis, ScanAxis::kPerRow);
    ASSERT_EQ(a.line_count, b.line_count);
    for (int l = 0; l < a.line_count; ++l) {
      ASSERT_EQ(a.status[l], b.status[l]);
      EXPECT_DOUBLE_EQ(a.position_px[l], b.position_px[l]);
      EXPECT_FLOAT_EQ(a.width_px[l], b.width_px[l]);
      EXPECT_EQ(a.pixel(l).x(), b.pixel(l).y());
      EXPECT_EQ(a.pixel(l).y(), b.pixel(l).x());
    }
  }
}

TEST(StripeExtractor, ColumnsWithoutStripeGiveNoPoint) {
  std::vector<double> centre = test::randomCentres(200, 40.0, 60.0, 60);
  for (int u = 50; u < 80; ++u) centre[u] = NAN;
  test::Canvas canvas(200, 100, 10.0);
  test::addStripeAcrossColumns(canvas, centre, 1.5, 200.0);
  const GrayImage image = test::quantize(canvas, 2.0, 61);
  for (SubpixelMethod method : {SubpixelMethod::kGrayCentroid, SubpixelMethod::kSteger}) {
    for (PeakPolicy policy :
         {PeakPolicy::kStrongest, PeakPolicy::kNearestToNeighbours, PeakPolicy::kKeepAll}) {
      StripeExtractorOptions options;
      options.method = method;
      options.policy = policy;
      StripeExtractor extractor(200, 100, options);
      StripeProfile profile;
      extractor.extract(image.view(), profile);
      for (int u = 0; u < 200; ++u) {
        const bool stripe = std::isfinite(centre[u]);
        EXPECT_EQ(profile.valid(profile.index(u)), stripe) << u;
        EXPECT_EQ(profile.candidate_count[u], stripe ? 1 : 0) << u;
        for (int k = 1; k < profile.slots_per_line; ++k)
          EXPECT_EQ(profile.status[profile.index(u, k)], PointStatus::kNoPeak);
      }
    }
  }
}

TEST(StripeExtractor, ExtractReusesItsBuffers) {
  const Frame f = renderFrame(640, 120, 1.5, 200.0, 2.0, 70);
  const Frame g = renderFrame(640, 120, 2.0, 150.0, 2.0, 71);
  StripeExtractorOptions options;
  options.policy = PeakPolicy::kKeepAll;
  StripeExtractor extractor(640, 120, options);
  StripeProfile profile;
  extractor.extract(f.image.view(), profile);
  const double* positions = profile.position_px.data();
  const std::uint8_t* blocks = extractor.coarsePeaks().block_max.data();
  extractor.extract(g.image.view(), profile);
  EXPECT_EQ(profile.position_px.data(), positions);
  EXPECT_EQ(extractor.coarsePeaks().block_max.data(), blocks);
  EXPECT_LT(compare(profile, g.centre).max_abs, 0.2);
}

// The eight-lines-at-a-time float path of kStrongest against the scalar double path (which
// kKeepAll uses for every candidate): same statuses, intensities and saturation counts, positions
// within 1e-4 px and widths within 1e-4 px, for both methods, with noise, saturation and stripes
// at the border. Measured: positions 1.6e-7 px, widths 4.8e-7 px apart at worst.
TEST(StripeExtractor, VectorPathAgreesWithScalarPath) {
  std::vector<double> centre = test::randomCentres(1000, 12.0, 188.0, 90);
  for (int u = 0; u < 40; ++u) centre[u] = 2.0 + 0.2 * u;  // windows crossing the top border
  for (int u = 40; u < 50; ++u) centre[u] = NAN;           // no stripe
  for (int amplitude : {200, 600}) {                       // 600: saturated plateaus
    test::Canvas canvas(1000, 200, 10.0);
    test::addStripeAcrossColumns(canvas, centre, 1.6, amplitude);
    const GrayImage image = test::quantize(canvas, 2.0, 91 + amplitude);
    for (SubpixelMethod method : {SubpixelMethod::kGrayCentroid, SubpixelMethod::kSteger}) {
      StripeExtractorOptions options;
      options.method = method;
      StripeProfile vector_path, scalar_path;
      StripeExtractor(1000, 200, options).extract(image.view(), vector_path);
      options.policy = PeakPolicy::kKeepAll;
      options.max_candidates = 1;
      StripeExtractor(1000, 200, options).extract(image.view(), scalar_path);
      double worst_position = 0.0, worst_width = 0.0;
      int valid = 0;
      for (int u = 0; u < 1000; ++u) {
        SCOPED_TRACE(::testing::Message() << name(method) << " " << amplitude << " column " << u);
        ASSERT_EQ(vector_path.status[u], scalar_path.status[u]);
        if (!vector_path.valid(u)) continue;
        ++valid;
        EXPECT_EQ(vector_path.peak_intensity[u], scalar_path.peak_intensity[u]);
        EXPECT_EQ(vector_path.saturated_count[u], scalar_path.saturated_count[u]);
        worst_position = std::max(
            worst_position, std::abs(vector_path.position_px[u] - scalar_path.position_px[u]));
        worst_width =
            std::max(worst_width, std::abs(double(vector_path.width_px[u] - scalar_path.width_px[u])));
      }
      std::cout << name(method) << " amplitude " << amplitude << ": vector vs scalar path, "
                << valid << " points, positions " << worst_position << " px, widths "
                << worst_width << " px apart at worst\n";
      EXPECT_GT(valid, 950);
      EXPECT_LT(worst_position, 1e-4);
      EXPECT_LT(worst_width, 1e-4);
    }
  }
}

// Smooth stripes: neighbouring columns' windows start within a few rows, so the vector path reads
// them together and moves each lane by its offset (spreads 0..7 and above, all move steps).
TEST(StripeExtractor, VectorPathAgreesWithScalarPathOnSmoothStripes) {
  const int w = 1000, h = 260;
  std::vector<double> centre(w);
  for (int u = 0; u < w; ++u) {
    centre[u] = 130.0 + 90.0 * std::sin(u * 0.006) + 0.2 * std::sin(u * 0.9);  // <= 0.72 px/column
  }
  test::Canvas canvas(w, h, 10.0);
  test::addStripeAcrossColumns(canvas, centre, 1.6, 200.0);
  const GrayImage image = test::quantize(canvas, 2.0, 77);
  for (SubpixelMethod method : {SubpixelMethod::kGrayCentroid, SubpixelMethod::kSteger}) {
    for (SimdLevel level : {SimdLevel::kSse2, SimdLevel::kAvx2}) {
      if (!simdLevelSupported(level)) continue;
      SCOPED_TRACE(::testing::Message() << name(method) << " " << toString(level));
      StripeExtractorOptions options;
      options.method = method;
      options.simd = level;
      StripeProfile vector_path, scalar_path;
      StripeExtractor(w, h, options).extract(image.view(), vector_path);
      options.policy = PeakPolicy::kKeepAll;
      options.max_candidates = 1;
      StripeExtractor(w, h, options).extract(image.view(), scalar_path);
      double worst = 0.0;
      for (int u = 0; u < w; ++u) {
        ASSERT_EQ(vector_path.status[u], scalar_path.status[u]) << u;
        ASSERT_TRUE(vector_path.valid(u)) << u;
        EXPECT_EQ(vector_path.peak_intensity[u], scalar_path.peak_intensity[u]) << u;
        worst = std::max(worst, std::abs(vector_path.position_px[u] - scalar_path.position_px[u]));
        EXPECT_LT(std::abs(vector_path.width_px[u] - scalar_path.width_px[u]), 1e-4) << u;
        EXPECT_LT(std::abs(vector_path.position_px[u] - centre[u]), 0.1) << u;
      }
      EXPECT_LT(worst, 1e-4);
    }
  }
}

// Steep and saturated stripes: the windows of eight (AVX2) or sixteen (AVX-512) neighbouring
// columns start 0 to about 20 (40) rows apart, so the vector path moves its lanes by every
// combination of the 1-, 2-, 4- and 8-row steps (and falls back to per-lane reads beyond 15).
// Against the scalar double path and the true centres, and bit for bit across instruction sets.
TEST(StripeExtractor, VectorPathAgreesWithScalarPathOnSteepStripes) {
  const int w = 1000, h = 300;
  std::vector<double> centre(w);
  for (int u = 0; u < w; ++u) centre[u] = 150.0 + 100.0 * std::sin(u * 0.025);  // <= 2.5 px/col
  for (int amplitude : {200, 600}) {
    test::Canvas canvas(w, h, 10.0);
    test::addStripeAcrossColumns(canvas, centre, 1.6, amplitude);
    const GrayImage image = test::quantize(canvas, 2.0, 120 + amplitude);
    for (SubpixelMethod method : {SubpixelMethod::kGrayCentroid, SubpixelMethod::kSteger}) {
      StripeExtractorOptions options;
      options.method = method;
      options.policy = PeakPolicy::kKeepAll;
      options.max_candidates = 1;
      StripeProfile scalar_path;
      StripeExtractor(w, h, options).extract(image.view(), scalar_path);
      options.policy = PeakPolicy::kStrongest;
      options.simd = SimdLevel::kSse2;
      StripeProfile reference;
      StripeExtractor(w, h, options).extract(image.view(), reference);
      for (SimdLevel level : {SimdLevel::kSse2, SimdLevel::kAvx2, SimdLevel::kAvx512}) {
        if (!simdLevelSupported(level)) continue;
        SCOPED_TRACE(::testing::Message()
                     << name(method) << " " << amplitude << " " << toString(level));
        options.simd = level;
        StripeProfile vector_path;
        StripeExtractor(w, h, options).extract(image.view(), vector_path);
        EXPECT_EQ(vector_path.position_px, reference.position_px);  // bitwise
        EXPECT_EQ(vector_path.width_px, reference.width_px);
        EXPECT_EQ(vector_path.saturated_count, reference.saturated_count);
        EXPECT_EQ(vector_path.status, reference.status);
        double worst = 0.0;
        for (int u = 0; u < w; ++u) {
          ASSERT_EQ(vector_path.status[u], scalar_path.status[u]) << u;
          ASSERT_TRUE(vector_path.valid(u)) << u;
          EXPECT_EQ(vector_path.peak_intensity[u], scalar_path.peak_intensity[u]) << u;
          EXPECT_EQ(vector_path.saturated_count[u], scalar_path.saturated_count[u]) << u;
          EXPECT_LT(std::abs(vector_path.width_px[u] - scalar_path.width_px[u]), 1e-4) << u;
          worst =
              std::max(worst, std::abs(vector_path.position_px[u] - scalar_path.position_px[u]));
          EXPECT_LT(std::abs(vector_path.position_px[u] - centre[u]), 0.15) << u;
        }
        EXPECT_LT(worst, 1e-4);
      }
    }
  }
}

// extract() = findCoarsePeaks() + refinePeaks(): the sub-pixel step alone, run again on a profile
// that holds another frame's points, gives the same profile bit for bit.
TEST(StripeExtractor, RefinePeaksRepeatsTheSubpixelStepOfExtract) {
  const Frame f = renderFrame(643, 120, 1.5, 200.0, 2.0, 130);
  const Frame g = renderFrame(643, 120, 2.0, 255.0, 2.0, 131);
  for (SubpixelMethod method : {SubpixelMethod::kGrayCentroid, SubpixelMethod::kSteger}) {
    StripeExtractorOptions options;
    options.method = method;
    StripeExtractor extractor(643, 120, options);
    StripeProfile extracted, refined;
    extractor.extract(g.image.view(), refined);
    extractor.extract(f.image.view(), extracted);
    extractor.refinePeaks(f.image.view(), refined);
    EXPECT_EQ(refined.status, extracted.status) << name(method);
    EXPECT_EQ(refined.candidate_count, extracted.candidate_count) << name(method);
    for (int u = 0; u < 643; ++u) {
      if (!extracted.valid(u)) continue;
      EXPECT_EQ(refined.position_px[u], extracted.position_px[u]) << u;
      EXPECT_EQ(refined.width_px[u], extracted.width_px[u]) << u;
      EXPECT_EQ(refined.peak_intensity[u], extracted.peak_intensity[u]) << u;
      EXPECT_EQ(refined.saturated_count[u], extracted.saturated_count[u]) << u;
    }
    EXPECT_LT(compare(extracted, f.centre).max_abs, 0.1) << name(method);
  }
}

TEST(StripeExtractor, InstructionSetsGiveIdenticalProfiles) {
  const Frame f = renderFrame(1283, 150, 1.7, 230.0, 3.0, 95);
  for (SubpixelMethod method : {SubpixelMethod::kGrayCentroid, SubpixelMethod::kSteger}) {
    StripeExtractorOptions options;
    options.method = method;
    options.simd = SimdLevel::kScalar;
    StripeProfile reference;
    StripeExtractor(f.image.width, f.image.height, options).extract(f.image.view(), reference);
    for (SimdLevel level : {SimdLevel::kSse2, SimdLevel::kAvx2, SimdLevel::kAvx512}) {
      if (!simdLevelSupported(level)) continue;
      options.simd = level;
      StripeProfile profile;
      StripeExtractor(f.image.width, f.image.height, options).extract(f.image.view(), profile);
      EXPECT_EQ(profile.status, reference.status) << toString(level);
      EXPECT_EQ(profile.position_px, reference.position_px) << toString(level);  // bitwise
      EXPECT_EQ(profile.width_px, reference.width_px) << toString(level);
      EXPECT_EQ(profile.saturated_count, reference.saturated_count) << toString(level);
    }
  }
}

// A weaker secondary stripe (a reflection) 40 rows below the true one in columns 100..399, and a
// stronger one in columns 600..607.
struct ReflectionFrame {
  GrayImage image;
  std::vector<double> centre;
  std::vector<double> reflection;
};

ReflectionFrame reflectionFrame() {
  ReflectionFrame f;
  const int w = 800, h = 200;
  f.centre.resize(w);
  f.reflection.assign(w, NAN);
  for (int u = 0; u < w; ++u) f.centre[u] = 60.0 + 0.02 * u + 3.0 * std::sin(u * 0.01);
  test::Canvas canvas(w, h, 8.0);
  test::addStripeAcrossColumns(canvas, f.centre, 1.5, 200.0);
  std::vector<double> weak(w, NAN), strong(w, NAN);
  for (int u = 100; u < 400; ++u) weak[u] = f.reflection[u] = f.centre[u] + 40.0;
  for (int u = 600; u < 608; ++u) strong[u] = f.reflection[u] = f.centre[u] + 40.0;
  test::addStripeAcrossColumns(canvas, weak, 1.5, 120.0);
  test::addStripeAcrossColumns(canvas, strong, 1.5, 240.0);
  f.image = test::quantize(canvas, 2.0, 80);
  return f;
}

TEST(StripeExtractor, ReflectionPolicies) {
  const ReflectionFrame f = reflectionFrame();
  const int w = f.image.width;
  const auto near = [](double a, double b) { return std::abs(a - b) < 0.2; };
  for (SubpixelMethod method : {SubpixelMethod::kGrayCentroid, SubpixelMethod::kSteger}) {
    StripeExtractorOptions options;
    options.method = method;
    StripeProfile strongest, nearest, all;
    options.policy = PeakPolicy::kStrongest;
    StripeExtractor(w, f.image.height, options).extract(f.image.view(), strongest);
    options.policy = PeakPolicy::kNearestToNeighbours;
    StripeExtractor(w, f.image.height, options).extract(f.image.view(), nearest);
    options.policy = PeakPolicy::kKeepAll;
    options.max_candidates = 2;
    StripeExtractor(w, f.image.height, options).extract(f.image.view(), all);
    ASSERT_EQ(all.slots_per_line, 2);
    for (int u = 0; u < w; ++u) {
      SCOPED_TRACE(::testing::Message() << name(method) << " column " << u);
      const bool strong_reflection = u >= 600 && u < 608;
      const bool any_reflection = std::isfinite(f.reflection[u]);
      // Strongest: the brighter stripe, which is the reflection in 600..607.
      EXPECT_TRUE(
          near(strongest.position_px[u], strong_reflection ? f.reflection[u] : f.centre[u]));
      // Nearest to the neighbours: always the true stripe.
      EXPECT_TRUE(near(nearest.position_px[u], f.centre[u]));
      EXPECT_EQ(nearest.candidate_count[u], any_reflection ? 2 : 1);
      // Keep all: both, brightest first.
      EXPECT_EQ(all.candidate_count[u], any_reflection ? 2 : 1);
      if (any_reflection) {
        ASSERT_TRUE(all.valid(all.index(u, 1)));
        const double first = strong_reflection ? f.reflection[u] : f.centre[u];
        const double second = strong_reflection ? f.centre[u] : f.reflection[u];
        EXPECT_TRUE(near(all.position_px[all.index(u, 0)], first));
        EXPECT_TRUE(near(all.position_px[all.index(u, 1)], second));
        EXPECT_GE(all.peak_intensity[all.index(u, 0)], all.peak_intensity[all.index(u, 1)]);
      } else {
        EXPECT_FALSE(all.valid(all.index(u, 1)));
        EXPECT_TRUE(near(all.position_px[all.index(u, 0)], f.centre[u]));
      }
    }
  }
}

}  // namespace
}  // namespace lscan::pipeline
