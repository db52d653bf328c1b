#pragma once
/// The poses of the paper's procedures, laid out in the robot base frame:
///   calibration (III-E): step 1, the robot at pose I with the camera right above the board and
///   4 placements of the target (board images only, target ids 0..3); step 2, the target fixed
///   (id 4) and 6 robot poses rotated about different axes around the board (Fig. 3), each with a
///   board and a laser image. Verification (IV-C): the board fixed and 4 poses 20 mm apart with
///   the stripe crossing the grid lines (Table I).
/// Every robot pose is reached in joint space: the desired camera pose gives the flange pose,
/// analytic UR5 inverse kinematics the joints, forward kinematics the true T_base_end.
///
/// Eye-to-hand calibration (planEyeToHandCalibration): the sensor fixed above the platform, the
/// board on a plate at the flange (eyeToHandBoardMount), the robot presenting it in the same 10
/// camera-to-board poses as the eye-in-hand procedure (so the images match in scale and view).

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "calib/sensor_model.hpp"
#include "sim/image_renderer.hpp"
#include "sim/scenario.hpp"
#include "sim/ur5_kinematics.hpp"

namespace lscan::sim {

struct PlannedView {
  int view = 0;
  int target = 0;      ///< target placement id
  int robot_pose = 0;  ///< distinct robot pose id (views at one pose share its error)
  bool laser_image = false;
  JointAngles joints{};
  Eigen::Isometry3d T_base_end = Eigen::Isometry3d::Identity();     ///< true, mm
  Eigen::Isometry3d T_base_target = Eigen::Isometry3d::Identity();  ///< true, mm
  Eigen::Isometry3d T_cam_target = Eigen::Isometry3d::Identity();   ///< true, mm
};

struct ProcedurePlan {
  bool valid = false;
  std::string reason;  ///< why not valid (a pose out of reach)
  Eigen::Isometry3d T_base_platform = Eigen::Isometry3d::Identity();
  /// kEyeToHand: the camera is fixed at T_base_cam and the board moves with the flange,
  /// T_base_target = T_base_end * T_end_board (the scenario's T_end_cam is then unused).
  calib::Mount mount = calib::Mount::kEyeInHand;
  Eigen::Isometry3d T_base_cam = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_end_board = Eigen::Isometry3d::Identity();
  std::vector<PlannedView> views;
};

/// The 10 views (16 images) of the calibration procedure.
ProcedurePlan planCalibration(const Scenario& scenario);

/// The eye-to-hand calibration: the 10 views of planCalibration as camera-to-board poses, the
/// camera fixed above the platform (high enough that every board pose is at least
/// half a board diagonal plus 60 mm above the platform), the board on the flange (target id 0),
/// each view its own robot pose.
ProcedurePlan planEyeToHandCalibration(const Scenario& scenario);

/// The board on the flange for eye-to-hand: the flange pointing down, the board's face up on a
/// plate beside the flange (its centre 60 mm plus half a board diagonal along flange -y and 40 mm
/// below the flange face, turned 5 degrees about the flange axis), so that a camera above sees
/// the board past the flange.
Eigen::Isometry3d eyeToHandBoardMount(const Scenario& scenario);

/// The 4 views of the verification experiment.
ProcedurePlan planVerification(const Scenario& scenario);

/// T_base_target of the board lying flat on the platform, its squares centred on the platform.
Eigen::Isometry3d flatBoardPose(const Scenario& scenario);

/// The scene the camera sees in a view: the board at its true pose, the platform under it.
SceneView viewScene(const Scenario& scenario, const ProcedurePlan& plan, const PlannedView& view);

/// The joint configuration solutions are chosen near: shoulder and elbow up, wrist pointing down.
JointAngles ur5HomeJoints();

}  // namespace lscan::sim
