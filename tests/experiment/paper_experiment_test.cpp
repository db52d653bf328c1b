// The paper's whole study on the twin (a short version): the report folder holds every listed
// file, the table puts the paper's figures beside lscan's, and a failing stage is a clear error.

#include "apps/experiment/paper_experiment.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "apps/experiment/paper_figures.hpp"
#include "calib/input_error.hpp"
#include "calib/sensor_model_io.hpp"
#include "support/temp_dir.hpp"

namespace lscan::experiment {
namespace {

namespace fs = std::filesystem;

std::string readText(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const PaperTableRow* findRow(const std::vector<PaperTableRow>& table, const std::string& quantity) {
  for (const PaperTableRow& row : table) {
    if (row.quantity == quantity) return &row;
  }
  return nullptr;
}

TEST(PaperExperiment, ShortStudyWritesTheWholeReport) {
  PaperExperimentOptions options;
  options.out = test::freshTempPath("short");
  options.model = fs::path(LSCAN_SOURCE_DIR) / "models/prism.stl";
  options.trials = 1;
  options.sweep_speed_mm_s = 200.0;
  std::vector<std::string> steps;
  const PaperExperimentResult r =
      runPaperExperiment(options, [&](const std::string& step, long, long) {
        if (steps.empty() || steps.back() != step) steps.push_back(step);
      });
  const fs::path& out = options.out;
  for (const char* file :
       {"calib.yaml", "calibration/truth.yaml", "calibration/dataset.yaml",
        "verification/truth.yaml", "clouds/position_00.ply", "clouds/position_01.ply",
        "reprojection_errors.png", "laser_plane_residuals.png", "interval_errors.png",
        "pose_translation_errors.png", "pose_rotation_errors.png", "registered_cloud.png",
        "index.html", "results.json"}) {
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;
    EXPECT_GT(fs::file_size(out / file), 0u) << file;
  }
  // The page shows every plot.
  const std::string html = readText(out / "index.html");
  for (const char* png :
       {"reprojection_errors.png", "laser_plane_residuals.png", "interval_errors.png",
        "pose_translation_errors.png", "pose_rotation_errors.png", "registered_cloud.png"}) {
    EXPECT_NE(html.find(std::string("src=\"") + png + "\""), std::string::npos) << png;
  }
  // calib.yaml is the calibration the table reports, and it reads back.
  const calib::LoadedSensorModel calib = calib::readSensorModel(out / "calib.yaml");
  EXPECT_DOUBLE_EQ(calib.model.camera.fx, r.calibration.model.camera.fx);
  EXPECT_NEAR(calib.model.camera.fx, r.scenario.camera.model.fx, 3.0);

  // The table: paper figures beside lscan's measured ones and the truth.
  const PaperTableRow* fx = findRow(r.table, "fx [px]");
  ASSERT_NE(fx, nullptr);
  EXPECT_EQ(fx->paper, paper::kFx);
  EXPECT_EQ(fx->truth, r.scenario.camera.model.fx);
  EXPECT_EQ(fx->refined, r.calibration.refined->model.camera.fx);
  const PaperTableRow* interval = findRow(r.table, "interval error mean [mm]");
  ASSERT_NE(interval, nullptr);
  EXPECT_EQ(interval->paper, paper::kIntervalErrorMeanMm);
  EXPECT_EQ(interval->refined, r.verification.interval_error.mean_mm);
  const PaperTableRow* trans_e = findRow(r.table, "Trans-E [mm]");
  ASSERT_NE(trans_e, nullptr);
  EXPECT_EQ(trans_e->paper, paper::kTransEMm);
  ASSERT_TRUE(r.pose.complete) << r.pose.reason;
  EXPECT_EQ(trans_e->refined, r.pose.summary.mean_translation_norm_mm);
  EXPECT_EQ(r.pose.summary.trials, 1);

  const std::string json = readText(out / "results.json");
  EXPECT_NE(json.find("\"table_iii\""), std::string::npos);
  EXPECT_NE(json.find("\"Trans-E [mm]\""), std::string::npos);
  // Progress went through every stage in order.
  ASSERT_GE(steps.size(), 4u);
  EXPECT_EQ(steps.front(), "simulate calibration");
  EXPECT_EQ(steps.back(), "pose experiment");
  fs::remove_all(out);
}

TEST(PaperExperiment, AMissingModelIsAnInputErrorBeforeAnyWork) {
  PaperExperimentOptions options;
  options.out = test::freshTempPath("nomodel");
  options.model = options.out / "missing.stl";
  try {
    runPaperExperiment(options);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.stl"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(options.out));
}

TEST(PaperExperiment, AFailingCalibrationStageStopsWithItsReason) {
  PaperExperimentOptions options;
  options.out = test::freshTempPath("nolaser");
  options.model = fs::path(LSCAN_SOURCE_DIR) / "models/prism.stl";
  sim::Scenario scenario = sim::defaultScenario();
  scenario.laser.peak_white_dn_at_250mm = 0.0;  // the laser is off: no stripe to fit a plane to
  options.scenario = scenario;
  try {
    runPaperExperiment(options);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("calibration: laser plane", 0), 0u) << e.what();
  }
  EXPECT_FALSE(fs::exists(options.out / "calib.yaml"));
  fs::remove_all(options.out);
}

}  // namespace
}  // namespace lscan::experiment
