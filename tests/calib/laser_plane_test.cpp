// LaserPlane: normalisation, the paper's form (eq. 11) and back, distances and angles.
#include "calib/laser_plane.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace lscan::calib {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// The paper's calibrated plane, eq. (19).
constexpr PaperPlane kPaperPlane{0.020, 5.269, 167.335};

TEST(LaserPlane, MakeNormalisesAndMakesDistancePositive) {
  const std::optional<LaserPlane> plane = makeLaserPlane(Eigen::Vector3d(0, 0, 2), 10);
  ASSERT_TRUE(plane.has_value());
  EXPECT_EQ(plane->normal_cam, Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(plane->distance_mm, 5.0);

  const std::optional<LaserPlane> scaled = makeLaserPlane(Eigen::Vector3d(3, 0, -4), 10);
  ASSERT_TRUE(scaled.has_value());
  EXPECT_LT((scaled->normal_cam - Eigen::Vector3d(0.6, 0, -0.8)).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(scaled->distance_mm, 2.0);

  const std::optional<LaserPlane> flipped = makeLaserPlane(Eigen::Vector3d(3, 0, -4), -10);
  ASSERT_TRUE(flipped.has_value());
  EXPECT_LT((flipped->normal_cam - Eigen::Vector3d(-0.6, 0, 0.8)).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(flipped->distance_mm, 2.0);

  const std::optional<LaserPlane> negative = makeLaserPlane(Eigen::Vector3d(0, 1, 0), -30);
  ASSERT_TRUE(negative.has_value());
  EXPECT_EQ(negative->normal_cam, Eigen::Vector3d(0, -1, 0));
  EXPECT_EQ(negative->distance_mm, 30.0);

  // The same plane however it is scaled or signed: every point keeps its distance (up to sign).
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-5.0, 5.0);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d n(uni(rng), uni(rng), uni(rng));
    const double d = 20.0 * uni(rng);
    const std::optional<LaserPlane> p = makeLaserPlane(n, d);
    ASSERT_TRUE(p.has_value());
    EXPECT_NEAR(p->normal_cam.norm(), 1.0, 1e-15);
    EXPECT_GE(p->distance_mm, 0.0);
    const Eigen::Vector3d q(uni(rng), uni(rng), uni(rng));
    EXPECT_NEAR(std::abs(signedDistanceMm(*p, q)), std::abs(n.dot(q) - d) / n.norm(), 1e-12);
  }
}

TEST(LaserPlane, MakeRejectsZeroAndNonFiniteNormals) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(makeLaserPlane(Eigen::Vector3d::Zero(), 1.0).has_value());
  EXPECT_FALSE(makeLaserPlane(Eigen::Vector3d(nan, 0, 1), 1.0).has_value());
  EXPECT_FALSE(makeLaserPlane(Eigen::Vector3d(inf, 0, 1), 1.0).has_value());
  EXPECT_FALSE(makeLaserPlane(Eigen::Vector3d(0, 0, 1), nan).has_value());
  EXPECT_FALSE(makeLaserPlane(Eigen::Vector3d(0, 0, 1), inf).has_value());
  // d == 0 is representable (the sign of the normal is then kept).
  const std::optional<LaserPlane> through_centre = makeLaserPlane(Eigen::Vector3d(0, -2, 0), 0.0);
  ASSERT_TRUE(through_centre.has_value());
  EXPECT_EQ(through_centre->normal_cam, Eigen::Vector3d(0, -1, 0));
  EXPECT_EQ(through_centre->distance_mm, 0.0);
}

TEST(LaserPlane, PaperFormRoundTrip) {
  const LaserPlane plane = planeFromPaperForm(kPaperPlane);
  EXPECT_NEAR(plane.normal_cam.norm(), 1.0, 1e-15);
  EXPECT_GT(plane.distance_mm, 0.0);
  const double scale = Eigen::Vector3d(-0.020, -5.269, 1.0).norm();
  EXPECT_NEAR(plane.distance_mm, 167.335 / scale, 1e-12);
  EXPECT_LT((plane.normal_cam - Eigen::Vector3d(-0.020, -5.269, 1.0) / scale).norm(), 1e-15);
  // Points of z = l1 x + l2 y + l3 lie on the normalised plane.
  for (double x : {-50.0, 0.0, 80.0}) {
    for (double y : {-30.0, 0.0, 12.0}) {
      const Eigen::Vector3d p(x, y, 0.020 * x + 5.269 * y + 167.335);
      EXPECT_NEAR(signedDistanceMm(plane, p), 0.0, 1e-12);
    }
  }
  const std::optional<PaperPlane> back = paperFormFromPlane(plane);
  ASSERT_TRUE(back.has_value());
  EXPECT_NEAR(back->l1, kPaperPlane.l1, 1e-12);
  EXPECT_NEAR(back->l2, kPaperPlane.l2, 1e-12);
  EXPECT_NEAR(back->l3_mm, kPaperPlane.l3_mm, 1e-12);

  // Many random planes, including negative l3 (the normal flips, the paper form must not).
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    const PaperPlane paper{3.0 * uni(rng), 6.0 * uni(rng), 500.0 * uni(rng)};
    const std::optional<PaperPlane> again = paperFormFromPlane(planeFromPaperForm(paper));
    ASSERT_TRUE(again.has_value());
    EXPECT_NEAR(again->l1, paper.l1, 1e-12);
    EXPECT_NEAR(again->l2, paper.l2, 1e-12);
    EXPECT_NEAR(again->l3_mm, paper.l3_mm, 1e-12);
  }
}

TEST(LaserPlane, PaperFormRejectsPlanesParallelToTheOpticalAxis) {
  const LaserPlane parallel{Eigen::Vector3d(0, 1, 0), 30.0};
  EXPECT_FALSE(paperFormFromPlane(parallel).has_value());
  const LaserPlane nearly{Eigen::Vector3d(0, 1, 1e-12).normalized(), 30.0};
  EXPECT_FALSE(paperFormFromPlane(nearly).has_value());
  EXPECT_TRUE(paperFormFromPlane(nearly, 1e-13).has_value());
  const LaserPlane tilted{Eigen::Vector3d(0, 1, 1e-6).normalized(), 30.0};
  const std::optional<PaperPlane> steep = paperFormFromPlane(tilted);
  ASSERT_TRUE(steep.has_value());
  EXPECT_NEAR(steep->l2, -1e6, 1e-3);
}

TEST(LaserPlane, SignedDistanceAndAngle) {
  const LaserPlane plane{Eigen::Vector3d(0, 0, 1), 100.0};
  EXPECT_EQ(signedDistanceMm(plane, Eigen::Vector3d(5, -3, 130)), 30.0);
  EXPECT_EQ(signedDistanceMm(plane, Eigen::Vector3d(5, -3, 40)), -60.0);
  EXPECT_EQ(signedDistanceMm(plane, Eigen::Vector3d::Zero()), -100.0);

  const LaserPlane flipped{Eigen::Vector3d(0, 0, -1), 5.0};
  EXPECT_NEAR(angleBetweenRad(plane, flipped), 0.0, 1e-15);
  EXPECT_NEAR(angleBetweenRad(plane, plane), 0.0, 1e-15);
  const LaserPlane side{Eigen::Vector3d(1, 0, 0), 5.0};
  EXPECT_NEAR(angleBetweenRad(plane, side), kPi / 2, 1e-15);
  for (double angle : {1e-9, 1e-4, 0.3, 1.2, kPi / 2 - 1e-9}) {
    const LaserPlane a{Eigen::Vector3d(0, std::sin(angle), std::cos(angle)), 10.0};
    const LaserPlane b{Eigen::Vector3d(0, -std::sin(angle), -std::cos(angle)), 10.0};
    EXPECT_NEAR(angleBetweenRad(plane, a), angle, 1e-15 + 1e-15 * angle);
    EXPECT_NEAR(angleBetweenRad(plane, b), angle, 1e-15 + 1e-15 * angle);
  }
}

}  // namespace
}  // namespace lscan::calib
