#pragma once
/// The laser plane in the camera frame, in the normalised form n . p = d and the paper's form.
///
/// Normalised form: |n| = 1, d >= 0 (the normal points away from the camera centre), d in mm.
/// Paper's form (eq. 11): z = l1 x + l2 y + l3, i.e. n ~ (-l1, -l2, 1). It cannot represent a plane
/// parallel to the optical axis (n_z = 0): paperFormFromPlane returns nullopt there, and everything
/// inside lscan uses the normalised form so such planes still work.
/// d == 0 (a plane through the camera centre) is representable, but the camera sees such a plane
/// edge-on, so triangulation rejects every pixel of it (kGrazing); its normal's sign is then kept
/// as given.

#include <optional>

#include <Eigen/Core>

namespace lscan::calib {

struct LaserPlane {
  Eigen::Vector3d normal_cam{0.0, 0.0, 1.0};  ///< unit normal, camera frame
  double distance_mm = 0.0;                   ///< d >= 0 of n . p = d
};

/// The paper's three parameters of z = l1 x + l2 y + l3 (l3 in mm).
struct PaperPlane {
  double l1 = 0.0;
  double l2 = 0.0;
  double l3_mm = 0.0;
};

/// Normalises any (n, d) with n != 0 to |n| = 1, d >= 0. nullopt when |n| is 0 or not finite.
std::optional<LaserPlane> makeLaserPlane(const Eigen::Vector3d& normal, double distance_mm);

/// Normalised form of the paper's plane (always representable). Precondition: finite parameters.
LaserPlane planeFromPaperForm(const PaperPlane& paper);

/// Paper's form of a plane; nullopt when |n_z| < min_abs_normal_z (plane nearly parallel to the
/// optical axis, where l1, l2, l3 blow up).
std::optional<PaperPlane> paperFormFromPlane(const LaserPlane& plane,
                                             double min_abs_normal_z = 1e-9);

/// Signed distance (mm) of a point to the plane, positive on the side the normal points to.
double signedDistanceMm(const LaserPlane& plane, const Eigen::Vector3d& p_cam_mm);

/// Angle between the normals of two planes (rad, in [0, pi/2], sign of normal ignored).
double angleBetweenRad(const LaserPlane& a, const LaserPlane& b);

}  // namespace lscan::calib
