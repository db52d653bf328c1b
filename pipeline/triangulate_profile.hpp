#pragma once
/// Stripe profile -> 3-D points: every valid slot-0 point's pixel is unprojected through a
/// precomputed calib::RayTable (bilinear, no per-point undistortion) and intersected with the laser
/// plane (the paper's eq. 15, with calib::intersectRayWithPlane's verdicts and arithmetic; its
/// angle test is done without an asin, and usually without a square root). Per column the pixel
/// column is an integer, so the table is interpolated along v only (RayTable::interpolateInColumn,
/// the same bits as RayTable::interpolate). Then, optionally, the points are moved to the robot
/// base with T_base_cam = T_base_end * T_end_cam. Outputs go into caller-owned buffers sized once
/// (no allocation per frame).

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
  std::vector<int> line;                   ///< image line (column or row) of each point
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

/// p_base = T_base_cam * p_cam for the first `count` points, in place.
void transformPoints(const Eigen::Isometry3d& T_base_cam, ProfilePoints& points);

}  // namespace lscan::pipeline
