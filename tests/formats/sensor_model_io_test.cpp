// The sensor model YAML: write -> read round trip, OpenCV reads our file, we read OpenCV's
// calibration-sample style, and every malformed file is rejected naming file, line and key.
#include "calib/sensor_model_io.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>
#include <string>

#include "calib/detail/sensor_model_nodes.hpp"
#include "calib/pose.hpp"
#include "format_test_util.hpp"
#include "lscan/version.hpp"

namespace lscan::calib {
namespace {

using test::expectInputError;
using test::expectNames;
using test::TempDir;
using test::writeText;

SensorModel sampleModel(DistortionModel distortion_model) {
  SensorModel m;
  m.camera.width = 1280;
  m.camera.height = 1024;
  m.camera.fx = 2412.3456789012345;
  m.camera.fy = 2409.8765432109876;
  m.camera.cx = 641.23456789;
  m.camera.cy = 509.87654321;
  m.camera.skew = 0.123456789;
  m.camera.distortion_model = distortion_model;
  m.camera.distortion = {-0.123, 0.0456, 1.2e-4, -3.4e-4, 0.0789, 0.0, 0.0, 0.0};
  if (distortion_model == DistortionModel::kRational8) {
    m.camera.distortion[5] = 0.011;
    m.camera.distortion[6] = -0.022;
    m.camera.distortion[7] = 0.033;
  }
  m.laser_plane = *makeLaserPlane(Eigen::Vector3d(0.0, -0.83, 0.56), 151.25);
  m.T_end_cam = isometryFromAxisAngle({12.5, -47.25, 98.0}, {0.1, -2.9, 0.35});
  return m;
}

void expectSameModel(const SensorModel& a, const SensorModel& b) {
  EXPECT_EQ(a.camera.width, b.camera.width);
  EXPECT_EQ(a.camera.height, b.camera.height);
  EXPECT_DOUBLE_EQ(a.camera.fx, b.camera.fx);
  EXPECT_DOUBLE_EQ(a.camera.fy, b.camera.fy);
  EXPECT_DOUBLE_EQ(a.camera.cx, b.camera.cx);
  EXPECT_DOUBLE_EQ(a.camera.cy, b.camera.cy);
  EXPECT_DOUBLE_EQ(a.camera.skew, b.camera.skew);
  EXPECT_EQ(a.camera.distortion_model, b.camera.distortion_model);
  for (int i = 0; i < 8; ++i) EXPECT_DOUBLE_EQ(a.camera.distortion[i], b.camera.distortion[i]);
  EXPECT_LT((a.laser_plane.normal_cam - b.laser_plane.normal_cam).norm(), 1e-15);
  EXPECT_NEAR(a.laser_plane.distance_mm, b.laser_plane.distance_mm, 1e-12);
  EXPECT_LT((a.T_end_cam.matrix() - b.T_end_cam.matrix()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(SensorModelIo, WriteThenReadRoundTripsModelAndInfo) {
  TempDir dir;
  for (DistortionModel dm : {DistortionModel::kRadialTangential5, DistortionModel::kRational8}) {
    const SensorModel model = sampleModel(dm);
    CalibrationInfo info;
    info.date_utc = "2026-12-13T08:00:00Z";
    info.source = "/data/calib: run 3";
    info.residuals = {{"reprojection_rms_px", 0.1234}, {"plane_rms_mm", 0.0456}};
    info.sigmas = {{"fx_px", 0.5}, {"T_end_cam_rx_rad", 1e-4}};
    info.warnings = {"only 7 views", "laser line: saturated"};
    writeSensorModel(dir / "sensor.yaml", model, info);
    EXPECT_FALSE(test::hasTemporaryFiles(dir.path()));
    const LoadedSensorModel back = readSensorModel(dir / "sensor.yaml");
    expectSameModel(model, back.model);
    EXPECT_EQ(back.info.date_utc, info.date_utc);
    EXPECT_EQ(back.info.lscan_version, kVersion);  // filled in by the writer
    EXPECT_EQ(back.info.source, info.source);
    EXPECT_EQ(back.info.residuals, info.residuals);
    EXPECT_EQ(back.info.sigmas, info.sigmas);
    EXPECT_EQ(back.info.warnings, info.warnings);
  }
}

TEST(SensorModelIo, PlaneParallelToTheOpticalAxisRoundTripsWithoutPaperForm) {
  TempDir dir;
  SensorModel model = sampleModel(DistortionModel::kRadialTangential5);
  model.laser_plane = *makeLaserPlane(Eigen::Vector3d(1.0, 0.0, 0.0), 40.0);
  writeSensorModel(dir / "s.yaml", model);
  cv::FileStorage fs((dir / "s.yaml").string(), cv::FileStorage::READ);
  EXPECT_TRUE(fs["laser_plane"].empty());  // not representable as z = l1 x + l2 y + l3
  const LoadedSensorModel back = readSensorModel(dir / "s.yaml");
  expectSameModel(model, back.model);
}

TEST(SensorModelIo, OpenCvReadsOurFile) {
  TempDir dir;
  const SensorModel model = sampleModel(DistortionModel::kRational8);
  writeSensorModel(dir / "sensor.yaml", model);
  cv::FileStorage fs((dir / "sensor.yaml").string(), cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat K, D, T;
  fs["camera_matrix"] >> K;
  fs["distortion_coefficients"] >> D;
  fs["T_end_cam"] >> T;
  EXPECT_EQ(static_cast<int>(fs["image_width"]), 1280);
  EXPECT_EQ(static_cast<int>(fs["image_height"]), 1024);
  ASSERT_EQ(K.rows, 3);
  ASSERT_EQ(K.cols, 3);
  ASSERT_EQ(K.type(), CV_64F);
  const Eigen::Matrix3d K_ours = model.camera.K();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) EXPECT_EQ(K.at<double>(r, c), K_ours(r, c));
  }
  ASSERT_EQ(D.total(), 8u);
  ASSERT_EQ(D.type(), CV_64F);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(D.at<double>(i), model.camera.distortion[i]);
  ASSERT_EQ(T.rows, 4);
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) EXPECT_EQ(T.at<double>(r, c), model.T_end_cam.matrix()(r, c));
  }
  // The 5-coefficient model is written as 5 values.
  writeSensorModel(dir / "s5.yaml", sampleModel(DistortionModel::kRadialTangential5));
  cv::FileStorage fs5((dir / "s5.yaml").string(), cv::FileStorage::READ);
  fs5["distortion_coefficients"] >> D;
  EXPECT_EQ(D.total(), 5u);
}

/// A file as OpenCV's calibration sample (samples/cpp/calibration.cpp) writes it, plus lscan's
/// laser plane and hand-eye keys. Distortion is a 1x5 row here, camera matrix has no skew.
std::string openCvSampleStyle(const std::string& distortion_block) {
  return R"(%YAML:1.0
---
calibration_time: "Sun Dec 13 08:00:00 2026"
nframes: 12
image_width: 640
image_height: 480
board_width: 9
board_height: 6
square_size: 2.5000000000000000e+01
flags: 0
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.3591573396163199e+02, 0., 3.4228315473308373e+02, 0.,
       5.3557082909788173e+02, 2.3557861549530428e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
)" + distortion_block +
         R"(avg_reprojection_error: 3.9259098975581364e-01
per_view_reprojection_errors: !!opencv-matrix
   rows: 2
   cols: 1
   dt: f
   data: [ 1.92965463e-01, 1.18204191e-01 ]
extrinsic_parameters: !!opencv-matrix
   rows: 2
   cols: 6
   dt: d
   data: [ 1.6, 0.1, -0.2, -98.1, -63.2, 414.3, 1.7, 0.2, -0.1, -120.4,
       -33.9, 401.2 ]
laser_plane: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0., 1.5, 250. ]
T_end_cam: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 1., 0., 0., 10., 0., 1., 0., 20., 0., 0., 1., 30., 0., 0., 0.,
       1. ]
)";
}

/// 1-based line of the first line starting with `key` + ':' in `text`.
int lineOf(const std::string& text, const std::string& key) {
  int line = 1;
  for (std::size_t pos = 0; pos < text.size(); pos = text.find('\n', pos) + 1, ++line) {
    if (text.compare(pos, key.size() + 1, key + ":") == 0) return line;
    if (text.find('\n', pos) == std::string::npos) break;
  }
  return -1;
}

const char* kFiveRow = R"(   rows: 1
   cols: 5
   dt: d
   data: [ -2.6637260909660682e-01, -3.8588898922304653e-02,
       1.7831947042852964e-03, -2.8122100441115472e-04,
       2.3839153080878486e-01 ]
)";

TEST(SensorModelIo, ReadsTheOpenCvCalibrationSampleStyle) {
  TempDir dir;
  writeText(dir / "opencv.yaml", openCvSampleStyle(kFiveRow));
  const LoadedSensorModel m = readSensorModel(dir / "opencv.yaml");
  EXPECT_EQ(m.model.camera.width, 640);
  EXPECT_EQ(m.model.camera.height, 480);
  EXPECT_DOUBLE_EQ(m.model.camera.fx, 5.3591573396163199e+02);
  EXPECT_DOUBLE_EQ(m.model.camera.cy, 2.3557861549530428e+02);
  EXPECT_EQ(m.model.camera.skew, 0.0);
  EXPECT_EQ(m.model.camera.distortion_model, DistortionModel::kRadialTangential5);
  EXPECT_DOUBLE_EQ(m.model.camera.distortion[4], 2.3839153080878486e-01);
  // z = 1.5 y + 250  <=>  (0, -1.5, 1) . p = 250, normalised.
  const LaserPlane expected = planeFromPaperForm({0.0, 1.5, 250.0});
  EXPECT_LT((m.model.laser_plane.normal_cam - expected.normal_cam).norm(), 1e-15);
  EXPECT_NEAR(m.model.laser_plane.distance_mm, expected.distance_mm, 1e-12);
  EXPECT_LT((m.model.T_end_cam.translation() - Eigen::Vector3d(10, 20, 30)).norm(), 1e-15);
  EXPECT_TRUE(m.info.lscan_version.empty());
}

TEST(SensorModelIo, AcceptsFourAndRejectsTwelveFourteenAndOddDistortionCounts) {
  TempDir dir;
  writeText(
      dir / "d4.yaml",
      openCvSampleStyle("   rows: 4\n   cols: 1\n   dt: d\n   data: [ 0.1, 0.2, 0.3, 0.4 ]\n"));
  const LoadedSensorModel m = readSensorModel(dir / "d4.yaml");
  EXPECT_EQ(m.model.camera.distortion_model, DistortionModel::kRadialTangential5);
  EXPECT_EQ(m.model.camera.distortion[3], 0.4);
  EXPECT_EQ(m.model.camera.distortion[4], 0.0);
  for (int n : {12, 14, 6, 3}) {
    std::string data = "   rows: " + std::to_string(n) + "\n   cols: 1\n   dt: d\n   data: [ ";
    for (int i = 0; i < n; ++i) data += std::string(i ? ", " : "") + "0.01";
    data += " ]\n";
    writeText(dir / "bad.yaml", openCvSampleStyle(data));
    const InputError e = expectInputError([&] { readSensorModel(dir / "bad.yaml"); });
    expectNames(e, "bad.yaml", 17, "distortion_coefficients");
    EXPECT_NE(std::string(e.what()).find("4, 5 or 8"), std::string::npos) << e.what();
  }
}

/// Replaces the first occurrence of `from` in the sample-style text.
std::string sampleWith(const std::string& from, const std::string& to) {
  std::string text = openCvSampleStyle(kFiveRow);
  const std::size_t pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  return text.replace(pos, from.size(), to);
}

TEST(SensorModelIo, MissingKeysNameTheKey) {
  TempDir dir;
  const struct {
    const char* line;
    const char* key;
  } cases[] = {{"image_width: 640\n", "image_width"},
               {"image_height: 480\n", "image_height"},
               {"camera_matrix: !!opencv-matrix\n", "camera_matrix"},
               {"distortion_coefficients: !!opencv-matrix\n", "distortion_coefficients"},
               {"laser_plane: !!opencv-matrix\n", "laser_plane_normal"},
               {"T_end_cam: !!opencv-matrix\n", "T_end_cam"}};
  for (const auto& c : cases) {
    // Renaming the key leaves its value under an unknown name, which is ignored.
    writeText(dir / "m.yaml", sampleWith(c.line, std::string("x_") + c.line));
    const InputError e = expectInputError([&] { readSensorModel(dir / "m.yaml"); });
    expectNames(e, "m.yaml", 0, c.key);
    EXPECT_NE(e.reason().find("missing key"), std::string::npos) << e.what();
  }
}

TEST(SensorModelIo, WrongSizeMatrixNamesKeyAndLine) {
  TempDir dir;
  writeText(dir / "m.yaml",
            sampleWith("   rows: 3\n   cols: 3\n   dt: d\n   data: [ 5.3591573396163199e+02, 0., "
                       "3.4228315473308373e+02, 0.,\n       5.3557082909788173e+02, "
                       "2.3557861549530428e+02, 0., 0., 1. ]",
                       "   rows: 2\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., "
                       "240. ]"));
  const InputError e = expectInputError([&] { readSensorModel(dir / "m.yaml"); });
  expectNames(e, "m.yaml", 11, "camera_matrix");
  const int t_line = lineOf(openCvSampleStyle(kFiveRow), "T_end_cam");
  const int plane_line = lineOf(openCvSampleStyle(kFiveRow), "laser_plane");
  EXPECT_EQ(t_line, 41);
  EXPECT_EQ(plane_line, 36);
  EXPECT_NE(e.reason().find("3x3"), std::string::npos);
  EXPECT_NE(e.reason().find("2x3"), std::string::npos);

  writeText(dir / "t.yaml", sampleWith("   rows: 4\n   cols: 4", "   rows: 2\n   cols: 8"));
  expectNames(expectInputError([&] { readSensorModel(dir / "t.yaml"); }), "t.yaml", t_line,
              "T_end_cam");
  // data count disagreeing with rows x cols is a malformed matrix.
  writeText(dir / "p.yaml", sampleWith("data: [ 0., 1.5, 250. ]", "data: [ 0., 1.5 ]"));
  expectNames(expectInputError([&] { readSensorModel(dir / "p.yaml"); }), "p.yaml", plane_line,
              "laser_plane");
}

TEST(SensorModelIo, NonRigidHandEyeAndBadIntrinsicsAreErrors) {
  TempDir dir;
  writeText(dir / "t.yaml", sampleWith("data: [ 1., 0., 0., 10.,", "data: [ 1.1, 0., 0., 10.,"));
  const InputError e = expectInputError([&] { readSensorModel(dir / "t.yaml"); });
  expectNames(e, "t.yaml", 41, "T_end_cam");
  EXPECT_NE(e.reason().find("rigid"), std::string::npos);
  writeText(dir / "k.yaml", sampleWith("0., 0., 1. ]", "0., 0.5, 1. ]"));
  expectNames(expectInputError([&] { readSensorModel(dir / "k.yaml"); }), "k.yaml", 11,
              "camera_matrix");
  writeText(dir / "w.yaml", sampleWith("image_width: 640", "image_width: -640"));
  expectNames(expectInputError([&] { readSensorModel(dir / "w.yaml"); }), "w.yaml", 5,
              "image_width");
  writeText(dir / "n.yaml", sampleWith("data: [ 0., 1.5, 250. ]", "data: [ 0., .Nan, 250. ]"));
  const InputError nan = expectInputError([&] { readSensorModel(dir / "n.yaml"); });
  expectNames(nan, "n.yaml", 36, "laser_plane");
  EXPECT_NE(nan.reason().find("finite"), std::string::npos) << nan.what();
}

TEST(SensorModelIo, DisagreeingPlaneFormsAreAnError) {
  TempDir dir;
  writeText(dir / "p.yaml",
            openCvSampleStyle(kFiveRow) +
                "laser_plane_normal: [ 0., 0., 1. ]\nlaser_plane_distance_mm: 250.\n");
  const InputError e = expectInputError([&] { readSensorModel(dir / "p.yaml"); });
  expectNames(e, "p.yaml", 36, "laser_plane");
  EXPECT_NE(e.reason().find("disagrees"), std::string::npos);
  // When they agree, both are accepted.
  const LaserPlane plane = planeFromPaperForm({0.0, 1.5, 250.0});
  char extra[200];
  std::snprintf(extra, sizeof(extra),
                "laser_plane_normal: [ %.17g, %.17g, %.17g ]\nlaser_plane_distance_mm: %.17g\n",
                plane.normal_cam.x(), plane.normal_cam.y(), plane.normal_cam.z(),
                plane.distance_mm);
  writeText(dir / "ok.yaml", openCvSampleStyle(kFiveRow) + extra);
  EXPECT_NO_THROW(readSensorModel(dir / "ok.yaml"));
}

TEST(SensorModelIo, MissingFileAndSyntaxErrorsAndFutureVersions) {
  TempDir dir;
  expectNames(expectInputError([&] { readSensorModel(dir / "none.yaml"); }), "none.yaml", 0, "");
  writeText(dir / "bad.yaml", "%YAML:1.0\n---\nimage_width: 640\ncamera_matrix: [ 1, 2\n");
  expectNames(expectInputError([&] { readSensorModel(dir / "bad.yaml"); }), "bad.yaml", 4, "");
  // Without the %YAML directive the line numbers still refer to the file.
  writeText(dir / "bad2.yaml", "image_width: 640\ncamera_matrix: [ 1, 2\n");
  expectNames(expectInputError([&] { readSensorModel(dir / "bad2.yaml"); }), "bad2.yaml", 2, "");
  writeText(dir / "v.yaml",
            "%YAML:1.0\n---\nformat_version: 2\n" + openCvSampleStyle(kFiveRow).substr(14));
  expectNames(expectInputError([&] { readSensorModel(dir / "v.yaml"); }), "v.yaml", 3,
              "format_version");
}

TEST(SensorModelIo, WriterRefusesAnInvalidModel) {
  TempDir dir;
  SensorModel model = sampleModel(DistortionModel::kRadialTangential5);
  model.T_end_cam.linear()(0, 0) = 1.5;  // not a rotation
  expectNames(expectInputError([&] { writeSensorModel(dir / "s.yaml", model); }), "s.yaml", 0,
              "T_end_cam");
  model = sampleModel(DistortionModel::kRadialTangential5);
  model.camera.fx = std::nan("");
  expectNames(expectInputError([&] { writeSensorModel(dir / "s.yaml", model); }), "s.yaml", 0,
              "camera_matrix");
  EXPECT_FALSE(std::filesystem::exists(dir / "s.yaml"));
  EXPECT_FALSE(test::hasTemporaryFiles(dir.path()));
  CalibrationInfo info;
  info.residuals["bad name"] = 1.0;
  expectNames(expectInputError([&] {
                writeSensorModel(dir / "s.yaml", sampleModel(DistortionModel::kRational8), info);
              }),
              "s.yaml", 0, "residuals");
}

TEST(SensorModelIo, ReadsAFileWithoutTheYamlDirective) {
  TempDir dir;
  const SensorModel model = sampleModel(DistortionModel::kRadialTangential5);
  writeSensorModel(dir / "s.yaml", model);
  const std::string text = test::readText(dir / "s.yaml");
  ASSERT_EQ(text.rfind("%YAML:1.0\n", 0), 0u);
  writeText(dir / "plain.yaml", text.substr(text.find('\n') + 1));
  expectSameModel(model, readSensorModel(dir / "plain.yaml").model);
}

TEST(SensorModelIo, NodesCanBeEmbeddedInAnotherFile) {
  // The digital twin writes the model's keys into its own truth.yaml beside other keys.
  TempDir dir;
  const SensorModel model = sampleModel(DistortionModel::kRational8);
  {
    cv::FileStorage fs((dir / "truth.yaml").string(), cv::FileStorage::WRITE);
    fs << "seed" << 7;
    writeSensorModelNodes(fs, model);
  }
  cv::FileStorage fs((dir / "truth.yaml").string(), cv::FileStorage::READ);
  EXPECT_EQ(static_cast<int>(fs["seed"]), 7);
  expectSameModel(model, readSensorModelNodes(fs.root(), "truth.yaml"));
  // And readSensorModel reads that file too (the extra key is ignored).
  expectSameModel(model, readSensorModel(dir / "truth.yaml").model);
}

}  // namespace
}  // namespace lscan::calib

namespace lscan::calib {
namespace {

TEST(SensorModelIo, PartialModelsOmitTheirMissingPartsAndReadBackOnlyWhenAllowed) {
  TempDir dir;
  SensorModel camera_only = sampleModel(DistortionModel::kRadialTangential5);
  camera_only.has_laser_plane = false;
  camera_only.has_hand_eye = false;
  const auto path = dir / "camera_only.yaml";
  writeSensorModel(path, camera_only);
  // The file carries no meaningless plane or hand-eye keys.
  const cv::FileStorage fs(path.string(), cv::FileStorage::READ);
  EXPECT_TRUE(fs["laser_plane_normal"].empty());
  EXPECT_TRUE(fs["T_end_cam"].empty());
  EXPECT_FALSE(fs["camera_matrix"].empty());
  // A reader that needs everything says what is missing; a lenient one reads the camera.
  expectNames(expectInputError([&] { readSensorModel(path); }), "camera_only.yaml", 0,
              "laser_plane_normal");
  const LoadedSensorModel loaded = readSensorModel(path, SensorModelRequirement{false, false});
  EXPECT_FALSE(loaded.model.has_laser_plane);
  EXPECT_FALSE(loaded.model.has_hand_eye);
  EXPECT_DOUBLE_EQ(loaded.model.camera.fx, camera_only.camera.fx);
  // Plane but no hand-eye.
  SensorModel no_hand_eye = sampleModel(DistortionModel::kRadialTangential5);
  no_hand_eye.has_hand_eye = false;
  writeSensorModel(path, no_hand_eye);
  expectNames(expectInputError([&] { readSensorModel(path); }), "camera_only.yaml", 0,
              "T_end_cam");
  const LoadedSensorModel plane_only = readSensorModel(path, SensorModelRequirement{true, false});
  EXPECT_TRUE(plane_only.model.has_laser_plane);
  EXPECT_FALSE(plane_only.model.has_hand_eye);
  EXPECT_NEAR(plane_only.model.laser_plane.distance_mm, no_hand_eye.laser_plane.distance_mm, 1e-12);
}

}  // namespace
}  // namespace lscan::calib
