// The model's symmetry found from its surface: a cylinder is axial with a flip (closed both
// ends), a plain 70 x 45 x 30 block has the 4 rotations of its three 2-fold axes, a square
// block 8, the notched prism none; canonicalPose picks the same pose from every equivalent one;
// differenceUpToSymmetry is zero between equivalent poses and the plain difference otherwise;
// ICP with the free rotation left out registers a cylinder that it otherwise refuses.
#include "registration/model_symmetry.hpp"

#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "registration/icp.hpp"
#include "registration/model_sampling.hpp"
#include "test_shapes.hpp"

namespace lscan::registration {
namespace {

RegistrationModel modelOf(const TriangleMesh& mesh) {
  SurfaceSamplingOptions sampling;
  sampling.point_count = 30000;
  return RegistrationModel(sampleSurface(mesh, sampling));
}

Eigen::Isometry3d rotationAboutLine(const Eigen::Vector3d& axis, const Eigen::Vector3d& point,
                                    double angle) {
  Eigen::Isometry3d S = Eigen::Isometry3d::Identity();
  S.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  S.translation() = point - S.linear() * point;
  return S;
}

TEST(ModelSymmetry, CylinderIsAxialWithAFlip) {
  const RegistrationModel model = modelOf(test::makeCylinder(20, 40));
  const ModelSymmetry s = detectSymmetry(model);
  EXPECT_TRUE(s.axial);
  EXPECT_GT(std::abs(s.axis_model.z()), 0.999);
  EXPECT_NEAR(s.point_model_mm.x(), 0.0, 0.2);
  EXPECT_NEAR(s.point_model_mm.y(), 0.0, 0.2);
  EXPECT_EQ(s.order(), 2);  // identity and the flip end over end
  EXPECT_EQ(s.name(), "axial + flip");
}

TEST(ModelSymmetry, BlocksHaveTheirDiscreteGroups) {
  const ModelSymmetry block = detectSymmetry(modelOf(test::makeBox(70, 45, 30)));
  EXPECT_FALSE(block.axial);
  EXPECT_EQ(block.order(), 4);
  EXPECT_EQ(block.name(), "discrete");
  const ModelSymmetry square = detectSymmetry(modelOf(test::makeBox(40, 40, 20)));
  EXPECT_FALSE(square.axial);
  EXPECT_EQ(square.order(), 8);
  // Every element maps the model onto itself.
  const RegistrationModel model = modelOf(test::makeBox(40, 40, 20));
  for (const Eigen::Isometry3d& S : square.S_model_model) EXPECT_GE(selfMatchShare(model, S), SymmetryOptions{}.min_share);
}

TEST(ModelSymmetry, AsymmetricPrismHasNone) {
  const RegistrationModel model = modelOf(test::makeNotchedPrism());
  const ModelSymmetry s = detectSymmetry(model);
  EXPECT_TRUE(s.none()) << s.name() << " " << s.order();
  // Its nearest symmetry, the turn about z, leaves much of the surface unmatched.
  EXPECT_LT(selfMatchShare(model, rotationAboutLine(Eigen::Vector3d::UnitZ(), model.centroid_mm(),
                                                    std::numbers::pi)),
            0.9);
}

TEST(ModelSymmetry, CanonicalPoseIsTheSameForEveryEquivalentPose) {
  std::mt19937_64 rng(7);
  for (const TriangleMesh& mesh : {test::makeCylinder(20, 40), test::makeBox(70, 45, 30)}) {
    const RegistrationModel model = modelOf(mesh);
    const ModelSymmetry s = detectSymmetry(model);
    ASSERT_FALSE(s.none());
    for (int k = 0; k < 5; ++k) {
      const Eigen::Isometry3d T = test::randomPose(rng, 3.0, 200.0);
      const Eigen::Isometry3d canonical = canonicalPose(s, T);
      for (const Eigen::Isometry3d& S : s.S_model_model) {
        Eigen::Isometry3d other = T * S;
        if (s.axial) other = other * rotationAboutLine(s.axis_model, s.point_model_mm, 0.3 + k);
        const Eigen::Isometry3d c2 = canonicalPose(s, other);
        EXPECT_LT((c2.matrix() - canonical.matrix()).norm(), 1e-6);
        const SymmetricDifference d =
            differenceUpToSymmetry(s, other, T, Eigen::Vector3d::Zero());
        EXPECT_LT(d.translation_mm, 1e-6);
        EXPECT_LT(d.rotation_rad, 1e-6);
      }
      // A real difference is still seen: 1 mm and 0.5 deg about an axis square to the free one.
      Eigen::Isometry3d moved = T;
      moved.translation() += Eigen::Vector3d(1, 0, 0);
      moved.linear() = moved.linear() *
                       Eigen::AngleAxisd(0.5 * std::numbers::pi / 180, Eigen::Vector3d::UnitX())
                           .toRotationMatrix();
      const SymmetricDifference d = differenceUpToSymmetry(s, moved, T, Eigen::Vector3d::Zero());
      EXPECT_NEAR(d.rotation_rad, 0.5 * std::numbers::pi / 180, 1e-6);
      EXPECT_GT(d.translation_mm, 0.9);
    }
  }
}

TEST(ModelSymmetry, IcpWithTheFreeRotationRegistersACylinder) {
  const TriangleMesh mesh = test::makeCylinder(20, 40);
  const RegistrationModel model = modelOf(mesh);
  const ModelSymmetry s = detectSymmetry(model);
  ASSERT_TRUE(s.axial);
  // The cylinder seen from above and the side: top face and side wall points (model frame),
  // moved by a known pose.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.02);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Eigen::Isometry3d T_scan_model =
      Eigen::Translation3d(100, 50, 240) *
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.2, 0.1, 1).normalized());
  std::vector<Eigen::Vector3d> scan;
  for (int i = 0; i < 6000; ++i) {
    const double a = 2 * std::numbers::pi * u(rng);
    const Eigen::Vector3d p = i % 2 ? Eigen::Vector3d(20 * std::sqrt(u(rng)) * std::cos(a),
                                                       20 * std::sqrt(u(rng)) * std::sin(a), 40)
                                    : Eigen::Vector3d(20 * std::cos(a), 20 * std::sin(a),
                                                      40 * u(rng));
    scan.push_back(T_scan_model * p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  Eigen::Isometry3d guess = T_scan_model.inverse();
  guess.translation() += Eigen::Vector3d(1.0, -0.8, 0.5);
  guess.linear() = Eigen::AngleAxisd(0.03, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                   guess.linear();
  IcpOptions options;
  const IcpResult plain = alignScanToModel(model, scan, guess, options);
  EXPECT_FALSE(plain.registered);
  EXPECT_FALSE(plain.reason.empty());  // its rotation about the axis is not held
  options.free_rotation = true;
  options.free_axis_model = s.axis_model;
  options.free_point_model_mm = s.point_model_mm;
  const IcpResult free = alignScanToModel(model, scan, guess, options);
  ASSERT_TRUE(free.registered) << free.reason;
  const SymmetricDifference d = differenceUpToSymmetry(s, free.T_model_scan.inverse(),
                                                       T_scan_model, Eigen::Vector3d::Zero());
  EXPECT_LT(d.translation_mm, 0.05);
  EXPECT_LT(d.rotation_rad, 0.1 * std::numbers::pi / 180);
}

}  // namespace
}  // namespace lscan::registration
