#pragma once
/// The figures Wang et al. (IEEE Sensors J. 2020, ../shared/seeds/000_3d695f12e3652d28.txt)
/// report in section IV, in one place, for the side-by-side tables of `lscan experiment`.
/// Units as printed in the paper (mm, px, deg); each constant cites its equation or table.

#include <array>

namespace lscan::experiment::paper {

// --- IV-B, eq. (18): camera intrinsics (px) from 10 board images.
inline constexpr double kFx = 2545.694;
inline constexpr double kFy = 2545.396;
inline constexpr double kCx = 637.162;
inline constexpr double kCy = 509.826;
inline constexpr double kSkew = 0.005;

// --- IV-B, eq. (19): laser plane z_c = l1 x_c + l2 y_c + l3 (camera frame, l3 in mm).
inline constexpr std::array<double, 3> kLaserPlaneL = {0.020, 5.269, 167.335};

// --- IV-B, eq. (20): hand-eye ^E_C M = T_end_cam, row-major 3x4 (translation in mm), printed
// with 4 digits (the rotation is not exactly orthonormal).
inline constexpr std::array<double, 12> kTEndCam = {
    -0.7009, -0.7132, 0.0132,  141.8965,  //
    0.7130,  -0.7010, -0.0149, 75.8074,   //
    0.0199,  -0.0011, 0.9998,  51.6516};

// --- IV-B: images and robot poses of the calibration (16 pictures, 6 poses); the whole
// on-site procedure "within 10 minutes" (capture by one person, not compute time: the paper
// gives no compute time).
inline constexpr int kCalibrationImages = 16;
inline constexpr int kCalibrationRobotPoses = 6;
inline constexpr double kOnSiteCalibrationMinutes = 10.0;

// --- IV-C, Table II: verification (44 intersection points, 4 poses 20 mm apart).
inline constexpr int kVerificationPoints = 44;
inline constexpr double kVerificationStepMm = 20.0;
inline constexpr double kIntervalErrorMeanMm = 0.125;
inline constexpr double kIntervalErrorStdMm = 0.093;
inline constexpr double kPlaneFitErrorMeanMm = 0.210;
inline constexpr double kPlaneFitErrorStdMm = 0.190;

// --- IV-D: pose measurement, the prism target turned by 10 deg between scans ("repeated several
// times": the paper does not give the number of positions).
inline constexpr double kPoseStepDeg = 10.0;
// Table III: mean translation error of the relative transform (mm).
inline constexpr double kTransXMm = 1.334;
inline constexpr double kTransYMm = 0.511;
inline constexpr double kTransZMm = 0.925;
inline constexpr double kTransEMm = 1.855;
// Table IV: mean rotation error, Z-Y-X Euler angles (deg).
inline constexpr double kRotXDeg = 0.639;
inline constexpr double kRotYDeg = 0.244;
inline constexpr double kRotZDeg = 0.310;

}  // namespace lscan::experiment::paper
