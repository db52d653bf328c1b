// PartSweptDetector on a synthetic sweep with known truth: stripes across a tilted, noisy support
// plane and a 24 mm tall box on it, 8 stripes a chunk. It proposes exactly the chunks wholly past
// the box, never one on it or before it; a sweep that starts on the box has no start plane; a
// viewpoint below the plane puts the box on the wrong side (no part); empty chunks and non-finite
// points are skipped.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "apps/line/part_swept_detector.hpp"

namespace lscan::apps {
namespace {

struct SyntheticSweep {
  Eigen::Vector3d origin_base_mm{50.0, -200.0, 240.0};
  Eigen::Vector3d normal_base = Eigen::Vector3d(0.02, -0.01, 1.0).normalized();
  double box_v_min_mm = 20.0, box_v_max_mm = 59.9;  // along the sweep
  double box_u_half_mm = 30.05;                     // across it (off the 0.2 mm grid)
  double box_height_mm = 24.0;
  double stripe_step_mm = 0.5;  // sweep travel per frame
  int frames_per_chunk = 8;
  std::mt19937 rng{17};

  Eigen::Vector3d u() const { return normal_base.unitOrthogonal(); }
  Eigen::Vector3d v() const { return normal_base.cross(u()); }

  /// The points of chunk k: 8 stripes of 1001 points each across the sweep.
  std::vector<Eigen::Vector3d> chunk(int k) {
    std::normal_distribution<double> noise(0.0, 0.03);
    std::vector<Eigen::Vector3d> points;
    for (int f = 0; f < frames_per_chunk; ++f) {
      const double v_mm = stripe_step_mm * (k * frames_per_chunk + f);
      for (int i = 0; i <= 1000; ++i) {
        const double u_mm = -100.0 + 0.2 * i;
        const bool on_box =
            std::abs(u_mm) <= box_u_half_mm && v_mm >= box_v_min_mm && v_mm <= box_v_max_mm;
        const double h_mm = (on_box ? box_height_mm : 0.0) + noise(rng);
        points.push_back(origin_base_mm + u_mm * u() + v_mm * v() + h_mm * normal_base);
      }
    }
    return points;
  }
  /// Chunks 0..k-1 lie wholly before or on the box; k is the first wholly past it.
  int firstChunkPastBox() const {
    const int first_frame = static_cast<int>(std::floor(box_v_max_mm / stripe_step_mm)) + 1;
    return (first_frame + frames_per_chunk - 1) / frames_per_chunk;
  }
};

TEST(PartSweptDetector, ProposesExactlyTheChunksWhollyPastThePart) {
  SyntheticSweep sweep;
  PartSweptDetector detector;
  const int past = sweep.firstChunkPastBox();
  ASSERT_EQ(past, 15);
  const Eigen::Vector3d viewpoint = sweep.origin_base_mm + 1000.0 * sweep.normal_base;
  for (int k = 0; k < past + 4; ++k) {
    const std::vector<Eigen::Vector3d> points = sweep.chunk(k);
    EXPECT_EQ(detector.addChunk(points, viewpoint), k >= past) << "chunk " << k;
    EXPECT_TRUE(detector.hasStartPlane());
    EXPECT_FALSE(detector.failed());
  }
  // The box's top: 61 points a stripe (|u| <= 30 mm) on stripes 40..119. Its points above twice
  // keep_above_mm are exactly those (the noise is 0.03 mm).
  EXPECT_EQ(detector.partPoints(), 301L * 80L);
  // reset(): a new sweep starts from nothing.
  detector.reset();
  EXPECT_FALSE(detector.hasStartPlane());
  EXPECT_EQ(detector.partPoints(), 0);
}

TEST(PartSweptDetector, ASweepStartingOnThePartHasNoStartPlane) {
  SyntheticSweep sweep;
  sweep.box_v_min_mm = 0.0;
  sweep.box_v_max_mm = 30.0;
  sweep.box_u_half_mm = 80.0;  // 80 % of the first chunk on the box's top, 20 % on the plane
  PartSweptDetector detector;
  const Eigen::Vector3d viewpoint = sweep.origin_base_mm + 1000.0 * sweep.normal_base;
  for (int k = 0; k < 12; ++k) {
    EXPECT_FALSE(detector.addChunk(sweep.chunk(k), viewpoint)) << "chunk " << k;
  }
  EXPECT_TRUE(detector.failed());
  EXPECT_FALSE(detector.hasStartPlane());
}

TEST(PartSweptDetector, AViewpointBelowThePlaneSeesNoPartAboveIt) {
  SyntheticSweep sweep;
  PartSweptDetector detector;
  const Eigen::Vector3d below = sweep.origin_base_mm - 1000.0 * sweep.normal_base;
  for (int k = 0; k < sweep.firstChunkPastBox() + 4; ++k) {
    EXPECT_FALSE(detector.addChunk(sweep.chunk(k), below)) << "chunk " << k;
  }
  EXPECT_TRUE(detector.hasStartPlane());
  EXPECT_EQ(detector.partPoints(), 0);
}

TEST(PartSweptDetector, EmptyChunksWaitAndNonFinitePointsAreSkipped) {
  SyntheticSweep sweep;
  PartSweptDetector detector;
  const Eigen::Vector3d viewpoint = sweep.origin_base_mm + 1000.0 * sweep.normal_base;
  EXPECT_FALSE(detector.addChunk({}, viewpoint));
  std::vector<Eigen::Vector3d> few(99, sweep.origin_base_mm);
  EXPECT_FALSE(detector.addChunk(few, viewpoint));  // < 100 points: no plane yet, no failure
  EXPECT_FALSE(detector.hasStartPlane());
  EXPECT_FALSE(detector.failed());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const int past = sweep.firstChunkPastBox();
  for (int k = 0; k <= past; ++k) {
    std::vector<Eigen::Vector3d> points = sweep.chunk(k);
    for (std::size_t i = 0; i < points.size(); i += 7) points[i] = Eigen::Vector3d(nan, 0, 0);
    EXPECT_EQ(detector.addChunk(points, viewpoint), k == past) << "chunk " << k;
  }
  EXPECT_TRUE(detector.hasStartPlane());
  EXPECT_GT(detector.partPoints(), 0);
}

}  // namespace
}  // namespace lscan::apps
