// The mount in lscan's files: the sensor model's `mount` and `T_base_cam` (round trip, keys of the
// other mount, unknown values) and dataset.yaml's `mount` (round trip, default, unknown value).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "calib/calibration_dataset.hpp"
#include "calib/input_error.hpp"
#include "calib/pose.hpp"
#include "calib/sensor_model_io.hpp"
#include "sim/scenario.hpp"
#include "support/temp_dir.hpp"

namespace lscan {
namespace {

namespace fs = std::filesystem;

std::string readText(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void writeText(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

calib::SensorModel fixedModel() {
  calib::SensorModel m;
  m.camera = sim::defaultScenario().camera.model;
  m.laser_plane = sim::defaultScenario().laser.plane;
  m.mount = calib::Mount::kEyeToHand;
  m.T_base_cam = isometryFromAxisAngle({412.5, -180.25, 905.0}, {3.05, 0.04, -0.2});
  return m;
}

calib::SensorModelRequirement fixedAllowed() {
  calib::SensorModelRequirement r;
  r.eye_to_hand = true;
  return r;
}

/// The InputError of reading `path`; fails the test when there is none.
InputError readError(const fs::path& path, const calib::SensorModelRequirement& require) {
  try {
    (void)calib::readSensorModel(path, require);
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << path << " was read without an error";
  return InputError("", 0, "", "");
}

TEST(EyeToHandFormats, SensorModelRoundTripsMountAndTBaseCam) {
  const fs::path dir = test::freshTempDir("e2h-fmt");
  const calib::SensorModel m = fixedModel();
  calib::writeSensorModel(dir / "calib.yaml", m);
  const std::string text = readText(dir / "calib.yaml");
  EXPECT_NE(text.find("\nmount: eye_to_hand\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\nT_base_cam: !!opencv-matrix"), std::string::npos) << text;
  EXPECT_EQ(text.find("T_end_cam"), std::string::npos) << text;
  const calib::SensorModel r = calib::readSensorModel(dir / "calib.yaml", fixedAllowed()).model;
  EXPECT_EQ(r.mount, calib::Mount::kEyeToHand);
  EXPECT_TRUE(r.has_hand_eye);
  EXPECT_LT(poseDifference(r.T_base_cam, m.T_base_cam).translation_mm, 1e-9);
  EXPECT_LT(poseDifference(r.T_base_cam, m.T_base_cam).rotation_rad, 1e-12);
  // A model of a sensor on the arm stays as before: no mount key.
  calib::SensorModel eih = m;
  eih.mount = calib::Mount::kEyeInHand;
  eih.T_end_cam = isometryFromAxisAngle({10, 20, 30}, {0.1, 0.2, 0.3});
  calib::writeSensorModel(dir / "eih.yaml", eih);
  const std::string eih_text = readText(dir / "eih.yaml");
  EXPECT_EQ(eih_text.find("mount"), std::string::npos);
  EXPECT_EQ(eih_text.find("T_base_cam"), std::string::npos);
  EXPECT_EQ(calib::readSensorModel(dir / "eih.yaml").model.mount, calib::Mount::kEyeInHand);
  fs::remove_all(dir);
}

TEST(EyeToHandFormats, SensorModelErrorsNameTheKey) {
  const fs::path dir = test::freshTempDir("e2h-fmt-bad");
  calib::writeSensorModel(dir / "calib.yaml", fixedModel());
  const std::string text = readText(dir / "calib.yaml");
  const std::string t_block = text.substr(text.find("T_base_cam:"));

  // A reader for a sensor on the arm: the mount key, on its line.
  {
    const InputError e = readError(dir / "calib.yaml", {});
    EXPECT_EQ(e.field(), "mount");
    EXPECT_GT(e.line(), 0);
    EXPECT_NE(e.reason().find("eye_in_hand"), std::string::npos) << e.what();
  }
  // Not needing the hand-eye (lscan info, --camera): read, whatever the mount.
  {
    calib::SensorModelRequirement camera_only;
    camera_only.hand_eye = false;
    camera_only.laser_plane = false;
    EXPECT_NO_THROW((void)calib::readSensorModel(dir / "calib.yaml", camera_only));
  }
  // An unknown mount.
  {
    std::string bad = text;
    bad.replace(bad.find("mount: eye_to_hand"), 18, "mount: eye_on_hand");
    writeText(dir / "unknown.yaml", bad);
    const InputError e = readError(dir / "unknown.yaml", fixedAllowed());
    EXPECT_EQ(e.field(), "mount");
    EXPECT_NE(e.reason().find("unknown mount 'eye_on_hand'"), std::string::npos) << e.what();
  }
  // T_end_cam beside mount: eye_to_hand.
  {
    std::string bad = text;
    std::string extra = t_block.substr(0, t_block.find("]") + 1) + "\n";
    extra.replace(0, 11, "T_end_cam:");
    writeText(dir / "both.yaml", bad + extra);
    const InputError e = readError(dir / "both.yaml", fixedAllowed());
    EXPECT_EQ(e.field(), "T_end_cam");
    EXPECT_NE(e.reason().find("does not belong to a model with mount eye_to_hand"),
              std::string::npos)
        << e.what();
  }
  // T_base_cam in a model of a sensor on the arm.
  {
    std::string bad = text;
    bad.erase(bad.find("mount: eye_to_hand\n"), 19);
    writeText(dir / "eih_with_base_cam.yaml", bad);
    const InputError e = readError(dir / "eih_with_base_cam.yaml", fixedAllowed());
    EXPECT_EQ(e.field(), "T_base_cam");
  }
  // eye_to_hand without T_base_cam, when the hand-eye is required.
  {
    std::string bad = text;
    bad.erase(bad.find("T_base_cam:"), t_block.find("]") + 2);
    writeText(dir / "missing.yaml", bad);
    const InputError e = readError(dir / "missing.yaml", fixedAllowed());
    EXPECT_EQ(e.field(), "T_base_cam");
    EXPECT_NE(e.reason().find("missing key"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(EyeToHandFormats, DatasetYamlMount) {
  const fs::path dir = test::freshTempDir("e2h-ds");
  calib::CalibrationDataset d;
  d.directory = dir;
  d.image_width = 64;
  d.image_height = 48;
  d.mount = calib::Mount::kEyeToHand;
  for (int v = 0; v < 3; ++v) {
    calib::Capture c;
    c.view = v;
    c.board_image = "b" + std::to_string(v) + ".png";
    c.T_base_end = isometryFromAxisAngle({100.0 * v, 0, 500}, {0.1 * v, 0, 3.1});
    d.captures.push_back(c);
    writeText(dir / c.board_image, "not decoded by the reader");
  }
  calib::writeCalibrationDataset(d);
  EXPECT_NE(readText(dir / "dataset.yaml").find("\nmount: eye_to_hand\n"), std::string::npos);
  EXPECT_EQ(calib::readCalibrationDataset(dir).mount, calib::Mount::kEyeToHand);
  // Without the key: eye_in_hand.
  std::string yaml = readText(dir / "dataset.yaml");
  yaml.erase(yaml.find("mount: eye_to_hand\n"), 19);
  writeText(dir / "dataset.yaml", yaml);
  EXPECT_EQ(calib::readCalibrationDataset(dir).mount, calib::Mount::kEyeInHand);
  // An unknown value: file, line and field.
  writeText(dir / "dataset.yaml", yaml + "mount: robot\n");
  const int line = static_cast<int>(std::count(yaml.begin(), yaml.end(), '\n')) + 1;
  try {
    (void)calib::readCalibrationDataset(dir);
    FAIL() << "mount: robot was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "mount");
    EXPECT_EQ(e.line(), line);
    EXPECT_NE(e.file().find("dataset.yaml"), std::string::npos);
    EXPECT_NE(e.reason().find("allowed: eye_in_hand, eye_to_hand"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lscan
