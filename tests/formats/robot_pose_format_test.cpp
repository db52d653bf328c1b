// Robot pose text formats: every format and unit round-trips, known values, and every malformed
// pose is rejected with the offending field.
#include "calib/robot_pose_format.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "calib/pose.hpp"

namespace lscan {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr PoseFormat kAllFormats[] = {PoseFormat::kAxisAngle, PoseFormat::kEulerZyxDeg,
                                      PoseFormat::kQuaternionWxyz, PoseFormat::kMatrix};
constexpr LengthUnit kAllUnits[] = {LengthUnit::kMillimetre, LengthUnit::kMetre};

Eigen::Isometry3d makePose(const Eigen::Vector3d& t_mm, const Eigen::Matrix3d& R) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = t_mm;
  return T;
}

/// Poses that stress the conversions: random, rotations near 0 and near/at pi, and the Euler
/// gimbal lock (ry = +-90 deg).
std::vector<Eigen::Isometry3d> testPoses() {
  std::vector<Eigen::Isometry3d> poses;
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d t(412.5, -133.25, 687.125);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    const double angle = kPi * 0.5 * (u(rng) + 1.0);
    poses.push_back(makePose(1000.0 * Eigen::Vector3d(u(rng), u(rng), u(rng)),
                             rotationFromVector(angle * axis)));
  }
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  // Near pi, where the rotation vector's axis must come from the symmetric part of R.
  for (double angle : {0.0, 1e-12, 1e-8, 1e-6, kPi - 1e-3, kPi - 1e-5, kPi - 1e-6, kPi - 1e-9, kPi}) {
    poses.push_back(makePose(t, rotationFromVector(angle * axis)));
    poses.push_back(makePose(t, rotationFromVector(angle * Eigen::Vector3d::UnitX())));
  }
  for (double ry : {kPi / 2, -kPi / 2}) {
    poses.push_back(makePose(t, rotationFromEulerZyx({0.0, ry, 0.7})));
    poses.push_back(makePose(t, rotationFromEulerZyx({0.4, ry, -1.1})));
  }
  return poses;
}

TEST(RobotPoseFormat, NamesRoundTripAndUnknownNamesAreRejected) {
  for (PoseFormat f : kAllFormats) EXPECT_EQ(parsePoseFormat(toString(f)), f);
  for (LengthUnit u : kAllUnits) EXPECT_EQ(parseLengthUnit(toString(u)), u);
  EXPECT_EQ(toString(PoseFormat::kAxisAngle), "axis_angle");
  EXPECT_EQ(toString(PoseFormat::kEulerZyxDeg), "euler_zyx_deg");
  EXPECT_EQ(toString(PoseFormat::kQuaternionWxyz), "quaternion_wxyz");
  EXPECT_EQ(toString(PoseFormat::kMatrix), "matrix");
  EXPECT_FALSE(parsePoseFormat("euler_xyz"));
  EXPECT_FALSE(parsePoseFormat("Axis_Angle"));
  EXPECT_FALSE(parsePoseFormat(""));
  EXPECT_FALSE(parseLengthUnit("cm"));
  EXPECT_FALSE(parseLengthUnit("MM"));
}

TEST(RobotPoseFormat, ColumnsFollowTheFormat) {
  const auto aa = poseColumns(PoseFormat::kAxisAngle);
  ASSERT_EQ(aa.size(), 6u);
  EXPECT_EQ(aa[3], "rx");
  EXPECT_EQ(poseColumns(PoseFormat::kEulerZyxDeg).size(), 6u);
  const auto q = poseColumns(PoseFormat::kQuaternionWxyz);
  ASSERT_EQ(q.size(), 7u);
  EXPECT_EQ(q[3], "qw");
  EXPECT_EQ(q[6], "qz");
  const auto m = poseColumns(PoseFormat::kMatrix);
  ASSERT_EQ(m.size(), 16u);
  EXPECT_EQ(m[0], "m00");
  EXPECT_EQ(m[7], "m13");
  EXPECT_EQ(m[15], "m33");
}

TEST(RobotPoseFormat, EveryFormatAndUnitRoundTrips) {
  for (PoseFormat f : kAllFormats) {
    for (LengthUnit unit : kAllUnits) {
      for (const Eigen::Isometry3d& T : testPoses()) {
        const std::vector<double> fields = fieldsFromPose(T, f, unit);
        ASSERT_EQ(fields.size(), poseColumns(f).size());
        const PoseParseResult back = poseFromFields(fields, f, unit);
        ASSERT_TRUE(back.pose) << toString(f) << ": " << back.error.reason;
        const PoseDifference d = poseDifference(T, *back.pose);
        EXPECT_LT(d.translation_mm, 1e-9) << toString(f) << " " << toString(unit);
        EXPECT_LT(d.rotation_rad, 1e-9) << toString(f) << "\n" << T.matrix();
        EXPECT_LT((T.matrix() - back.pose->matrix()).cwiseAbs().maxCoeff(), 1e-9);
      }
    }
  }
}

TEST(RobotPoseFormat, MetresAreConvertedToMillimetres) {
  const Eigen::Isometry3d T =
      makePose({412.5, -133.25, 687.125}, rotationFromVector({0.1, 0.2, 0.3}));
  for (PoseFormat f : kAllFormats) {
    const std::vector<double> mm = fieldsFromPose(T, f, LengthUnit::kMillimetre);
    const std::vector<double> m = fieldsFromPose(T, f, LengthUnit::kMetre);
    const std::vector<int> t_index =
        f == PoseFormat::kMatrix ? std::vector<int>{3, 7, 11} : std::vector<int>{0, 1, 2};
    for (int i : t_index) EXPECT_NEAR(m[i] * 1000.0, mm[i], 1e-9);
    // Parsing mm values as metres scales the translation by 1000 and leaves the rotation.
    const PoseParseResult as_m = poseFromFields(mm, f, LengthUnit::kMetre);
    ASSERT_TRUE(as_m.pose);
    EXPECT_LT((as_m.pose->translation() - 1000.0 * T.translation()).norm(), 1e-6);
    EXPECT_LT((as_m.pose->linear() - T.linear()).norm(), 1e-12);
  }
}

TEST(RobotPoseFormat, KnownValuesOfEachFormat) {
  // 90 degrees about z, translation (1, 2, 3) mm.
  Eigen::Matrix3d Rz90;
  Rz90 << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  const double s = std::sqrt(0.5);
  const std::vector<std::vector<double>> fields = {
      {1, 2, 3, 0, 0, kPi / 2},
      {1, 2, 3, 0, 0, 90},
      {1, 2, 3, s, 0, 0, s},
      {0, -1, 0, 1, 1, 0, 0, 2, 0, 0, 1, 3, 0, 0, 0, 1}};
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const PoseParseResult r = poseFromFields(fields[i], kAllFormats[i], LengthUnit::kMillimetre);
    ASSERT_TRUE(r.pose) << r.error.reason;
    EXPECT_LT((r.pose->linear() - Rz90).cwiseAbs().maxCoeff(), 1e-12) << toString(kAllFormats[i]);
    EXPECT_LT((r.pose->translation() - Eigen::Vector3d(1, 2, 3)).norm(), 1e-12);
  }
  // Euler Z-Y-X: R = Rz(rz) Ry(ry) Rx(rx), checked against Eigen's own composition.
  const PoseParseResult e = poseFromFields(std::vector<double>{0, 0, 0, 10, 20, 30},
                                           PoseFormat::kEulerZyxDeg, LengthUnit::kMillimetre);
  ASSERT_TRUE(e.pose);
  const Eigen::Matrix3d expected = (Eigen::AngleAxisd(degToRad(30), Eigen::Vector3d::UnitZ()) *
                                    Eigen::AngleAxisd(degToRad(20), Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(degToRad(10), Eigen::Vector3d::UnitX()))
                                       .toRotationMatrix();
  EXPECT_LT((e.pose->linear() - expected).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(RobotPoseFormat, QuaternionIsWrittenWithNonNegativeW) {
  const Eigen::Isometry3d T = makePose({0, 0, 0}, rotationFromVector({0.0, 0.0, 3.0}));
  const std::vector<double> q =
      fieldsFromPose(T, PoseFormat::kQuaternionWxyz, LengthUnit::kMillimetre);
  EXPECT_GE(q[3], 0.0);
  EXPECT_NEAR(std::sqrt(q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6]), 1.0, 1e-15);
  EXPECT_NEAR(q[6], std::sin(1.5), 1e-15);  // axis z, angle 3 rad: (cos 1.5, 0, 0, sin 1.5)
}

TEST(RobotPoseFormat, EulerGimbalLockRoundTripsTheRotation) {
  for (double ry_deg : {90.0, -90.0}) {
    const std::vector<double> in{0, 0, 0, 25.0, ry_deg, -40.0};
    const PoseParseResult r = poseFromFields(in, PoseFormat::kEulerZyxDeg, LengthUnit::kMillimetre);
    ASSERT_TRUE(r.pose);
    const std::vector<double> out =
        fieldsFromPose(*r.pose, PoseFormat::kEulerZyxDeg, LengthUnit::kMillimetre);
    EXPECT_NEAR(out[4], ry_deg, 1e-6);
    EXPECT_EQ(out[3], 0.0);  // at the lock rx is set to 0 and rz carries the rotation
    const PoseParseResult again =
        poseFromFields(out, PoseFormat::kEulerZyxDeg, LengthUnit::kMillimetre);
    ASSERT_TRUE(again.pose);
    EXPECT_LT(poseDifference(*r.pose, *again.pose).rotation_rad, 1e-9);
  }
}

TEST(RobotPoseFormat, WrongFieldCountIsAnError) {
  for (PoseFormat f : kAllFormats) {
    const std::vector<double> fields(poseColumns(f).size() - 1, 0.0);
    const PoseParseResult r = poseFromFields(fields, f, LengthUnit::kMillimetre);
    EXPECT_FALSE(r.pose);
    EXPECT_EQ(r.error.field, -1);
    EXPECT_NE(r.error.reason.find("needs " + std::to_string(poseColumns(f).size())),
              std::string::npos)
        << r.error.reason;
  }
}

TEST(RobotPoseFormat, NonFiniteFieldNamesTheField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (PoseFormat f : kAllFormats) {
    for (double bad : {nan, inf, -inf}) {
      std::vector<double> fields =
          fieldsFromPose(Eigen::Isometry3d::Identity(), f, LengthUnit::kMillimetre);
      const int index = static_cast<int>(fields.size()) - 2;
      fields[static_cast<std::size_t>(index)] = bad;
      const PoseParseResult r = poseFromFields(fields, f, LengthUnit::kMillimetre);
      EXPECT_FALSE(r.pose);
      EXPECT_EQ(r.error.field, index);
      EXPECT_NE(r.error.reason.find("finite"), std::string::npos);
    }
  }
}

TEST(RobotPoseFormat, NonUnitQuaternionIsAnErrorNearUnitIsNormalised) {
  const PoseParseResult bad = poseFromFields(std::vector<double>{0, 0, 0, 0.9, 0, 0, 0},
                                             PoseFormat::kQuaternionWxyz, LengthUnit::kMillimetre);
  EXPECT_FALSE(bad.pose);
  EXPECT_EQ(bad.error.field, -1);
  EXPECT_NE(bad.error.reason.find("norm"), std::string::npos);
  const PoseParseResult zero = poseFromFields(std::vector<double>{0, 0, 0, 0, 0, 0, 0},
                                              PoseFormat::kQuaternionWxyz, LengthUnit::kMillimetre);
  EXPECT_FALSE(zero.pose);
  const PoseParseResult near = poseFromFields(std::vector<double>{0, 0, 0, 1.0 + 5e-7, 0, 0, 0},
                                              PoseFormat::kQuaternionWxyz, LengthUnit::kMillimetre);
  ASSERT_TRUE(near.pose);
  EXPECT_LT((near.pose->linear() - Eigen::Matrix3d::Identity()).norm(), 1e-15);
}

TEST(RobotPoseFormat, NonRigidMatrixIsAnError) {
  std::vector<double> I{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  auto parse = [](const std::vector<double>& m) {
    return poseFromFields(m, PoseFormat::kMatrix, LengthUnit::kMillimetre);
  };
  ASSERT_TRUE(parse(I).pose);
  std::vector<double> scaled = I;
  scaled[0] = 1.01;  // not orthonormal
  EXPECT_FALSE(parse(scaled).pose);
  EXPECT_EQ(parse(scaled).error.field, -1);
  EXPECT_NE(parse(scaled).error.reason.find("orthonormal"), std::string::npos);
  std::vector<double> reflection = I;
  reflection[10] = -1.0;
  EXPECT_FALSE(parse(reflection).pose);
  EXPECT_NE(parse(reflection).error.reason.find("reflection"), std::string::npos);
  std::vector<double> last_row = I;
  last_row[13] = 0.5;
  EXPECT_FALSE(parse(last_row).pose);
  EXPECT_EQ(parse(last_row).error.field, 13);
  // Within 1e-6 of orthonormal: accepted and projected onto an exact rotation.
  std::vector<double> almost = I;
  almost[1] = 4e-7;
  const PoseParseResult ok = parse(almost);
  ASSERT_TRUE(ok.pose);
  const Eigen::Matrix3d R = ok.pose->linear();
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-14);
}

}  // namespace
}  // namespace lscan
