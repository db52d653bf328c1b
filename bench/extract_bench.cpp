// Stripe extraction on a synthetic 1280 x 1024 Mono8 frame, single thread, against a memory-read
// baseline that sums every byte of the same frame with a vector loop (pipeline::sumBytes). "hot": the same frame every
// iteration (it stays in the cache hierarchy); "cold": 48 copies in turn (64 MB, more than the
// last-level cache), so every frame comes from DRAM as in a live stream.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "pipeline/coarse_peak.hpp"
#include "pipeline/profile_filter.hpp"
#include "pipeline/stripe_extractor.hpp"

namespace {

using lscan::ImageView;
using namespace lscan::pipeline;

constexpr int kWidth = 1280;
constexpr int kHeight = 1024;
constexpr int kColdFrames = 48;

// The paper's near-horizontal stripe: a gently curved line with sigma 1.6 px, 200 DN peak,
// background 10 DN and 2 DN noise.
std::vector<std::uint8_t> renderFrame() {
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(kWidth) * kHeight);
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, 2.0);
  const double sigma = 1.6;
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const double c = 480.0 + 0.05 * u + 25.0 * std::sin(u * 0.006);
      const double d = (v - c) / sigma;
      const double x = 10.0 + 200.0 * std::exp(-0.5 * d * d) + noise(rng);
      pixels[static_cast<std::size_t>(v) * kWidth + u] =
          static_cast<std::uint8_t>(std::clamp(std::lround(x), 0L, 255L));
    }
  }
  return pixels;
}

const std::vector<std::uint8_t>& hotFrame() {
  static const std::vector<std::uint8_t> frame = renderFrame();
  return frame;
}

const std::vector<std::uint8_t>& coldFrames() {
  static const std::vector<std::uint8_t> frames = [] {
    const std::vector<std::uint8_t>& one = hotFrame();
    std::vector<std::uint8_t> all;
    all.reserve(one.size() * kColdFrames);
    for (int i = 0; i < kColdFrames; ++i) all.insert(all.end(), one.begin(), one.end());
    return all;
  }();
  return frames;
}

ImageView view(const std::uint8_t* data) { return {data, kWidth, kHeight, kWidth}; }

// --- memory-read baseline: pipeline::sumBytes, the sum of all bytes -----------------------------
// At every level: the fastest cold read is the bound (`lscan bench` takes the fastest too; on Zen 4
// the 512-bit loads read a cold frame slower than the 256-bit ones).

const std::uint8_t* frameFor(bool cold, std::int64_t iteration) {
  if (!cold) return hotFrame().data();
  return coldFrames().data() + static_cast<std::size_t>(iteration % kColdFrames) * kWidth * kHeight;
}

void finish(benchmark::State& state) {
  state.SetItemsProcessed(state.iterations());  // items = frames
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(kWidth) * kHeight);
}

void BM_MemoryRead(benchmark::State& state, SimdLevel level, bool cold) {
  if (!simdLevelSupported(level)) {
    state.SkipWithError("instruction set not supported");
    return;
  }
  std::int64_t i = 0;
  for (auto _ : state) {
    std::uint64_t s = sumBytes(view(frameFor(cold, i++)), level);
    benchmark::DoNotOptimize(s);
  }
  finish(state);
}

void BM_CoarsePeak(benchmark::State& state, SimdLevel level, bool cold) {
  if (!simdLevelSupported(level)) {
    state.SkipWithError("instruction set not supported");
    return;
  }
  CoarsePeaks peaks;
  peaks.resize(ScanAxis::kPerColumn, kWidth, kHeight);
  std::int64_t i = 0;
  for (auto _ : state) {
    findCoarsePeaks(view(frameFor(cold, i++)), level, peaks);
    benchmark::DoNotOptimize(peaks.peak.data());
    benchmark::ClobberMemory();
  }
  finish(state);
}

void BM_Extract(benchmark::State& state, SubpixelMethod method, PeakPolicy policy, SimdLevel level,
                bool cold, bool filter) {
  if (!simdLevelSupported(level)) {
    state.SkipWithError("instruction set not supported");
    return;
  }
  StripeExtractorOptions options;
  options.method = method;
  options.policy = policy;
  options.simd = level;
  StripeExtractor extractor(kWidth, kHeight, options);
  StripeProfile profile;
  extractor.extract(view(hotFrame().data()), profile);  // sizes the profile once
  int valid = 0;
  std::int64_t i = 0;
  for (auto _ : state) {
    extractor.extract(view(frameFor(cold, i++)), profile);
    if (filter) filterProfile(profile);
    benchmark::DoNotOptimize(profile.position_px.data());
    benchmark::ClobberMemory();
  }
  valid = profile.validCount();
  state.counters["points"] = valid;
  finish(state);
}

// The sub-pixel step alone (StripeExtractor::refinePeaks) on the coarse peaks of the frame: what
// Extract adds to CoarsePeak.
void BM_Refine(benchmark::State& state, SubpixelMethod method, SimdLevel level, bool cold) {
  if (!simdLevelSupported(level)) {
    state.SkipWithError("instruction set not supported");
    return;
  }
  StripeExtractorOptions options;
  options.method = method;
  options.simd = level;
  StripeExtractor extractor(kWidth, kHeight, options);
  StripeProfile profile;
  // Every frame of the cold set is a copy of the hot one: one coarse pass serves them all.
  extractor.extract(view(hotFrame().data()), profile);
  std::int64_t i = 0;
  for (auto _ : state) {
    extractor.refinePeaks(view(frameFor(cold, i++)), profile);
    benchmark::DoNotOptimize(profile.position_px.data());
    benchmark::ClobberMemory();
  }
  state.counters["points"] = profile.validCount();
  finish(state);
}

constexpr SimdLevel kSse2 = SimdLevel::kSse2;
constexpr SimdLevel kAvx2 = SimdLevel::kAvx2;
constexpr SimdLevel kAvx512 = SimdLevel::kAvx512;
constexpr SimdLevel kScalar = SimdLevel::kScalar;
constexpr auto kCentroid = SubpixelMethod::kGrayCentroid;
constexpr auto kSteger = SubpixelMethod::kSteger;

BENCHMARK_CAPTURE(BM_MemoryRead, sse2_hot, kSse2, false);
BENCHMARK_CAPTURE(BM_MemoryRead, sse2_cold, kSse2, true);
BENCHMARK_CAPTURE(BM_MemoryRead, avx2_hot, kAvx2, false);
BENCHMARK_CAPTURE(BM_MemoryRead, avx2_cold, kAvx2, true);
BENCHMARK_CAPTURE(BM_MemoryRead, avx512_hot, kAvx512, false);
BENCHMARK_CAPTURE(BM_MemoryRead, avx512_cold, kAvx512, true);
BENCHMARK_CAPTURE(BM_CoarsePeak, scalar_hot, kScalar, false);
BENCHMARK_CAPTURE(BM_CoarsePeak, sse2_hot, kSse2, false);
BENCHMARK_CAPTURE(BM_CoarsePeak, avx2_hot, kAvx2, false);
BENCHMARK_CAPTURE(BM_CoarsePeak, avx2_cold, kAvx2, true);
BENCHMARK_CAPTURE(BM_CoarsePeak, avx512_hot, kAvx512, false);
BENCHMARK_CAPTURE(BM_CoarsePeak, avx512_cold, kAvx512, true);
BENCHMARK_CAPTURE(BM_Extract, centroid_sse2_hot, kCentroid, PeakPolicy::kStrongest, kSse2, false,
                  false);
BENCHMARK_CAPTURE(BM_Extract, centroid_avx2_hot, kCentroid, PeakPolicy::kStrongest, kAvx2, false,
                  false);
BENCHMARK_CAPTURE(BM_Extract, steger_sse2_hot, kSteger, PeakPolicy::kStrongest, kSse2, false,
                  false);
BENCHMARK_CAPTURE(BM_Extract, steger_avx2_hot, kSteger, PeakPolicy::kStrongest, kAvx2, false,
                  false);
BENCHMARK_CAPTURE(BM_Extract, steger_avx2_cold, kSteger, PeakPolicy::kStrongest, kAvx2, true,
                  false);
BENCHMARK_CAPTURE(BM_Extract, steger_avx512_hot, kSteger, PeakPolicy::kStrongest, kAvx512, false,
                  false);
BENCHMARK_CAPTURE(BM_Extract, steger_avx512_cold, kSteger, PeakPolicy::kStrongest, kAvx512, true,
                  false);
BENCHMARK_CAPTURE(BM_Refine, centroid_sse2_hot, kCentroid, kSse2, false);
BENCHMARK_CAPTURE(BM_Refine, centroid_avx2_hot, kCentroid, kAvx2, false);
BENCHMARK_CAPTURE(BM_Refine, steger_sse2_hot, kSteger, kSse2, false);
BENCHMARK_CAPTURE(BM_Refine, steger_avx2_hot, kSteger, kAvx2, false);
BENCHMARK_CAPTURE(BM_Refine, steger_avx2_cold, kSteger, kAvx2, true);
BENCHMARK_CAPTURE(BM_Refine, centroid_avx512_hot, kCentroid, kAvx512, false);
BENCHMARK_CAPTURE(BM_Refine, steger_avx512_hot, kSteger, kAvx512, false);
BENCHMARK_CAPTURE(BM_Refine, steger_avx512_cold, kSteger, kAvx512, true);
BENCHMARK_CAPTURE(BM_Extract, steger_nearest_avx2_hot, kSteger, PeakPolicy::kNearestToNeighbours,
                  kAvx2, false, false);
BENCHMARK_CAPTURE(BM_Extract, steger_filter_avx2_hot, kSteger, PeakPolicy::kStrongest, kAvx2, false,
                  true);

}  // namespace

BENCHMARK_MAIN();
