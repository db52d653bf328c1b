#pragma once
/// Stripe profile -> 3-D points: every valid slot-0 point's pixel is unprojected through a
/// precomputed calib::RayTable (bilinear, no per-point undistortion) and intersected with the laser
/// plane (the paper's eq. 15, with calib::intersectRayWithPlane's verdicts and arithmetic; its
/// angle test is done without an asin, and usually without a square root). Per column the pixel
/// column is an integer, so the table is interpolated along v only (RayTable::interpolateInColumn,
/// the same bits as RayTable::interpolate). Then, optionally, the points are moved to the robot
/// base with T_base_cam = T_base_end * T_end_cam, either as a second pass (transformPoints) or fused
/// into the triangulation loop (triangulateProfileToBase: the same arithmetic, the same bits).
/// Each point carries the records a point cloud stores with it (line, peak intensity, width), so
/// that appending a profile to a cloud is bulk copies. Outputs go into caller-owned buffers sized
/// once (no allocation per frame).

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <vector>

#include "calib/camera_model.hpp"
#include "calib/laser_plane.hpp"
#include "calib/triangulation.hpp"
#include "pipeline/stripe_profile.hpp"

namespace lscan::pipeline {

/// Points of one profile; capacity set once by reserve(), `count` used entries.
struct ProfilePoints {
  std::vector<Eigen::Vector3d> points_mm;  ///< camera frame after triangulation, base after toBase
  std::vector<std::uint16_t> line;         ///< image line (column or row) of each point
  std::vector<std::uint8_t> intensity;     ///< peak intensity of the point's slot in the profile
  std::vector<float> width_px;             ///< FWHM of the point's slot in the profile
  std::vector<double> scratch_px;          ///< working buffer of triangulateProfileToBase
  int count = 0;

  /// Allocates room for `capacity` points (a profile's line count); keeps larger buffers.
  void reserve(int capacity);
  int capacity() const { return static_cast<int>(points_mm.size()); }
};

/// Counts per reason for one profile.
struct ProfileTriangulationStats {
  int input = 0;          ///< valid slot-0 points
  int outside_table = 0;  ///< pixel outside [0, w-1] x [0, h-1] of the ray table
  std::array<int, calib::kTriangulationStatusCount>
      by_status{};  ///< indexed by status; [kOk] = kept
};

/// Triangulates the valid slot-0 points of `profile` into `out` (camera frame, mm), in line order.
/// Precondition: out.capacity() >= profile.line_count; the table belongs to the camera the profile
/// was extracted from.
ProfileTriangulationStats triangulateProfile(const StripeProfile& profile,
                                             const calib::RayTable& rays,
                                             const calib::LaserPlane& plane, ProfilePoints& out,
                                             const calib::TriangulationOptions& options = {});

/// triangulateProfile followed by transformPoints(T_base_cam, out): the same stats and the same bits
/// of every point. Per column with a complete table and `simd` at least kSse2, the points are
/// gathered first, then triangulated and moved four (kAvx2 and above) or two (kSse2) at a time with
/// the same IEEE operations in the same order as the scalar Eigen code; a group with a rare case
/// (a ray near the grazing limit, a depth gate) goes through the scalar code. kScalar, or another
/// axis: the scalar loop. Precondition: simdLevelSupported(simd).
ProfileTriangulationStats triangulateProfileToBase(const StripeProfile& profile,
                                                   const calib::RayTable& rays,
                                                   const calib::LaserPlane& plane,
                                                   const Eigen::Isometry3d& T_base_cam,
                                                   ProfilePoints& out,
                                                   const calib::TriangulationOptions& options = {},
                                                   SimdLevel simd = detectSimdLevel());

/// p_base = T_base_cam * p_cam for the first `count` points, in place.
void transformPoints(const Eigen::Isometry3d& T_base_cam, ProfilePoints& points);

}  // namespace lscan::pipeline
