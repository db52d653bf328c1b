// The closest-point structure against brute force; the plane a residual uses near an edge.

#include "registration/registration_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include "registration/model_sampling.hpp"
#include "test_shapes.hpp"

namespace lscan::registration {
namespace {

int bruteForceClosest(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& q) {
  int best = 0;
  double best_d2 = (points[0] - q).squaredNorm();
  for (size_t i = 1; i < points.size(); ++i) {
    const double d2 = (points[i] - q).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best = static_cast<int>(i);
    }
  }
  return best;
}

struct Agreement {
  double exact_share;
  double worst_excess_mm;
};

/// Share of queries (model points moved by up to `offset_mm` per axis) where closestPoint finds a
/// point as close as brute force does, and the worst extra distance otherwise.
Agreement agreement(const RegistrationModel& model, double offset_mm, uint64_t seed) {
  const std::vector<Eigen::Vector3d>& points = model.points_mm();
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<size_t> pick(0, points.size() - 1);
  std::uniform_real_distribution<double> offset(-offset_mm, offset_mm);
  int exact = 0;
  double worst = 0.0;
  const int queries = 3000;
  for (int k = 0; k < queries; ++k) {
    const Eigen::Vector3d q =
        points[pick(rng)] + Eigen::Vector3d(offset(rng), offset(rng), offset(rng));
    const int got = model.closestPoint(q);
    const int want = bruteForceClosest(points, q);
    EXPECT_GE(got, 0);
    if (got < 0) continue;
    const double excess = (points[static_cast<size_t>(got)] - q).norm() -
                          (points[static_cast<size_t>(want)] - q).norm();
    if (excess <= 0.0) ++exact;
    worst = std::max(worst, excess);
  }
  return {static_cast<double>(exact) / queries, worst};
}

TEST(RegistrationModel, ClosestPointMatchesBruteForce) {
  const OrientedCloud cloud =
      sampleSurface(test::makeNotchedPrism(), {.point_count = 8000, .seed = 5});
  RegistrationModelOptions options;
  options.band_mm = 10.0;
  const RegistrationModel model(cloud, options);
  EXPECT_GT(model.spacing_mm(), 0.1);
  EXPECT_LT(model.spacing_mm(), 2.0);
  // Near the surface (where ICP's final iterations query): exact.
  const Agreement near = agreement(model, 1.0, 11);
  EXPECT_GE(near.exact_share, 0.999) << "worst excess " << near.worst_excess_mm << " mm";
  EXPECT_LT(near.worst_excess_mm, 1e-12);
  // Far from it the greedy descent may stop in a local minimum a few mm off (only the first,
  // wide-gated ICP iterations query there).
  const Agreement far = agreement(model, 6.0, 12);
  EXPECT_GE(far.exact_share, 0.95);
  EXPECT_LT(far.worst_excess_mm, 4.0);
  std::printf(
      "[ closest ] exact share: %.4f within 1 mm (worst excess %.3f mm), %.4f within 6 mm "
      "(worst excess %.2f mm)\n",
      near.exact_share, near.worst_excess_mm, far.exact_share, far.worst_excess_mm);
  // A point of the model is its own closest point; the model holds the same points, reordered.
  ASSERT_EQ(model.size(), cloud.size());
  for (size_t i = 0; i < model.size(); i += 97)
    EXPECT_EQ(model.closestPoint(model.points_mm()[i]), static_cast<int>(i));
  std::vector<Eigen::Vector3d> a = cloud.points_mm, b = model.points_mm();
  auto lexical = [](const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
    return std::lexicographical_compare(u.data(), u.data() + 3, v.data(), v.data() + 3);
  };
  std::sort(a.begin(), a.end(), lexical);
  std::sort(b.begin(), b.end(), lexical);
  EXPECT_EQ(a, b);
}

// The margin is a guarantee: a query moved by less than it (in any direction) gets the same
// answer from a descent started there. It is not vacuous: near the surface nearly all margins
// exceed the micron-sized moves of ICP's last iterations, and it is as large as it can be: half
// the gap to the nearest other model point (whenever that is a graph neighbour: nearly always).
TEST(RegistrationModel, MarginBoundsHowFarAQueryCanMoveBeforeItsAnswerChanges) {
  const OrientedCloud cloud =
      sampleSurface(test::makeNotchedPrism(), {.point_count = 8000, .seed = 5});
  const RegistrationModel model(cloud);
  const std::vector<Eigen::Vector3d>& points = model.points_mm();
  std::mt19937_64 rng(13);
  std::uniform_int_distribution<size_t> pick(0, points.size() - 1);
  std::uniform_real_distribution<double> offset(-0.5, 0.5);
  std::normal_distribution<double> normal(0.0, 1.0);
  int above_micron = 0, within_half_gap = 0;
  const int queries = 1000;
  for (int k = 0; k < queries; ++k) {
    const Eigen::Vector3d q =
        points[pick(rng)] + Eigen::Vector3d(offset(rng), offset(rng), offset(rng));
    const NearestPoint a = model.closestPointWithMargin(q, -1);
    ASSERT_GE(a.index, 0);
    EXPECT_EQ(a.index, model.closestPoint(q));
    EXPECT_GE(a.margin_mm, 0.0);
    if (a.margin_mm > 1e-3) ++above_micron;
    for (int m = 0; m < 8; ++m) {
      const Eigen::Vector3d dir =
          Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
      const Eigen::Vector3d moved = q + 0.999 * a.margin_mm * dir;
      EXPECT_EQ(model.closestPointFrom(moved, a.index), a.index) << "query " << k;
    }
    const int want = bruteForceClosest(points, q);
    double rival_d = 1e300;
    for (size_t i = 0; i < points.size(); ++i)
      if (i != static_cast<size_t>(want)) rival_d = std::min(rival_d, (points[i] - q).norm());
    const double half_gap = 0.5 * (rival_d - (points[static_cast<size_t>(want)] - q).norm());
    if (a.index == want && a.margin_mm <= half_gap + 1e-12) ++within_half_gap;
  }
  std::printf(
      "[ margin ] %.3f of the margins above 1 micron, %.3f within half the gap to the "
      "nearest rival\n",
      static_cast<double>(above_micron) / queries, static_cast<double>(within_half_gap) / queries);
  EXPECT_GT(above_micron, queries * 9 / 10);
  EXPECT_GE(within_half_gap, queries * 99 / 100);
}

TEST(RegistrationModel, QueriesOutsideTheBandHaveNoAnswer) {
  const OrientedCloud cloud =
      sampleSurface(test::makeNotchedPrism(), {.point_count = 2000, .seed = 5});
  RegistrationModelOptions options;
  options.band_mm = 5.0;
  const RegistrationModel model(cloud, options);
  EXPECT_EQ(model.closestPoint(Eigen::Vector3d(40, 25, 100)), -1);
  EXPECT_EQ(model.closestPoint(Eigen::Vector3d(-1000, 0, 0)), -1);
  EXPECT_EQ(model.closestPoint(Eigen::Vector3d(std::nan(""), 0, 0)), -1);
  EXPECT_GE(model.closestPoint(Eigen::Vector3d(40, 25, 33)), 0);
}

TEST(RegistrationModel, RejectsUnusableClouds) {
  OrientedCloud tiny;
  tiny.points_mm = {{0, 0, 0}, {1, 0, 0}};
  tiny.normals = {{0, 0, 1}, {0, 0, 1}};
  EXPECT_THROW(RegistrationModel{tiny}, std::invalid_argument);
  OrientedCloud cloud = sampleSurface(test::makeNotchedPrism(), {.point_count = 100, .seed = 5});
  cloud.normals[3] *= 2.0;
  EXPECT_THROW(RegistrationModel{cloud}, std::invalid_argument);
}

// Points lying on the top face of a box near its edges: their nearest model sample is often one
// on a wall (the sampled surface ends at a random distance from the edge), whose plane would put a
// residual of up to the sample spacing on a point that lies on the surface. planePoint gives the
// top face's plane, residual 0, for every one of them; away from creases it is the nearest sample.
TEST(RegistrationModel, PlanePointIsThePlaneOfTheQuerysOwnFaceNearAnEdge) {
  const RegistrationModel model(sampleSurface(test::makeBox(40, 30, 20), {.point_count = 20000}));
  EXPECT_GT(model.creasePointCount(), 0u);
  EXPECT_LT(model.creasePointCount(), model.size() / 4);
  const double s = model.spacing_mm();
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> along(-15.0, 15.0), in(0.0, 1.5 * s);
  int wall_nearest = 0;
  double worst_nearest_r = 0.0;
  for (int k = 0; k < 2000; ++k) {
    // On the top face (z = 20), within 1.5 spacings of the x = 20 edge.
    const Eigen::Vector3d q(20.0 - in(rng), 0.9 * along(rng), 20.0);
    const int nearest = model.closestPoint(q);
    ASSERT_GE(nearest, 0);
    const auto n = static_cast<std::size_t>(nearest);
    if (model.normals()[n].z() < 0.5) {
      ++wall_nearest;
      worst_nearest_r =
          std::max(worst_nearest_r, std::abs(model.normals()[n].dot(q - model.points_mm()[n])));
    }
    const int own = model.planePoint(q, nearest);
    ASSERT_GE(own, 0);
    const auto o = static_cast<std::size_t>(own);
    EXPECT_GT(model.normals()[o].z(), 0.999);
    EXPECT_NEAR(model.normals()[o].dot(q - model.points_mm()[o]), 0.0, 1e-9);
  }
  EXPECT_GT(wall_nearest, 50);          // the case exists
  EXPECT_GT(worst_nearest_r, 0.3 * s);  // and its residual is of the spacing's size
  // Mid-face queries (no crease within the neighbour graph's reach): the nearest sample itself.
  for (int k = 0; k < 500; ++k) {
    const Eigen::Vector3d q(0.5 * along(rng), 0.5 * along(rng), 20.0 + 0.1 * (in(rng) - s));
    const int nearest = model.closestPoint(q);
    EXPECT_EQ(model.planePoint(q, nearest), nearest);
  }
  EXPECT_EQ(model.planePoint(Eigen::Vector3d::Zero(), -1), -1);
}

// A curved face is not a crease: on a 48-sided cylinder's side (7.5 deg between facets) the
// nearest sample's plane is kept.
TEST(RegistrationModel, PlanePointKeepsTheNearestSampleOnACurvedFace) {
  const RegistrationModel model(sampleSurface(test::makeCylinder(20, 30), {.point_count = 20000}));
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> angle(0.0, 6.283185307179586), height(8.0, 22.0);
  for (int k = 0; k < 500; ++k) {
    const double a = angle(rng);
    const Eigen::Vector3d q(20.0 * std::cos(a), 20.0 * std::sin(a), height(rng));
    const int nearest = model.closestPoint(q);
    EXPECT_EQ(model.planePoint(q, nearest), nearest);
  }
}

}  // namespace
}  // namespace lscan::registration
