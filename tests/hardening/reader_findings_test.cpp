// The findings of a first fuzzing of lscan's YAML, CSV and recording readers (issue 23), each
// reproduced: a sensor model's laser plane whose coefficients overflow, an !!opencv-matrix whose
// shape is not what its data holds, robot poses that overflow to non-finite values, a recording
// whose frame size overflows, YAML that made yaml-cpp throw a standard exception. Each must be
// one InputError naming file, line and field, within bounded memory and time.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "apps/config/pipeline_config.hpp"
#include "apps/pose_file.hpp"
#include "apps/config/registration_config.hpp"
#include "calib/calibration_dataset.hpp"
#include "calib/robot_pose_format.hpp"
#include "calib/scan_recording.hpp"
#include "calib/sensor_model_io.hpp"
#include "formats/format_test_util.hpp"
#include "hardening/hardening_util.hpp"
#include "sim/scenario.hpp"

namespace lscan {
namespace {

using test::expectNames;
using test::inputErrorOf;
using test::Outcome;
using test::runBounded;
using test::TempDir;
using test::writeBytes;

std::string sensorModel(const std::string& laser_plane_block) {
  return "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
         "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
         "   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n"
         "distortion_coefficients: [ 0., 0., 0., 0., 0. ]\n" +
         laser_plane_block;
}

TEST(SensorModelFindings, ValidModelReadsBack) {
  TempDir dir;
  writeBytes(dir / "ok.yaml", sensorModel("laser_plane: [ 0., 1.5, 250. ]\n"));
  const calib::LoadedSensorModel m = calib::readSensorModel(
      dir / "ok.yaml", calib::SensorModelRequirement{true, false});
  // z = 1.5 y + 250: normal (0, -1.5, 1) / |.|, distance 250 / |.|.
  const double norm = std::sqrt(1.0 + 2.25);
  EXPECT_NEAR(m.model.laser_plane.normal_cam.y(), -1.5 / norm, 1e-15);
  EXPECT_NEAR(m.model.laser_plane.distance_mm, 250.0 / norm, 1e-12);
}

TEST(SensorModelFindings, LaserPlaneCoefficientsThatOverflow) {
  TempDir dir;
  // Was accepted silently as the plane z = 0 (normal 0 0 1, distance 0); a debug build asserted.
  const std::string text = sensorModel("laser_plane: [ 0, 1e300, 250 ]\n");
  writeBytes(dir / "plane.yaml", text);
  const InputError e = inputErrorOf([&] {
    (void)calib::readSensorModel(dir / "plane.yaml", calib::SensorModelRequirement{true, false});
  });
  expectNames(e, "plane.yaml", 11, "laser_plane");
  // Not required: still an error, not a silently wrong plane.
  EXPECT_EQ(inputErrorOf([&] { (void)calib::readSensorModel(dir / "plane.yaml", {false, false}); })
                .field(),
            "laser_plane");
}

TEST(SensorModelFindings, OpenCvMatrixShapeNotBackedByData) {
  TempDir dir;
  const auto matrix = [](const std::string& rows, const std::string& cols,
                         const std::string& data) {
    return "laser_plane: !!opencv-matrix\n   rows: " + rows + "\n   cols: " + cols +
           "\n   dt: d\n   data: " + data + "\n";
  };
  // Was an allocation of 80 GB before the error.
  struct Case {
    const char* name;
    std::string block;
  };
  const std::vector<Case> cases{
      {"rows_x.yaml", matrix("x", "1", "[ 0., 1.5, 250. ]")},
      {"huge.yaml", matrix("100000", "100000", "[ 0., 1.5, 250. ]")},
      {"negative.yaml", matrix("-3", "1", "[ 0., 1.5, 250. ]")},
      {"short.yaml", matrix("3", "1", "[ 0., 1.5 ]")},
      {"not_seq.yaml", matrix("3", "1", "7")},
      {"dt.yaml", "laser_plane: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: zz\n"
                  "   data: [ 0., 1.5, 250. ]\n"},
  };
  for (const Case& c : cases) {
    const std::filesystem::path p = dir / c.name;
    writeBytes(p, sensorModel(c.block));
    const auto read = [&] { (void)calib::readSensorModel(p, {true, false}); };
    EXPECT_EQ(runBounded(read), Outcome::kInputError) << c.name;
    expectNames(inputErrorOf(read), c.name, 11, "laser_plane");
  }
}

TEST(PoseFileFindings, MatrixShapeNotBackedByData) {
  TempDir dir;
  const auto poseFile = [](const std::string& shape) {
    return "%YAML:1.0\n---\nformat: lscan-pose\nformat_version: 1\n"
           "T_base_object: !!opencv-matrix\n" +
           shape +
           "   dt: d\n   data: [ 1., 0., 0., 600., 0., 1., 0., -20., 0., 0., 1., 5., 0., 0., 0., "
           "1. ]\n";
  };
  // Found by fuzz_pose_file: "cols: )4" made OpenCV allocate 64 GiB before any error.
  for (const std::string& shape : {std::string("   rows: 4\n   cols: )4\n"),
                                   std::string("   rows: 100000\n   cols: 100000\n"),
                                   std::string("   rows: 4\n   cols: 3\n")}) {
    const std::filesystem::path p = dir / "pose.yaml";
    writeBytes(p, poseFile(shape));
    const auto read = [&] { (void)apps::readPoseFile(p); };
    EXPECT_EQ(runBounded(read), Outcome::kInputError) << shape;
    EXPECT_EQ(inputErrorOf(read).field(), "T_base_object") << shape;
  }
  // Found by fuzz_pose_file: a document that is not a map made OpenCV's FileNode::operator[]
  // throw cv::Exception (an assertion), not an InputError.
  for (const std::string& text : {std::string("%YAML:1.0\n---\n- 1\n- 2\n"),
                                  std::string("%YAML:1.0\n---\nplain\n")}) {
    writeBytes(dir / "pose.yaml", text);
    EXPECT_EQ(runBounded([&] { (void)apps::readPoseFile(dir / "pose.yaml"); }),
              Outcome::kInputError)
        << text;
    EXPECT_EQ(runBounded([&] { (void)apps::readTruthObjectPose(dir / "pose.yaml"); }),
              Outcome::kInputError)
        << text;
  }
  // Found by fuzz_pose_file: points: 1e308 was converted to long (undefined behaviour).
  for (const char* points : {"1e308", "-5", "nan", "2.5"}) {
    writeBytes(dir / "pose.yaml",
               poseFile("   rows: 4\n   cols: 4\n") + "points: " + std::string(points) + "\n");
    const auto read = [&] { (void)apps::readPoseFile(dir / "pose.yaml"); };
    EXPECT_EQ(runBounded(read), Outcome::kInputError) << points;
    EXPECT_EQ(inputErrorOf(read).field(), "points") << points;
  }
  writeBytes(dir / "pose.yaml", poseFile("   rows: 4\n   cols: 4\n"));
  EXPECT_NEAR(apps::readPoseFile(dir / "pose.yaml").T_base_object.translation().x(), 600.0, 1e-12);
}

TEST(PoseFindings, FieldsThatOverflowToNonFinitePoses) {
  const double big = 1e308;
  // Axis-angle: the rotation vector's norm overflows.
  const std::vector<double> rot{0.0, 0.0, 0.0, big, big, 0.0};
  const PoseParseResult r = poseFromFields(rot, PoseFormat::kAxisAngle, LengthUnit::kMillimetre);
  EXPECT_FALSE(r.pose.has_value());
  EXPECT_EQ(r.error.field, -1);
  // Metres x 1000 overflows to inf: the error names the field.
  const std::vector<double> t{1.0, big, 0.0, 0.0, 0.0, 0.0};
  const PoseParseResult m = poseFromFields(t, PoseFormat::kAxisAngle, LengthUnit::kMetre);
  ASSERT_FALSE(m.pose.has_value());
  EXPECT_EQ(m.error.field, 1);
  std::vector<double> matrix{1, 0, 0, big, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  const PoseParseResult mm = poseFromFields(matrix, PoseFormat::kMatrix, LengthUnit::kMetre);
  ASSERT_FALSE(mm.pose.has_value());
  EXPECT_EQ(mm.error.field, 3);
  // The same values in mm are finite and rigid: accepted.
  EXPECT_TRUE(poseFromFields(t, PoseFormat::kAxisAngle, LengthUnit::kMillimetre).pose.has_value());
  for (PoseFormat f : {PoseFormat::kAxisAngle, PoseFormat::kEulerZyxDeg,
                       PoseFormat::kQuaternionWxyz, PoseFormat::kMatrix}) {
    std::vector<double> fields(poseColumns(f).size(), big);
    const PoseParseResult p = poseFromFields(fields, f, LengthUnit::kMetre);
    EXPECT_FALSE(p.pose.has_value()) << toString(f);
  }
}

/// A one-frame raw recording with the given sequence.yaml lines for width and height, and
/// robot.csv rows.
void writeRecording(const std::filesystem::path& dir, const std::string& size_lines,
                    const std::string& robot_rows, const std::string& unit = "mm",
                    std::size_t raw_bytes = 4) {
  std::filesystem::create_directories(dir);
  writeBytes(dir / "sequence.yaml",
             "format_version: 1\n" + size_lines +
                 "pixel_format: mono8\nframe_count: 1\nframe_rate_hz: 100\nframes: frames.raw\n"
                 "robot_pose_format: axis_angle\nrobot_pose_unit: " +
                 unit + "\nrobot_clock_offset_ns: 0\n");
  writeBytes(dir / "frames.raw", std::string(raw_bytes, '\x10'));
  writeBytes(dir / "frames.csv", "frame,t_ns\n0,1000\n");
  writeBytes(dir / "robot.csv", "t_ns,x,y,z,rx,ry,rz\n" + robot_rows);
}

TEST(RecordingFindings, FrameSizeThatOverflows) {
  TempDir dir;
  // Was an overflowing size check and a null frame read.
  writeRecording(dir.path(), "width: 1073741824\nheight: 1073741824\n", "0,0,0,0,0,0,0\n");
  const auto read = [&] {
    const calib::ScanRecording rec = calib::readScanRecording(dir.path());
    calib::FrameReader reader(rec);
    (void)reader.frame(0);
  };
  EXPECT_EQ(runBounded(read), Outcome::kInputError);
  expectNames(inputErrorOf(read), "sequence.yaml", 3, "height");
  // 2 x 2 = 4 bytes per frame: the same recording reads.
  writeRecording(dir.path(), "width: 2\nheight: 2\n", "0,0,0,0,0,0,0\n");
  const calib::ScanRecording rec = calib::readScanRecording(dir.path());
  calib::FrameReader reader(rec);
  EXPECT_EQ(reader.frame(0).at(1, 1), 0x10);
}

TEST(RecordingFindings, RobotPosesThatOverflow) {
  TempDir dir;
  // Components near 1e308: a non-finite pose passed the reader.
  writeRecording(dir.path(), "width: 2\nheight: 2\n", "0,0,0,0,1e308,1e308,0\n");
  expectNames(inputErrorOf([&] { (void)calib::readScanRecording(dir.path()); }), "robot.csv", 2,
              "columns x,y,z,rx,ry,rz");
  writeRecording(dir.path(), "width: 2\nheight: 2\n", "0,0,1.5e306,0,0,0,0\n", "m");
  expectNames(inputErrorOf([&] { (void)calib::readScanRecording(dir.path()); }), "robot.csv", 2,
              "column y");
}

TEST(YamlFindings, StandardExceptionsFromOpenCvsParserBecomeInputErrors) {
  TempDir dir;
  // Found by fuzz_sensor_model (reduced from its crash input): OpenCV's YAML parser throws
  // std::length_error ("basic_string::_M_create"), which escaped as a C++ library message.
  const std::string text = "m:!x\n   s:5\n   :";
  for (const std::string& file : {text, "%YAML:1.0\n" + text}) {
    writeBytes(dir / "calib.yaml", file);
    const auto read = [&] { (void)calib::readSensorModel(dir / "calib.yaml", {false, false}); };
    EXPECT_EQ(runBounded(read), Outcome::kInputError);
    expectNames(inputErrorOf(read), "calib.yaml", 0, "");
    writeBytes(dir / "pose.yaml", file);
    EXPECT_EQ(runBounded([&] { (void)apps::readPoseFile(dir / "pose.yaml"); }),
              Outcome::kInputError);
  }
}

TEST(YamlFindings, TextThatHungOpenCvsParserIsRefusedAtItsLine) {
  TempDir dir;
  // Found by fuzz_pose_file (reduced): after a document's root collection, OpenCV 4.6's YAML
  // parser skips three characters of what follows and then waits forever for a '---'. Each is
  // refused before the parser sees it, naming the line, by every reader of OpenCV YAML.
  struct Case {
    std::string text;
    int line;
  };
  const std::vector<Case> cases = {
      {"%YAML:1.\n---s:8\ntio-\n", 2},               // the fuzzer's input, reduced
      {"%YAML:1.0\n--- s:8\ntio-\n", 2},             // content on the marker's line
      {"%YAML:1.0\n---\n{a: 1}\ntio-\n", 3},         // a flow map as the document
      {"%YAML:1.0\n---\na: 1\n---\n[1]\nxy-\n", 5},  // in a second document
      {std::string("%YAML:1.0\n---\na: 1\nb:\0 2\n", 25), 4},  // a NUL byte
  };
  for (const Case& c : cases) {
    writeBytes(dir / "file.yaml", c.text);
    const std::vector<std::function<void()>> readers = {
        [&] { (void)apps::readPoseFile(dir / "file.yaml"); },
        [&] { (void)apps::readTruthObjectPose(dir / "file.yaml"); },
        [&] { (void)calib::readSensorModel(dir / "file.yaml", {false, false}); },
    };
    for (const auto& read : readers) {
      ASSERT_EQ(runBounded(read, 5), Outcome::kInputError) << c.text;
      expectNames(inputErrorOf(read), "file.yaml", c.line, "");
    }
  }
  // What lscan and OpenCV write still reads: a marker followed by a comment, a directive-less
  // file, comments and blank lines before the first key.
  writeBytes(dir / "ok.yaml",
             "# a pose written by hand\n\n--- # the document\nformat: lscan-pose\n"
             "T_base_object: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
             "   data: [ 1., 0., 0., 600., 0., 1., 0., -20., 0., 0., 1., 5., 0., 0., 0., 1. ]\n");
  EXPECT_NEAR(apps::readPoseFile(dir / "ok.yaml").T_base_object.translation().x(), 600.0, 1e-12);
}

TEST(YamlFindings, AScenarioKeyThatIsNotANameIsAnInputError) {
  // Found by fuzz_config_scenario: a key that is itself a sequence or a map made the scenario
  // reader's key check throw yaml-cpp's TypedBadConversion, which escaped as a C++ library error.
  for (const std::string& text : std::vector<std::string>{"camera:\n  [1, 2]: 3\n", "? {a: 1}\n: 2\n"}) {
    const auto read = [&] { (void)sim::parseScenario(text, "scenario.yaml"); };
    EXPECT_EQ(runBounded(read), Outcome::kInputError) << text;
  }
}

TEST(YamlFindings, MalformedYamlForYamlCppIsAnInputError) {
  TempDir dir;
  // Broken escapes and unterminated flows: yaml-cpp's errors, and any standard exception it lets
  // escape, become InputError (calib/detail/yaml_fields.hpp, apps/config/config_fields.hpp).
  for (const std::string& text : std::vector<std::string>{"{\"\\U\n\"", "\"\\U0010", "\"\\U"}) {
    writeBytes(dir / "sequence.yaml", text);
    EXPECT_EQ(runBounded([&] { (void)calib::readScanRecording(dir.path()); }),
              Outcome::kInputError)
        << text;
    EXPECT_EQ(runBounded([&] { (void)apps::parsePipelineConfig(text, "pipeline.yaml"); }),
              Outcome::kInputError)
        << text;
    EXPECT_EQ(runBounded([&] { (void)apps::parseRegistrationConfig(text, "registration.yaml"); }),
              Outcome::kInputError)
        << text;
  }
}

}  // namespace
}  // namespace lscan
