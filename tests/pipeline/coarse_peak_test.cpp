// The coarse peak search: every instruction set gives the same result as a plain running argmax
// (first row of the column maximum), for any size, stride and tie pattern.
#include "pipeline/coarse_peak.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <random>
#include <vector>

#include "synthetic_stripe.hpp"

namespace lscan::pipeline {
namespace {

struct StridedImage {
  std::vector<std::uint8_t> bytes;
  ImageView view;
};

// Random bytes drawn from `levels` distinct values (few levels: many ties), stride >= width.
StridedImage randomImage(int width, int height, int padding, int levels, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> value(0, levels - 1);
  StridedImage image;
  const int stride = width + padding;
  image.bytes.resize(static_cast<std::size_t>(stride) * height);
  const int scale = levels >= 256 ? 1 : 255 / std::max(1, levels - 1);
  for (auto& b : image.bytes) b = static_cast<std::uint8_t>(value(rng) * scale);
  image.view = {image.bytes.data(), width, height, stride};
  return image;
}

// Reference: the first position of the maximum along each line.
void referencePeaks(const ImageView& image, ScanAxis axis, std::vector<std::uint8_t>& max_value,
                    std::vector<int>& peak) {
  const int lines = axis == ScanAxis::kPerColumn ? image.width : image.height;
  const int along = axis == ScanAxis::kPerColumn ? image.height : image.width;
  max_value.assign(lines, 0);
  peak.assign(lines, 0);
  for (int l = 0; l < lines; ++l) {
    int best = -1;
    for (int a = 0; a < along; ++a) {
      const int x = axis == ScanAxis::kPerColumn ? image.at(l, a) : image.at(a, l);
      if (x > best) {
        best = x;
        peak[l] = a;
      }
    }
    max_value[l] = static_cast<std::uint8_t>(best);
  }
}

std::vector<SimdLevel> supportedLevels() {
  std::vector<SimdLevel> levels;
  for (SimdLevel l :
       {SimdLevel::kScalar, SimdLevel::kSse2, SimdLevel::kAvx2, SimdLevel::kAvx512})
    if (simdLevelSupported(l)) levels.push_back(l);
  return levels;
}

TEST(CoarsePeak, DetectedLevelIsSupported) {
  EXPECT_TRUE(simdLevelSupported(detectSimdLevel()));
  EXPECT_TRUE(simdLevelSupported(SimdLevel::kScalar));
#if defined(__x86_64__)
  EXPECT_TRUE(simdLevelSupported(SimdLevel::kSse2));
  EXPECT_EQ(simdLevelSupported(SimdLevel::kAvx2), __builtin_cpu_supports("avx2") != 0);
  EXPECT_EQ(simdLevelSupported(SimdLevel::kAvx512),
            __builtin_cpu_supports("avx512f") != 0 && __builtin_cpu_supports("avx512bw") != 0);
#endif
}

TEST(CoarsePeak, AllLevelsMatchTheRunningArgmaxOnRandomImages) {
  if (!simdLevelSupported(SimdLevel::kAvx2)) {
    std::cout << "note: AVX2 not available here; comparing scalar and SSE2 only\n";
  }
  struct Case {
    int width, height, padding, levels, block;
  };
  const Case cases[] = {{1, 1, 0, 256, 8},       {5, 7, 3, 256, 8},     {15, 40, 0, 3, 8},
                        {16, 33, 1, 256, 8},     {17, 9, 0, 2, 1},      {31, 64, 5, 256, 8},
                        {32, 17, 0, 4, 8},       {33, 100, 7, 256, 16}, {100, 31, 0, 256, 3},
                        {127, 50, 1, 5, 8},      {129, 70, 0, 256, 8},  {200, 3000, 0, 256, 8},
                        {1280, 1024, 0, 256, 8}, {1280, 64, 64, 2, 8},  {64, 20, 3, 256, 8},
                        {300, 40, 0, 256, 8},    {1343, 33, 5, 256, 8}, {2600, 17, 0, 256, 4}};
  std::uint32_t seed = 1;
  for (const Case& c : cases) {
    const StridedImage image = randomImage(c.width, c.height, c.padding, c.levels, seed++);
    for (ScanAxis axis : {ScanAxis::kPerColumn, ScanAxis::kPerRow}) {
      std::vector<std::uint8_t> ref_max;
      std::vector<int> ref_peak;
      referencePeaks(image.view, axis, ref_max, ref_peak);
      std::vector<std::uint8_t> first_block_max;
      for (SimdLevel level : supportedLevels()) {
        SCOPED_TRACE(::testing::Message()
                     << c.width << "x" << c.height << " stride " << image.view.stride_bytes << " "
                     << toString(level)
                     << (axis == ScanAxis::kPerRow ? " per row" : " per column"));
        CoarsePeaks peaks;
        peaks.resize(axis, c.width, c.height, c.block);
        findCoarsePeaks(image.view, level, peaks);
        ASSERT_EQ(peaks.max_value, ref_max);
        for (int l = 0; l < peaks.line_count; ++l) ASSERT_EQ(peaks.peak[l], ref_peak[l]) << l;
        if (first_block_max.empty()) first_block_max = peaks.block_max;
        ASSERT_EQ(peaks.block_max, first_block_max);  // identical block maxima at every level
        ASSERT_LE(peaks.block_count, 255);
        // Without the block maxima kept (the strongest-peak policy): the same peaks.
        CoarsePeaks lean;
        lean.resize(axis, c.width, c.height, c.block, false);
        findCoarsePeaks(image.view, level, lean);
        ASSERT_EQ(lean.max_value, peaks.max_value);
        ASSERT_EQ(lean.block_index, peaks.block_index);
        ASSERT_EQ(lean.peak, peaks.peak);
      }
    }
  }
}

TEST(CoarsePeak, FirstRowOfTiedMaximaNearBlockBoundaries) {
  // A stripe-like image: each column's maximum sits within a few rows of a block boundary, tied
  // with the rows after it and with a copy in a later block, so that 32 neighbouring columns span
  // one or two blocks (the vector first-row search) or more (its scalar fallback). Heights that
  // end in a partial block, widths with a tail of fewer than 32 columns.
  struct Case {
    int width, height, padding, block, boundary_row, spread;
  };
  const Case cases[] = {{32, 64, 0, 8, 24, 3},   {45, 37, 3, 8, 32, 5},    {100, 64, 0, 5, 20, 2},
                        {1280, 1024, 0, 8, 480, 9}, {1281, 61, 7, 8, 56, 4}, {64, 40, 0, 8, 8, 30}};
  std::uint32_t seed = 21;
  for (const Case& c : cases) {
    StridedImage image = randomImage(c.width, c.height, c.padding, 100, seed++);
    std::mt19937 rng(seed++);
    std::uniform_int_distribution<int> offset(-c.spread, c.spread);
    std::uniform_int_distribution<int> ties(0, 3);
    const int stride = image.view.stride_bytes;
    for (int u = 0; u < c.width; ++u) {
      const int v = std::clamp(c.boundary_row + offset(rng), 0, c.height - 1);
      for (int k = 0, n = ties(rng); k <= n && v + k < c.height; ++k)
        image.bytes[static_cast<std::size_t>(v + k) * stride + u] = 230;
      const int later = v + 2 * c.block + u % 5;  // a tie in a later block: not the first row
      if (later < c.height) image.bytes[static_cast<std::size_t>(later) * stride + u] = 230;
    }
    std::vector<std::uint8_t> ref_max;
    std::vector<int> ref_peak;
    referencePeaks(image.view, ScanAxis::kPerColumn, ref_max, ref_peak);
    for (SimdLevel level : supportedLevels()) {
      SCOPED_TRACE(::testing::Message() << c.width << "x" << c.height << " " << toString(level));
      CoarsePeaks peaks;
      peaks.resize(ScanAxis::kPerColumn, c.width, c.height, c.block);
      findCoarsePeaks(image.view, level, peaks);
      ASSERT_EQ(peaks.max_value, ref_max);
      for (int u = 0; u < c.width; ++u) ASSERT_EQ(peaks.peak[u], ref_peak[u]) << u;
    }
  }
}

TEST(CoarsePeak, SumBytesIsTheSameAtEveryLevel) {
  // Odd widths and strides exercise every tail of the vector loops; two-level images (0 or 255)
  // the widest partial sums.
  std::uint32_t seed = 11;
  for (const auto& [w, h, pad] : {std::array<int, 3>{1, 1, 0}, {63, 5, 1}, {64, 3, 0},
                                   {200, 7, 9}, {1280, 1024, 0}, {1283, 17, 13}}) {
    for (int levels : {256, 2}) {
      StridedImage image = randomImage(w, h, pad, levels, seed++);
      std::uint64_t expected = 0;
      for (int v = 0; v < h; ++v)
        for (int u = 0; u < w; ++u) expected += image.view.row(v)[u];
      for (SimdLevel level : supportedLevels()) {
        EXPECT_EQ(sumBytes(image.view, level), expected) << w << "x" << h << " " << toString(level);
      }
    }
  }
}

TEST(CoarsePeak, BlockLengthGrowsSoThatBlockIndicesFitAByte) {
  CoarsePeaks peaks;
  peaks.resize(ScanAxis::kPerColumn, 4, 4000, 8);
  EXPECT_EQ(peaks.block_len, 16);  // ceil(4000 / 255)
  EXPECT_EQ(peaks.block_count, 250);
  peaks.resize(ScanAxis::kPerRow, 4000, 4, 8);
  EXPECT_EQ(peaks.line_count, 4);
  EXPECT_EQ(peaks.along_count, 4000);
  EXPECT_EQ(peaks.block_len, 16);
}

TEST(CoarsePeak, FindsTheStripeRowOfASyntheticFrame) {
  test::Canvas canvas(640, 480, 5.0);
  const std::vector<double> centre = test::randomCentres(640, 100.0, 380.0, 7);
  test::addStripeAcrossColumns(canvas, centre, 1.5, 200.0);
  const GrayImage image = test::quantize(canvas, 2.0, 8);
  for (SimdLevel level : supportedLevels()) {
    CoarsePeaks peaks;
    peaks.resize(ScanAxis::kPerColumn, image.width, image.height);
    findCoarsePeaks(image.view(), level, peaks);
    for (int u = 0; u < image.width; ++u) EXPECT_LE(std::abs(peaks.peak[u] - centre[u]), 1.5) << u;
  }
}

}  // namespace
}  // namespace lscan::pipeline
