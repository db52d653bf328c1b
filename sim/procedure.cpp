#include "sim/procedure.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "calib/pose.hpp"

namespace lscan::sim {
namespace {

Eigen::Isometry3d rotation(const Eigen::Vector3d& axis, double angle_rad) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix();
  return T;
}
Eigen::Isometry3d translation(double x, double y, double z) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

/// The centre of the board's squares in the target frame.
Eigen::Vector3d boardCentreTarget(const BoardSpec& b) {
  return {0.5 * (b.square_cols - 2) * b.square_mm, 0.5 * (b.square_rows - 2) * b.square_mm, 0.0};
}

Ur5Dh dhOf(const Scenario& s) { return Ur5Dh{s.robot.dh_d_mm, s.robot.dh_a_mm}; }

/// Fills joints and the true T_base_end of a view from the desired camera pose; false when the
/// UR5 cannot reach it.
bool reach(const Scenario& s, const Eigen::Isometry3d& T_base_cam, PlannedView& view,
           ProcedurePlan& plan) {
  const Eigen::Isometry3d T_base_end_wanted = T_base_cam * s.T_end_cam.inverse();
  const auto q = ur5InverseNearest(dhOf(s), T_base_end_wanted, ur5HomeJoints());
  if (!q) {
    plan.valid = false;
    plan.reason = "view " + std::to_string(view.view) + ": the UR5 cannot reach the pose";
    return false;
  }
  view.joints = *q;
  view.T_base_end = ur5Forward(dhOf(s), *q);
  view.T_cam_target = (view.T_base_end * s.T_end_cam).inverse() * view.T_base_target;
  return true;
}

}  // namespace

SceneView viewScene(const Scenario& s, const ProcedurePlan& plan, const PlannedView& v) {
  SceneView scene;
  scene.T_cam_target = v.T_cam_target;
  const Eigen::Isometry3d T_base_cam =
      plan.mount == calib::Mount::kEyeToHand ? plan.T_base_cam : v.T_base_end * s.T_end_cam;
  scene.T_cam_platform = T_base_cam.inverse() * plan.T_base_platform;
  return scene;
}

JointAngles ur5HomeJoints() {
  constexpr double h = std::numbers::pi / 2;
  return {h, -h, h, -h, -h, 0.0};
}

Eigen::Isometry3d flatBoardPose(const Scenario& s) {
  // Target x along base x, y along base -y, z (into the board) along base -z: a camera looking
  // down sees the board upright. The printed face lies thickness_mm above the platform.
  Eigen::Isometry3d T_base_centre = Eigen::Isometry3d::Identity();
  T_base_centre.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  T_base_centre.translation() =
      s.platform.centre_base_mm + Eigen::Vector3d(0.0, 0.0, s.board.thickness_mm);
  return T_base_centre *
         translation(-boardCentreTarget(s.board).x(), -boardCentreTarget(s.board).y(), 0.0);
}

namespace {
/// A valid plan without views, the platform placed as the scenario says.
ProcedurePlan emptyPlan(const Scenario& s) {
  ProcedurePlan plan;
  plan.valid = true;
  plan.T_base_platform = translation(s.platform.centre_base_mm.x(), s.platform.centre_base_mm.y(),
                                     s.platform.centre_base_mm.z());
  return plan;
}
}  // namespace

ProcedurePlan planCalibration(const Scenario& s) {
  ProcedurePlan plan = emptyPlan(s);
  const ProcedureSpec& p = s.procedure;
  const Eigen::Isometry3d T_base_flat = flatBoardPose(s);
  const Eigen::Vector3d c = boardCentreTarget(s.board);
  // "look" frame: at the board centre, oriented like the flat target (z down).
  const Eigen::Isometry3d T_base_look = T_base_flat * translation(c.x(), c.y(), 0.0);

  // Step 1: pose I, camera right above the board; the target propped up and tilted 4 ways.
  const Eigen::Isometry3d T_base_cam_i = T_base_look * translation(0, 0, -p.pose_i_distance_mm);
  const double tilt = degToRad(p.target_tilt_deg);
  const Eigen::Vector3d tilt_axes[4] = {{1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {1, -1, 0}};
  const double tilt_signs[4] = {1, -1, -1, 1};
  const double spins_deg[4] = {4, -3, 6, -5};
  const double shifts_mm[4][2] = {{-3, -3}, {-5, 2}, {3, 4}, {-2, -4}};
  // Raised so that the tilted board (its half diagonal, margin included) clears the platform.
  const double half_diagonal =
      0.5 * std::hypot(s.board.square_cols * s.board.square_mm + 2 * s.board.margin_mm,
                       s.board.square_rows * s.board.square_mm + 2 * s.board.margin_mm);
  const double lift = half_diagonal * std::sin(tilt) + 2.0;
  for (int k = 0; k < 4; ++k) {
    PlannedView v;
    v.view = k;
    v.target = k;
    v.robot_pose = 0;
    v.laser_image = false;
    v.T_base_target = T_base_look * translation(shifts_mm[k][0], shifts_mm[k][1], -lift) *
                      rotation(tilt_axes[k], tilt_signs[k] * tilt) *
                      rotation({0, 0, 1}, degToRad(spins_deg[k])) * translation(-c.x(), -c.y(), 0);
    if (!reach(s, T_base_cam_i, v, plan)) return plan;
    plan.views.push_back(v);
  }

  // Step 2: the target fixed flat (id 4), 6 robot poses around it (Fig. 3).
  const double a = degToRad(p.step2_rotation_deg);
  struct Orbit {
    Eigen::Vector3d axis;
    double angle;
    double roll_deg;
  };
  const Orbit orbits[6] = {{{1, 0, 0}, a, 8},       {{1, 0, 0}, -a, -8},
                           {{0, 1, 0}, a, -10},     {{0, 1, 0}, -a, 10},
                           {{1, 1, 0}, 0.9 * a, 8}, {{1, -1, 0}, -0.9 * a, -8}};
  // The laser plane meets the board off the optical axis (camera y = y_stripe, below the image
  // centre): aim a little below the board centre (towards the stripe) so that the stripe crosses
  // the squares rather than the margin, while the whole board stays in view.
  const calib::LaserPlane& L = s.laser.plane;
  const double D2 = p.step2_distance_mm;
  const double y_stripe = (L.distance_mm - L.normal_cam.z() * D2) / L.normal_cam.y();
  const double quarter = 0.25 * (s.board.square_rows - 2) * s.board.square_mm;
  const double aim_y = -0.6 * std::clamp(y_stripe, 0.0, quarter);
  const Eigen::Isometry3d T_base_aim = T_base_look * translation(0.0, aim_y, 0.0);
  for (int k = 0; k < 6; ++k) {
    PlannedView v;
    v.view = 4 + k;
    v.target = 4;
    v.robot_pose = 1 + k;
    v.laser_image = true;
    v.T_base_target = T_base_flat;
    const Eigen::Isometry3d T_base_cam = T_base_aim * rotation(orbits[k].axis, orbits[k].angle) *
                                         translation(0, 0, -D2) *
                                         rotation({0, 0, 1}, degToRad(orbits[k].roll_deg));
    if (!reach(s, T_base_cam, v, plan)) return plan;
    plan.views.push_back(v);
  }
  return plan;
}

Eigen::Isometry3d eyeToHandBoardMount(const Scenario& s) {
  const double half_diagonal =
      0.5 * std::hypot(s.board.square_cols * s.board.square_mm + 2 * s.board.margin_mm,
                       s.board.square_rows * s.board.square_mm + 2 * s.board.margin_mm);
  const Eigen::Vector3d c = boardCentreTarget(s.board);
  // Target z (into the board) along flange z (down): the printed face looks up, away from the
  // flange's direction.
  return translation(0.0, -(half_diagonal + 60.0), 40.0) * rotation({0, 0, 1}, degToRad(5.0)) *
         translation(-c.x(), -c.y(), 0.0);
}

ProcedurePlan planEyeToHandCalibration(const Scenario& s) {
  const ProcedurePlan relative = planCalibration(s);
  if (!relative.valid) return relative;
  ProcedurePlan plan = emptyPlan(s);
  plan.mount = calib::Mount::kEyeToHand;
  plan.T_end_board = eyeToHandBoardMount(s);
  const Eigen::Vector3d c = boardCentreTarget(s.board);
  const Eigen::Isometry3d T_base_look = flatBoardPose(s) * translation(c.x(), c.y(), 0.0);
  // The camera looks down like the look frame, above it by the deepest view plus the clearance.
  const double half_diagonal =
      0.5 * std::hypot(s.board.square_cols * s.board.square_mm + 2 * s.board.margin_mm,
                       s.board.square_rows * s.board.square_mm + 2 * s.board.margin_mm);
  double deepest = 0.0;
  for (const PlannedView& v : relative.views) {
    deepest = std::max(deepest, (v.T_cam_target * c).z());
  }
  plan.T_base_cam = T_base_look * translation(0.0, 0.0, -(deepest + half_diagonal + 60.0));
  const Eigen::Isometry3d T_board_end = plan.T_end_board.inverse();
  for (std::size_t k = 0; k < relative.views.size(); ++k) {
    PlannedView v;
    v.view = relative.views[k].view;
    v.target = 0;
    v.robot_pose = static_cast<int>(k);
    v.laser_image = relative.views[k].laser_image;
    const Eigen::Isometry3d T_base_end_wanted =
        plan.T_base_cam * relative.views[k].T_cam_target * T_board_end;
    const auto q = ur5InverseNearest(dhOf(s), T_base_end_wanted, ur5HomeJoints());
    if (!q) {
      plan.valid = false;
      plan.reason = "view " + std::to_string(v.view) +
                    ": the UR5 cannot reach the pose presenting the board to the fixed camera";
      return plan;
    }
    v.joints = *q;
    v.T_base_end = ur5Forward(dhOf(s), *q);
    v.T_base_target = v.T_base_end * plan.T_end_board;
    v.T_cam_target = plan.T_base_cam.inverse() * v.T_base_target;
    plan.views.push_back(v);
  }
  return plan;
}

ProcedurePlan planVerification(const Scenario& s) {
  ProcedurePlan plan = emptyPlan(s);
  const ProcedureSpec& p = s.procedure;
  const Eigen::Isometry3d T_base_flat = flatBoardPose(s);
  const Eigen::Vector3d c = boardCentreTarget(s.board);
  // Where the stripe meets a flat board at this distance, as an offset along camera y from the
  // optical axis: z = l1 x + l2 y + l3 at x = 0 in the paper's form, or in general the plane's
  // point on the axis-parallel line x = 0, z = D.
  const calib::LaserPlane& L = s.laser.plane;
  const double D = p.verification_distance_mm;
  const double y_stripe = (L.distance_mm - L.normal_cam.z() * D) / L.normal_cam.y();
  for (int k = 0; k < 4; ++k) {
    PlannedView v;
    v.view = k;
    v.target = 0;
    v.robot_pose = k;
    v.laser_image = true;
    v.T_base_target = T_base_flat;
    // Stripes verification_step_mm apart, centred on the board (by default in the middle of
    // square rows: target y = 5, 25, 45, 65 mm), crossing the grid's vertical lines. Like the
    // paper's Table I the poses also differ in height (up to 8 mm) and orientation (a few degrees
    // about the optical axis and a tilt), so that a wrong laser plane shows in the errors.
    constexpr double kHeightMm[4] = {0.0, 8.0, -2.0, 4.0};
    constexpr double kRollDeg[4] = {0.0, 3.0, -2.0, 4.0};
    constexpr double kTiltDeg[4] = {0.0, 2.0, -3.0, 1.0};
    const double y_target = c.y() + (k - 1.5) * p.verification_step_mm;
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(degToRad(kRollDeg[k]), Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(degToRad(kTiltDeg[k]), Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    Eigen::Isometry3d T_target_cam = translation(c.x(), y_target - y_stripe, -(D + kHeightMm[k]));
    T_target_cam.linear() = R;
    // Move the camera along target y until the stripe crosses target x = c.x() at y_target (a
    // translation along y moves the stripe on the flat board by the same amount).
    const Eigen::Vector3d n_t = T_target_cam.linear() * L.normal_cam;
    const double d_t = L.distance_mm + n_t.dot(T_target_cam.translation());
    T_target_cam.translation().y() += y_target - (d_t - n_t.x() * c.x()) / n_t.y();
    const Eigen::Isometry3d T_base_cam = T_base_flat * T_target_cam;
    if (!reach(s, T_base_cam, v, plan)) return plan;
    plan.views.push_back(v);
  }
  return plan;
}

}  // namespace lscan::sim
