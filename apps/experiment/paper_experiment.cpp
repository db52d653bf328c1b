#include "apps/experiment/paper_experiment.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "apps/cli_common.hpp"
#include "apps/experiment/cloud_render.hpp"
#include "apps/experiment/paper_figures.hpp"
#include "apps/experiment/pose_report.hpp"
#include "apps/report/html.hpp"
#include "apps/report/plot.hpp"
#include "calib/calibration_dataset.hpp"
#include "calib/laser_plane.hpp"
#include "calib/pose.hpp"
#include "calib/sensor_model_io.hpp"
#include "registration/mesh_io.hpp"
#include "sim/dataset_generator.hpp"

namespace lscan::experiment {
namespace {

namespace fs = std::filesystem;

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string statusReason(const char* stage, const pipeline::StageStatus& s) {
  return std::string(stage) + (s.ran ? " failed: " : " did not run: ") + s.reason;
}

/// The paper's eq. (20) as an isometry (its printed rotation, not orthonormalised: only the
/// translation is shown next to lscan's).
Eigen::Vector3d paperHandEyeTranslation() {
  return {paper::kTEndCam[3], paper::kTEndCam[7], paper::kTEndCam[11]};
}

std::vector<PaperTableRow> buildTable(const PaperExperimentResult& r) {
  std::vector<PaperTableRow> t;
  const calib::CameraModel& truth_cam = r.scenario.camera.model;
  const calib::SensorModel& cf = r.calibration.closed_form;
  const std::optional<calib::SensorModel> ref =
      r.calibration.refined && r.calibration.refined->converged
          ? std::optional<calib::SensorModel>(r.calibration.refined->model)
          : std::nullopt;
  auto refined = [&](auto get) -> std::optional<double> {
    if (!ref) return std::nullopt;
    return get(*ref);
  };
  const char* intr = "intrinsics (eq. 18)";
  t.push_back({intr, "fx [px]", paper::kFx, cf.camera.fx,
               refined([](const calib::SensorModel& m) { return m.camera.fx; }), truth_cam.fx, 2});
  t.push_back({intr, "fy [px]", paper::kFy, cf.camera.fy,
               refined([](const calib::SensorModel& m) { return m.camera.fy; }), truth_cam.fy, 2});
  t.push_back({intr, "cx [px]", paper::kCx, cf.camera.cx,
               refined([](const calib::SensorModel& m) { return m.camera.cx; }), truth_cam.cx, 2});
  t.push_back({intr, "cy [px]", paper::kCy, cf.camera.cy,
               refined([](const calib::SensorModel& m) { return m.camera.cy; }), truth_cam.cy, 2});
  t.push_back({intr, "reprojection RMS [px]", std::nullopt, r.calibration.camera.rms_px,
               ref ? std::optional<double>(r.calibration.refined->feature_rms_px) : std::nullopt,
               std::nullopt, 3});

  const char* plane = "laser plane (eq. 19)";
  const auto paperForm = [](const calib::LaserPlane& p, int i) -> std::optional<double> {
    const auto f = calib::paperFormFromPlane(p);
    if (!f) return std::nullopt;
    return i == 0 ? f->l1 : i == 1 ? f->l2 : f->l3_mm;
  };
  const char* names[3] = {"l1 (z = l1 x + l2 y + l3)", "l2", "l3 [mm]"};
  for (int i = 0; i < 3; ++i) {
    t.push_back({plane, names[i], paper::kLaserPlaneL[i], paperForm(cf.laser_plane, i),
                 ref ? paperForm(ref->laser_plane, i) : std::nullopt,
                 paperForm(r.scenario.laser.plane, i), i == 2 ? 3 : 4});
  }
  const calib::LaserPlane& truth_plane = r.scenario.laser.plane;
  t.push_back({plane, "distance d [mm] (n.p = d)", std::nullopt, cf.laser_plane.distance_mm,
               refined([](const calib::SensorModel& m) { return m.laser_plane.distance_mm; }),
               truth_plane.distance_mm, 3});
  t.push_back({plane, "normal angle to truth [deg]", std::nullopt,
               radToDeg(calib::angleBetweenRad(cf.laser_plane, truth_plane)),
               refined([&](const calib::SensorModel& m) {
                 return radToDeg(calib::angleBetweenRad(m.laser_plane, truth_plane));
               }),
               0.0, 4});

  const char* he = "hand-eye T_end_cam (eq. 20)";
  const Eigen::Isometry3d& truth_he = r.scenario.T_end_cam;
  const Eigen::Vector3d paper_t = paperHandEyeTranslation();
  const char* axes[3] = {"tx [mm]", "ty [mm]", "tz [mm]"};
  for (int i = 0; i < 3; ++i) {
    t.push_back({he, axes[i], paper_t[i], cf.T_end_cam.translation()[i],
                 refined([i](const calib::SensorModel& m) { return m.T_end_cam.translation()[i]; }),
                 truth_he.translation()[i], 3});
  }
  t.push_back({he, "translation error [mm]", std::nullopt,
               poseDifference(cf.T_end_cam, truth_he).translation_mm,
               refined([&](const calib::SensorModel& m) {
                 return poseDifference(m.T_end_cam, truth_he).translation_mm;
               }),
               0.0, 3});
  t.push_back({he, "rotation error [deg]", std::nullopt,
               radToDeg(poseDifference(cf.T_end_cam, truth_he).rotation_rad),
               refined([&](const calib::SensorModel& m) {
                 return radToDeg(poseDifference(m.T_end_cam, truth_he).rotation_rad);
               }),
               0.0, 4});

  const char* t2 = "Table II (verification)";
  const pipeline::VerificationResult& v = r.verification;
  t.push_back({t2, "intersection points", double(paper::kVerificationPoints), std::nullopt,
               double(v.points.size()), std::nullopt, 0});
  t.push_back({t2, "interval error mean [mm]", paper::kIntervalErrorMeanMm, std::nullopt,
               v.interval_error.mean_mm, 0.0, 3});
  t.push_back({t2, "interval error std [mm]", paper::kIntervalErrorStdMm, std::nullopt,
               v.interval_error.std_mm, 0.0, 3});
  t.push_back({t2, "plane fitting error mean [mm]", paper::kPlaneFitErrorMeanMm, std::nullopt,
               v.plane_error.mean_mm, 0.0, 3});
  t.push_back({t2, "plane fitting error std [mm]", paper::kPlaneFitErrorStdMm, std::nullopt,
               v.plane_error.std_mm, 0.0, 3});
  if (v.absolute_error) {
    t.push_back({t2, "absolute 3-D error mean [mm]", std::nullopt, std::nullopt,
                 v.absolute_error->mean_mm, 0.0, 3});
  }

  const registration::RelativePoseErrorSummary& s = r.pose.summary;
  const char* t3 = "Table III (pose, translation)";
  t.push_back({t3, "trials", std::nullopt, std::nullopt, double(s.trials), std::nullopt, 0});
  const double paper_trans[4] = {paper::kTransXMm, paper::kTransYMm, paper::kTransZMm,
                                 paper::kTransEMm};
  const char* trans[4] = {"Trans-X [mm]", "Trans-Y [mm]", "Trans-Z [mm]", "Trans-E [mm]"};
  for (int i = 0; i < 4; ++i) {
    const double value = i < 3 ? s.mean_abs_translation_mm[i] : s.mean_translation_norm_mm;
    t.push_back({t3, trans[i], paper_trans[i], std::nullopt, value, 0.0, 4});
  }
  const char* t4 = "Table IV (pose, rotation Z-Y-X)";
  const double paper_rot[3] = {paper::kRotXDeg, paper::kRotYDeg, paper::kRotZDeg};
  const char* rot[3] = {"Rot-X [deg]", "Rot-Y [deg]", "Rot-Z [deg]"};
  for (int i = 0; i < 3; ++i) {
    t.push_back(
        {t4, rot[i], paper_rot[i], std::nullopt, radToDeg(s.mean_abs_rotation_zyx_rad[i]), 0.0, 5});
  }
  t.push_back({t4, "absolute T_base_object error [mm]", std::nullopt, std::nullopt,
               r.pose.mean_absolute_translation_mm, 0.0, 4});
  t.push_back({"time", "calibration compute [s] (paper: none given)", std::nullopt, std::nullopt,
               r.calibration_seconds, std::nullopt, 2});
  t.push_back({"time", "on-site calibration [min]", paper::kOnSiteCalibrationMinutes, std::nullopt,
               std::nullopt, std::nullopt, 0});
  return t;
}

std::string cell(const std::optional<double>& v, int decimals) {
  if (!v || !std::isfinite(*v)) return "-";
  return apps::formatFixed(*v, decimals);
}

std::string jsonCell(const std::optional<double>& v) {
  if (!v || !std::isfinite(*v)) return "null";
  std::ostringstream s;
  s.precision(10);
  s << *v;
  return s.str();
}

void writeCalibrationPlots(const PaperExperimentResult& r, const fs::path& out,
                           std::vector<fs::path>& files) {
  const pipeline::CalibrationStageResult& c = r.calibration;
  // Per-view reprojection RMS of the closed form (Zhang).
  std::vector<std::string> categories;
  report::ValueSeries rms{"closed form (Zhang)", {}};
  for (const calib::CalibratedView& v : c.camera.views) {
    categories.push_back("view " + std::to_string(v.view));
    rms.values.push_back(v.rms_px);
  }
  report::PlotSpec spec;
  spec.title = "Reprojection error per view (calibration, 16 images)";
  spec.x_label = "view";
  spec.y_label = "RMS [px]";
  report::writeBarChart((out / "reprojection_errors.png").string(), spec, categories, {rms});
  files.push_back("reprojection_errors.png");

  // Laser-plane residuals of the stripe points against the final plane, by view, vs depth.
  const calib::LaserPlane& plane = c.model.laser_plane;
  std::vector<report::Series> series(c.laser_views.size());
  for (std::size_t k = 0; k < c.laser_views.size(); ++k) {
    series[k].label = "view " + std::to_string(c.laser_views[k].view);
  }
  for (std::size_t i = 0; i < c.plane_points_cam_mm.size(); ++i) {
    const int k = c.plane_point_views[i];
    if (k < 0 || k >= static_cast<int>(series.size())) continue;
    const Eigen::Vector3d& p = c.plane_points_cam_mm[i];
    series[k].x.push_back(p.z());
    series[k].y.push_back(1000.0 * (plane.normal_cam.dot(p) - plane.distance_mm));
  }
  spec = {};
  spec.title = "Laser-plane residuals of the stripe points (calibrated plane)";
  spec.x_label = "depth z_cam [mm]";
  spec.y_label = "signed distance to the plane [um]";
  report::writeScatterPlot((out / "laser_plane_residuals.png").string(), spec, series);
  files.push_back("laser_plane_residuals.png");

  // Interval errors like Fig. 9.
  categories.clear();
  report::ValueSeries errors{"measured - nominal", {}};
  for (const pipeline::IntervalMeasurement& m : r.verification.intervals) {
    categories.push_back(std::to_string(m.view_a) + "-" + std::to_string(m.view_b) +
                         (m.family == pipeline::GridFamily::kX ? " x" : " y") +
                         std::to_string(m.index));
    errors.values.push_back(m.error_mm);
  }
  spec = {};
  spec.title = "Interval measurement error between neighbouring poses (Fig. 9, Table II)";
  spec.x_label = "views, grid line";
  spec.y_label = "error [mm]";
  spec.y_references = {{paper::kIntervalErrorMeanMm, "paper mean |error|"},
                       {-paper::kIntervalErrorMeanMm, ""}};
  report::writeBarChart((out / "interval_errors.png").string(), spec, categories, {errors});
  files.push_back("interval_errors.png");
}

void writeIndex(const PaperExperimentResult& r, const PaperExperimentOptions& o,
                const fs::path& out, std::vector<fs::path>& files) {
  report::HtmlPage page("lscan: the paper's study on the digital twin");
  page.paragraph(
      "Wang et al., \"An Efficient Calibration Method of Line Structured Light Vision Sensor in "
      "Robotic Eye-in-Hand System\", IEEE Sensors J. 2020, section IV, reproduced on lscan's "
      "digital twin of the rig. Seed " +
      std::to_string(o.seed) + (o.quick ? ", quick run." : "."));
  page.preformatted("lscan experiment paper --out " + o.out.string() + " --seed " +
                    std::to_string(o.seed) + (o.quick ? " --quick" : ""));
  page.heading("Paper, lscan and the twin's truth side by side");
  std::vector<std::vector<std::string>> rows;
  for (const PaperTableRow& row : r.table) {
    rows.push_back({row.section, row.quantity, cell(row.paper, row.decimals),
                    cell(row.closed_form, row.decimals), cell(row.refined, row.decimals),
                    cell(row.truth, row.decimals)});
  }
  page.table({"", "quantity", "paper", "lscan closed form", "lscan", "twin truth"}, rows);
  page.paragraph(
      "lscan = joint refinement for the calibration rows, and the measurement with the calibrated "
      "model for Tables II-IV. Table III/IV errors are means of |error| over the relative "
      "transforms between consecutive platform positions 10 deg apart; the paper does not say "
      "how many it measured.");
  page.heading("Calibration");
  page.image("reprojection_errors.png", "reprojection errors",
             "Reprojection RMS of each board view (closed form).");
  page.image("laser_plane_residuals.png", "laser plane residuals",
             "Stripe points on the boards against the calibrated laser plane.");
  page.heading("Accuracy verification (Table II)");
  page.image("interval_errors.png", "interval errors", "Interval error per neighbouring pair.");
  page.heading("Pose measurement (Tables III-IV)");
  page.image("pose_translation_errors.png", "translation errors", "Fig. 13 on the twin.");
  page.image("pose_rotation_errors.png", "rotation errors", "Fig. 14 on the twin.");
  page.image("registered_cloud.png", "registered cloud",
             "Position 0: the scan (green near the model, red 0.5 mm or more away) over the CAD "
             "model, both in the object frame.");
  {
    std::ostringstream coverage;
    printCoverageTable(r.pose.coverage, coverage);
    page.paragraph(
        "Each measured pose's stated 1-sigma (docs/conventions.md, \"Pose covariance\") against "
        "the truth: the share of positions with the true pose within 2 sigma, per axis (the "
        "bench over several parts: lscan experiment pose --coverage).");
    page.preformatted(coverage.str());
  }
  page.heading("Files");
  std::vector<std::string> items;
  for (const fs::path& f : files) items.push_back(f.string());
  items.push_back("results.json");
  page.list(items);
  page.write((out / "index.html").string());
  files.push_back("index.html");
}

}  // namespace

PaperExperimentResult runPaperExperiment(const PaperExperimentOptions& o,
                                         const StepProgress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  PaperExperimentResult r;
  r.scenario = o.scenario ? *o.scenario : sim::defaultScenario();
  const fs::path& out = o.out;
  auto notify = [&](const std::string& step, long done, long total) {
    if (progress) progress(step, done, total);
  };
  // Fail early on a missing model, before minutes of work.
  const registration::TriangleMesh mesh = registration::loadMesh(o.model);
  fs::create_directories(out);

  // 1. Calibration dataset and calibration.
  sim::GenerateOptions g;
  g.directory = out / "calibration";
  g.seed = o.seed;
  g.progress = [&](long done, long total) { notify("simulate calibration", done, total); };
  const sim::GenerateSummary cal = sim::generateCalibrationDataset(r.scenario, g);
  if (!cal.valid) throw std::runtime_error("simulate calibration: " + cal.reason);
  const auto t_cal = std::chrono::steady_clock::now();
  const calib::CalibrationDataset dataset = calib::readCalibrationDataset(g.directory);
  pipeline::CalibrationStageOptions cal_options;
  const pipeline::CalibrationImages images =
      pipeline::loadCalibrationImages(dataset, cal_options.laser_channel);
  r.calibration = pipeline::runCalibrationStage(dataset, images, cal_options,
                                                [&](const std::string& step, int done, int total) {
                                                  notify("calibrate: " + step, done, total);
                                                });
  r.calibration_seconds = secondsSince(t_cal);
  const pipeline::CalibrationStageResult& c = r.calibration;
  if (!c.camera_status.ok)
    throw std::runtime_error(statusReason("calibration: camera", c.camera_status));
  if (!c.plane_status.ok) {
    std::string views;
    for (const pipeline::LaserViewReport& v : c.laser_views) {
      views += (views.empty() ? "" : ", ") + std::string("view ") + std::to_string(v.view) + ": " +
               std::to_string(v.stripe_points) + " stripe points, " + std::to_string(v.on_board) +
               " on the board" + (v.skipped.empty() ? "" : " (" + v.skipped + ")");
    }
    throw std::runtime_error(statusReason("calibration: laser plane", c.plane_status) + " [" +
                             views + "]");
  }
  if (!c.hand_eye_status.ok) {
    throw std::runtime_error(statusReason("calibration: hand-eye", c.hand_eye_status));
  }
  calib::CalibrationInfo info = c.info;
  info.source = g.directory.string();
  for (const std::string& w : c.warnings) info.warnings.push_back(w);
  info.residuals["compute_time_s"] = r.calibration_seconds;
  calib::writeSensorModel(out / "calib.yaml", c.model, info);
  r.files.push_back("calib.yaml");
  r.files.push_back("calibration/");

  // 2. Verification (Table II) with the calibrated model.
  g.directory = out / "verification";
  g.seed = o.seed + 1;
  g.progress = [&](long done, long total) { notify("simulate verification", done, total); };
  const sim::GenerateSummary ver = sim::generateVerificationDataset(r.scenario, g);
  if (!ver.valid) throw std::runtime_error("simulate verification: " + ver.reason);
  notify("verify", 0, 1);
  const calib::CalibrationDataset ver_dataset = calib::readCalibrationDataset(g.directory);
  const std::optional<pipeline::VerificationTruth> truth =
      pipeline::readVerificationTruth(ver_dataset.directory);
  const pipeline::CalibrationImages ver_images =
      pipeline::loadCalibrationImages(ver_dataset, cal_options.laser_channel);
  r.verification =
      pipeline::runVerification(ver_dataset, ver_images, c.model, truth ? &*truth : nullptr);
  notify("verify", 1, 1);
  if (!r.verification.valid) {
    throw std::runtime_error("verification failed: " + r.verification.reason);
  }
  r.files.push_back("verification/");

  // 3. Pose experiment (Tables III-IV) with the calibrated model.
  PoseExperimentOptions pose;
  pose.trials = o.trials;
  pose.sweep_speed_mm_s = o.sweep_speed_mm_s;
  pose.seed = o.seed + 2;
  pose.clouds_directory = out / "clouds";
  pose.keep_object_points = true;
  pose.model_file = o.model.string();
  fs::create_directories(pose.clouds_directory);
  notify("pose experiment", 0, pose.trials + 1);
  r.pose = runPoseExperiment(r.scenario, c.model, mesh, pose,
                             [&](int done, int total) { notify("pose experiment", done, total); });
  for (const PositionMeasurement& p : r.pose.positions) {
    if (!p.cloud_file.empty()) r.files.push_back(fs::relative(p.cloud_file, out));
  }

  // 4-5. Table, plots, page, JSON.
  r.table = buildTable(r);
  writeCalibrationPlots(r, out, r.files);
  for (const fs::path& f : writePoseHistograms(r.pose, out)) r.files.push_back(f.filename());
  const PositionMeasurement* shown = nullptr;
  for (const PositionMeasurement& p : r.pose.positions) {
    if (p.registered) {
      shown = &p;
      break;
    }
  }
  if (shown) {
    CloudRenderOptions render;
    render.title = "position " + std::to_string(shown->position) +
                   ": registered scan over the CAD model (object frame)";
    writeRegisteredCloudImage(out / "registered_cloud.png", mesh, shown->object_points_object_mm,
                              shown->object_distances_mm, render);
    r.files.push_back("registered_cloud.png");
  }
  r.seconds = secondsSince(t0);
  writeIndex(r, o, out, r.files);
  report::writeReportFile((out / "results.json").string(), paperExperimentJson(r) + "\n");
  r.files.push_back("results.json");
  r.seconds = secondsSince(t0);
  return r;
}

std::string paperTableText(const std::vector<PaperTableRow>& table) {
  std::string text;
  char line[256];
  std::snprintf(line, sizeof line, "%-44s %12s %14s %12s %12s\n", "", "paper", "closed form",
                "lscan", "twin truth");
  text += line;
  std::string section;
  for (const PaperTableRow& row : table) {
    if (row.section != section) {
      section = row.section;
      text += section + "\n";
    }
    std::snprintf(line, sizeof line, "  %-42s %12s %14s %12s %12s\n", row.quantity.c_str(),
                  cell(row.paper, row.decimals).c_str(),
                  cell(row.closed_form, row.decimals).c_str(),
                  cell(row.refined, row.decimals).c_str(), cell(row.truth, row.decimals).c_str());
    text += line;
  }
  return text;
}

std::string paperExperimentJson(const PaperExperimentResult& r) {
  std::ostringstream j;
  j << "{\"seconds\": " << jsonCell(r.seconds)
    << ", \"calibration_seconds\": " << jsonCell(r.calibration_seconds) << ", \"table\": [";
  for (std::size_t i = 0; i < r.table.size(); ++i) {
    const PaperTableRow& row = r.table[i];
    j << (i ? ", " : "") << "{\"section\": \"" << apps::jsonEscape(row.section)
      << "\", \"quantity\": \"" << apps::jsonEscape(row.quantity)
      << "\", \"paper\": " << jsonCell(row.paper)
      << ", \"closed_form\": " << jsonCell(row.closed_form)
      << ", \"lscan\": " << jsonCell(row.refined) << ", \"truth\": " << jsonCell(row.truth) << "}";
  }
  const pipeline::VerificationResult& v = r.verification;
  j << "], \"verification\": {\"points\": " << v.points.size() << ", \"intervals_mm\": [";
  for (std::size_t i = 0; i < v.intervals.size(); ++i) {
    j << (i ? ", " : "") << "{\"a\": " << v.intervals[i].view_a
      << ", \"b\": " << v.intervals[i].view_b
      << ", \"measured\": " << jsonCell(v.intervals[i].measured_mm)
      << ", \"nominal\": " << jsonCell(v.intervals[i].nominal_mm)
      << ", \"error\": " << jsonCell(v.intervals[i].error_mm) << "}";
  }
  j << "]}, \"pose\": " << poseExperimentJson(r.pose) << ", \"files\": [";
  for (std::size_t i = 0; i < r.files.size(); ++i) {
    j << (i ? ", " : "") << "\"" << apps::jsonEscape(r.files[i].string()) << "\"";
  }
  j << "]}";
  return j.str();
}

}  // namespace lscan::experiment
