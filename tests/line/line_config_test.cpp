// line.yaml: the shipped file parses, every setting reaches its struct, and every typo or value
// out of range is an error naming file, line, key (and the allowed range).
#include "apps/line/line_config.hpp"

#include <gtest/gtest.h>

#include <string>

#include "calib/input_error.hpp"
#include "calib/pose.hpp"

namespace lscan::apps {
namespace {

const std::string kMinimal =
    "format_version: 1\n"
    "model: m.stl\n"
    "calibration:\n"
    "  file: c.yaml\n";

InputError parseError(const std::string& text) {
  try {
    parseLineConfig(text, "line.yaml", "/base");
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no error for:\n" << text;
  return InputError("", 0, "", "");
}

void expectError(const std::string& text, int line, const std::string& field,
                 const std::string& in_reason = "") {
  const InputError e = parseError(text);
  EXPECT_EQ(e.file(), "line.yaml") << e.what();
  EXPECT_EQ(e.line(), line) << e.what();
  EXPECT_EQ(e.field(), field) << e.what();
  EXPECT_NE(e.reason().find(in_reason), std::string::npos) << e.what();
}

TEST(LineConfig, TheShippedFileParses) {
  const LineConfig c = readLineConfig(std::string(LSCAN_SOURCE_DIR) + "/config/line.yaml");
  EXPECT_EQ(c.calibration.mode, CalibrationMode::kOnSite);
  EXPECT_EQ(c.model.filename(), "prism.stl");
  EXPECT_TRUE(std::filesystem::exists(c.model)) << c.model;
  EXPECT_EQ(c.registration.filename(), "registration.yaml");
  EXPECT_EQ(c.line.chunk_frames, 8);
  EXPECT_EQ(c.line.overflow, pipeline::OverflowPolicy::kDropOldest);
  EXPECT_EQ(c.line.early_registration_share, LineRunConfig{}.early_registration_share);
  EXPECT_EQ(c.line.early_registration_first_sweep, LineRunConfig{}.early_registration_first_sweep);
  EXPECT_EQ(c.twin.cell.part_count, 0);
  EXPECT_NEAR(c.twin.cell.angle_max_rad, 2 * 3.141592653589793, 1e-12);
}

TEST(LineConfig, ValuesReachTheirStructsAndPathsAreRelativeToTheFile) {
  const LineConfig c = parseLineConfig(kMinimal +
                                           "  mode: on_site\n"
                                           "  dataset: /data/cal\n"
                                           "  limits: {max_plane_rms_mm: 0.05, "
                                           "max_hand_eye_sigma_deg: 0.1}\n"
                                           "twin: {seed: 9, parts: 4, exchange_s: 0.5, "
                                           "angle_min_deg: 10, angle_max_deg: 20, "
                                           "placement_offset_mm: 2, noise_free: true}\n"
                                           "line: {chunk_frames: 4, overflow: block, threads: 2, "
                                           "early_registration_share: 0.5, "
                                           "early_registration_first_sweep: false}\n",
                                       "line.yaml", "/base");
  EXPECT_EQ(c.model, "/base/m.stl");
  EXPECT_EQ(c.calibration.file, "/base/c.yaml");
  EXPECT_EQ(c.calibration.dataset, "/data/cal");
  EXPECT_EQ(c.calibration.mode, CalibrationMode::kOnSite);
  EXPECT_EQ(c.calibration.limits.max_plane_rms_mm, 0.05);
  EXPECT_NEAR(c.calibration.limits.max_hand_eye_sigma_rad, degToRad(0.1), 1e-15);
  EXPECT_EQ(c.calibration.limits.max_reprojection_rms_px, 0.5);  // default kept
  EXPECT_EQ(c.twin.seed, 9u);
  EXPECT_TRUE(c.twin.noise_free);
  EXPECT_EQ(c.twin.cell.part_count, 4);
  EXPECT_EQ(c.twin.cell.exchange_s, 0.5);
  EXPECT_NEAR(c.twin.cell.angle_min_rad, degToRad(10), 1e-15);
  EXPECT_NEAR(c.twin.cell.angle_max_rad, degToRad(20), 1e-15);
  EXPECT_EQ(c.twin.cell.placement_offset_mm, 2.0);
  EXPECT_EQ(c.line.chunk_frames, 4);
  EXPECT_EQ(c.line.overflow, pipeline::OverflowPolicy::kBlock);
  EXPECT_EQ(c.line.threads, 2);
  EXPECT_EQ(c.line.early_registration_share, 0.5);
  EXPECT_FALSE(c.line.early_registration_first_sweep);
  EXPECT_TRUE(LineRunConfig{}.early_registration_first_sweep);
  EXPECT_EQ(c.line.buffer_frames, 32);
}

TEST(LineConfig, UnknownKeysNameTheirLineAndTheAllowedKeys) {
  expectError(kMinimal + "lines: {}\n", 5, "lines", "allowed keys");
  expectError(kMinimal + "twin:\n  seed: 1\n  part: 3\n", 7, "twin.part", "parts");
  expectError(kMinimal + "  limits:\n    max_plane_rms: 1\n", 6,
              "calibration.limits.max_plane_rms", "max_plane_rms_mm");
  expectError(kMinimal + "line: {chunk_frames: 2, chunk_frames: 3}\n", 5, "line.chunk_frames",
              "twice");
}

TEST(LineConfig, ValuesOutOfRangeOrOfTheWrongKind) {
  expectError(kMinimal + "line:\n  chunk_frames: 0\n", 6, "line.chunk_frames",
              "out of range: 0 (allowed: an integer in [1, 256])");
  expectError(kMinimal + "twin:\n  exchange_s: -1\n", 6, "twin.exchange_s", "(0, 3600]");
  expectError(kMinimal + "twin:\n  placement_offset_mm: 11\n", 6, "twin.placement_offset_mm",
              "[0, 10]");
  expectError(kMinimal + "twin:\n  seed: abc\n", 6, "twin.seed", "an integer");
  expectError(kMinimal + "line:\n  overflow: drop\n", 6, "line.overflow",
              "allowed: block drop_oldest");
  expectError(kMinimal + "  mode: onsite\n", 5, "calibration.mode", "file on_site");
  expectError(kMinimal + "line:\n  early_registration_share: 1.5\n", 6,
              "line.early_registration_share", "[0, 1]");
  expectError(kMinimal + "line:\n  early_registration_first_sweep: 1.5\n", 6,
              "line.early_registration_first_sweep", "true or false");
  expectError(kMinimal + "twin: {angle_min_deg: 50, angle_max_deg: 40}\n", 5,
              "twin.angle_max_deg", "below angle_min_deg");
  expectError(kMinimal + "  dataset: d\n", 5, "calibration.dataset", "on_site");
}

TEST(LineConfig, RequiredKeys) {
  expectError("model: m.stl\ncalibration: {file: c.yaml}\n", 1, "format_version", "missing");
  expectError("format_version: 2\nmodel: m.stl\ncalibration: {file: c.yaml}\n", 1,
              "format_version", "[1, 1]");
  expectError("format_version: 1\ncalibration: {file: c.yaml}\n", 1, "model", "missing");
  expectError("format_version: 1\nmodel: m.stl\n", 0, "calibration.file", "missing");
  expectError("format_version: 1\nmodel: m.stl\ncalibration: 3\n", 3, "calibration",
              "expected a map");
}

}  // namespace
}  // namespace lscan::apps
