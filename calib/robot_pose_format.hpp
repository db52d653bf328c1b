#pragma once
/// Robot pose text formats (docs/formats.md, "Robot poses"): one adapter parses and writes them all.
///   axis_angle       x y z rx ry rz          rotation vector in rad (UR controller, paper Table I)
///   euler_zyx_deg    x y z rx ry rz          degrees, R = Rz(rz) Ry(ry) Rx(rx)
///   quaternion_wxyz  x y z qw qx qy qz       unit quaternion (normalised when within 1e-6 of 1)
///   matrix           m00 m01 ... m33          16 values, row-major, last row 0 0 0 1
/// Translations in the file's unit (mm or m); inside lscan always mm.

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

namespace lscan {

enum class PoseFormat { kAxisAngle, kEulerZyxDeg, kQuaternionWxyz, kMatrix };
enum class LengthUnit { kMillimetre, kMetre };

/// "axis_angle", "euler_zyx_deg", "quaternion_wxyz", "matrix"; nullopt for anything else.
std::optional<PoseFormat> parsePoseFormat(std::string_view name);
std::string_view toString(PoseFormat format);
/// "mm" or "m".
std::optional<LengthUnit> parseLengthUnit(std::string_view name);
std::string_view toString(LengthUnit unit);

/// Column names of a format, in order: {"x","y","z","rx","ry","rz"}, ..., {"m00",...,"m33"}.
std::span<const std::string_view> poseColumns(PoseFormat format);

/// A pose's fields could not make a rigid transform; `field` is the index of the offending field
/// (or -1 when the whole pose is at fault, e.g. a non-orthonormal matrix).
struct PoseFieldError {
  int field = -1;
  std::string reason;
};

/// T_base_end (mm) from the fields of one pose in `format` and `unit`. Returns the error instead
/// when a field is not finite, the count is wrong, the quaternion is not unit, or the matrix is not
/// a rigid transform (rotation orthonormal to 1e-6 with det +1, last row 0 0 0 1).
struct PoseParseResult {
  std::optional<Eigen::Isometry3d> pose;
  PoseFieldError error;
};
PoseParseResult poseFromFields(std::span<const double> fields, PoseFormat format, LengthUnit unit);

/// The fields of T in `format` and `unit` (inverse of poseFromFields).
std::vector<double> fieldsFromPose(const Eigen::Isometry3d& T, PoseFormat format, LengthUnit unit);

}  // namespace lscan
