// The digital twin's render times on one thread (issue 3 asks < 20 ms a 1280 x 1024 frame):
//   board:      a clear board image of calibration step 2 (ImageRenderer, ImageKind::kClear)
//   laser:      the laser image of the same view (ImageKind::kLaserCalibration: scene + stripe)
//   laser_only: a laser-only frame of that view (ImageKind::kLaserScan)
//   scan:       a frame of `simulate scan` over the prism target (ScanRenderer)
// each with default noise and noise-free. Run e.g.
//   build/bin/twin_bench --benchmark_repetitions=7 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cstdint>
#include <memory>

#include "sim/image_renderer.hpp"
#include "sim/prism_model.hpp"
#include "sim/procedure.hpp"
#include "sim/scan_generator.hpp"
#include "sim/scenario.hpp"

namespace {

using namespace lscan::sim;

Scenario scenarioFor(bool noise_free) {
  Scenario s = defaultScenario();
  s.imaging.noise_free = noise_free;
  return s;
}

/// One renderer per noise setting (its ray table takes ~0.3 s to build).
const ImageRenderer& renderer(bool noise_free) {
  static const ImageRenderer noisy(scenarioFor(false));
  static const ImageRenderer clean(scenarioFor(true));
  return noise_free ? clean : noisy;
}

void renderView(benchmark::State& state, ImageKind kind) {
  const bool noise_free = state.range(0) != 0;
  const ImageRenderer& r = renderer(noise_free);
  const ProcedurePlan plan = planCalibration(r.scenario());
  if (!plan.valid) {
    state.SkipWithError("calibration plan invalid");
    return;
  }
  // The first step-2 view: the board tilted under the camera, the stripe across it.
  const PlannedView& view = plan.views.at(4);
  const SceneView scene = viewScene(r.scenario(), plan, view);
  RenderBuffers buffers;
  lscan::GrayImage image;
  std::uint64_t seed = 1;
  for (auto _ : state) {
    r.renderInto(scene, kind, seed++, buffers, image);
    benchmark::DoNotOptimize(image.pixels.data());
  }
}

void BM_BoardImage(benchmark::State& state) { renderView(state, ImageKind::kClear); }
void BM_LaserImage(benchmark::State& state) { renderView(state, ImageKind::kLaserCalibration); }
void BM_LaserOnlyImage(benchmark::State& state) { renderView(state, ImageKind::kLaserScan); }

void BM_ScanFrame(benchmark::State& state) {
  const Scenario s = scenarioFor(state.range(0) != 0);
  const ScanPlan plan = planScan(s, s.scan, 1);
  if (!plan.valid) {
    state.SkipWithError("scan plan invalid");
    return;
  }
  const ScanRenderer scan(s, s.scan, prismTargetMesh(), plan.T_base_object, plan.T_base_platform);
  // The middle frame: the stripe crosses the prism.
  const std::int64_t t = plan.frame_t_ns[plan.frame_t_ns.size() / 2];
  const Eigen::Isometry3d T_base_cam = plan.trueTBaseEnd(t, s) * s.T_end_cam;
  lscan::GrayImage image;
  std::uint64_t seed = 1;
  for (auto _ : state) {
    scan.render(T_base_cam, seed++, image);
    benchmark::DoNotOptimize(image.pixels.data());
  }
}

}  // namespace

// Arg: 0 = default noise, 1 = noise-free.
BENCHMARK(BM_BoardImage)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LaserImage)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LaserOnlyImage)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ScanFrame)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
