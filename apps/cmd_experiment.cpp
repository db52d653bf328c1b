// `lscan experiment pose|paper`: the paper's experiments (section IV) on the digital twin.
//   pose:  IV-D, Tables III-IV: the prism on the rotary platform turned in 10 deg steps, each
//          position scanned in memory, registered to the CAD model, relative transforms vs truth.
//   paper: the whole study (calibration, Table II, Tables III-IV) with one side-by-side table and
//          a report folder (what `make demo` runs).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <vector>

#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>

#include "apps/cli_common.hpp"
#include "apps/experiment/paper_experiment.hpp"
#include "apps/experiment/paper_figures.hpp"
#include "apps/experiment/pose_experiment.hpp"
#include "apps/experiment/pose_report.hpp"
#include "apps/experiment/scene_experiment.hpp"
#include "calib/input_error.hpp"
#include "calib/pose.hpp"
#include "calib/sensor_model_io.hpp"
#include "registration/mesh_io.hpp"
#include "sim/scenario.hpp"

namespace lscan::apps {
namespace {

namespace fs = std::filesystem;

struct PoseCliOptions {
  int trials = 10;
  double step_deg = experiment::paper::kPoseStepDeg;
  double start_deg = 0.0;
  CLI::Option* start = nullptr;
  double speed_mm_s = 0.0;
  std::string calib;
  std::string model = "models/prism.stl";
  std::string out;
  std::uint64_t seed = 1;
  bool json = false;
  bool quiet = false;
  bool scenes = false;
  int poses = 10;
  bool coverage = false;
  int angles = 6;
  int seeds = 3;
  std::vector<std::string> scene_names;
};

struct PaperCliOptions {
  std::string out;
  std::string model = "models/prism.stl";
  std::uint64_t seed = 1;
  bool quick = false;
  bool force = false;
  bool json = false;
  bool quiet = false;
};

/// Refuses a non-empty output directory unless forced (as `lscan simulate` does).
void checkOutputDirectory(const fs::path& dir, bool force) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) {
    throw InputError(dir.string(), 0, "--out", "exists and is not a directory");
  }
  if (!force && fs::is_directory(dir, ec) && !fs::is_empty(dir, ec)) {
    throw InputError(dir.string(), 0, "--out", "is not empty (use --force to overwrite)");
  }
}

void runScenes(const PoseCliOptions& o, const sim::Scenario& scenario,
               const calib::SensorModel& sensor, const std::string& sensor_name) {
  std::vector<experiment::SceneKind> kinds = experiment::standardSceneKinds();
  if (!o.scene_names.empty()) {
    std::vector<experiment::SceneKind> chosen;
    for (const std::string& name : o.scene_names) {
      const auto it = std::find_if(kinds.begin(), kinds.end(),
                                   [&](const experiment::SceneKind& k) { return k.name == name; });
      if (it == kinds.end()) {
        std::string known;
        for (const auto& k : kinds) known += (known.empty() ? "" : ", ") + k.name;
        throw InputError("<command line>", 0, "--scene",
                         "unknown scene '" + name + "' (" + known + ")");
      }
      chosen.push_back(*it);
    }
    kinds = chosen;
  }
  experiment::SceneExperimentOptions options;
  options.poses = o.poses;
  options.seed = o.seed;
  if (o.speed_mm_s > 0) options.sweep_speed_mm_s = o.speed_mm_s;
  std::ostream& text = o.json ? std::cerr : std::cout;
  if (!o.quiet) {
    text << "scene experiment: " << kinds.size() << " scene kinds x " << o.poses
         << " poses, sweep " << options.sweep_speed_mm_s << " mm/s, sensor model: " << sensor_name
         << "\n";
  }
  ProgressBar bar("scenes", static_cast<long>(kinds.size()) * o.poses, o.quiet);
  const experiment::SceneExperimentResult result = experiment::runSceneExperiment(
      scenario, sensor, kinds, options, [&bar](int done, int) { bar.update(done); });
  bar.finish();
  if (o.json) {
    std::cout << experiment::sceneExperimentJson(result) << "\n";
  } else {
    std::cout << experiment::sceneExperimentText(result);
  }
  if (result.wrong > 0) {
    throw std::runtime_error("scene experiment: " + std::to_string(result.wrong) +
                             " wrong poses reported as registered");
  }
}

void runCoverage(const PoseCliOptions& o, const sim::Scenario& scenario,
                 const calib::SensorModel& sensor, const std::string& sensor_name,
                 const std::map<std::string, double>& calibration_sigmas) {
  experiment::CoverageBenchOptions options;
  options.angles = o.angles;
  options.seeds = o.seeds;
  options.seed = o.seed;
  options.sweep_speed_mm_s = o.speed_mm_s;
  options.calibration_sigmas = calibration_sigmas;
  const int total = static_cast<int>(options.parts.size()) * o.angles * o.seeds;
  std::ostream& text = o.json ? std::cerr : std::cout;
  if (!o.quiet) {
    text << "coverage bench: " << options.parts.size() << " parts x " << o.angles << " angles x "
         << o.seeds << " seeds, sensor model: " << sensor_name << "\n";
  }
  ProgressBar bar("scans", total, o.quiet);
  const experiment::CoverageBenchResult result = experiment::runCoverageBench(
      scenario, sensor, options, [&bar](int done, int) { bar.update(done); });
  bar.finish();
  if (o.json) {
    std::cout << experiment::coverageBenchJson(result) << "\n";
  } else {
    experiment::printCoverageBench(result, std::cout);
  }
}

void runPose(const PoseCliOptions& o) {
  const sim::Scenario scenario = sim::defaultScenario();
  calib::SensorModel sensor;
  std::map<std::string, double> calibration_sigmas;  // the calib file's stated 1-sigma
  std::string sensor_name = o.calib;
  if (o.calib.empty()) {
    sensor.camera = scenario.camera.model;
    sensor.laser_plane = scenario.laser.plane;
    sensor.T_end_cam = scenario.T_end_cam;
    sensor_name = "the twin's true sensor model (no --calib)";
  } else {
    const calib::LoadedSensorModel loaded = calib::readSensorModel(o.calib);
    sensor = loaded.model;
    calibration_sigmas = loaded.info.sigmas;
    if (sensor.camera.width != scenario.camera.model.width ||
        sensor.camera.height != scenario.camera.model.height) {
      throw InputError(o.calib, 0, "image_width",
                       "the model's camera is " + std::to_string(sensor.camera.width) + "x" +
                           std::to_string(sensor.camera.height) + ", the twin's " +
                           std::to_string(scenario.camera.model.width) + "x" +
                           std::to_string(scenario.camera.model.height));
    }
  }
  if (o.scenes) {
    runScenes(o, scenario, sensor, sensor_name);
    return;
  }
  if (o.coverage) {
    runCoverage(o, scenario, sensor, sensor_name, calibration_sigmas);
    return;
  }
  const registration::TriangleMesh mesh = registration::loadMesh(o.model);
  experiment::PoseExperimentOptions options;
  options.trials = o.trials;
  options.step_rad = degToRad(o.step_deg);
  if (*o.start) options.start_angle_rad = degToRad(o.start_deg);
  options.seed = o.seed;
  options.sweep_speed_mm_s = o.speed_mm_s;
  options.model_file = o.model;
  options.calibration_sigmas = calibration_sigmas;
  if (!o.out.empty()) {
    fs::create_directories(o.out);
    options.clouds_directory = o.out;
  }
  std::ostream& text = o.json ? std::cerr : std::cout;
  if (!o.quiet) {
    text << "pose experiment: " << o.trials + 1 << " platform positions " << o.step_deg
         << " deg apart, sensor model: " << sensor_name << ", CAD model: " << o.model << "\n";
  }
  ProgressBar bar("positions", o.trials + 1, o.quiet);
  const experiment::PoseExperimentResult result = experiment::runPoseExperiment(
      scenario, sensor, mesh, options, [&bar](int done, int) { bar.update(done); });
  bar.finish();
  if (!o.out.empty()) {
    for (const fs::path& f : experiment::writePoseHistograms(result, o.out)) {
      text << "wrote " << f.string() << "\n";
    }
  }
  if (o.json) {
    std::cout << experiment::poseExperimentJson(result) << "\n";
  } else {
    experiment::printPoseExperiment(result, std::cout);
  }
  if (!result.complete) throw std::runtime_error("pose experiment incomplete: " + result.reason);
}

void runPaper(const PaperCliOptions& o) {
  const fs::path out(o.out);
  checkOutputDirectory(out, o.force);
  experiment::PaperExperimentOptions options;
  options.out = out;
  options.model = o.model;
  options.seed = o.seed;
  options.quick = o.quick;
  if (o.quick) {
    options.trials = 3;
    options.sweep_speed_mm_s = 150.0;
  }
  std::unique_ptr<ProgressBar> bar;
  std::string current;
  const bool quiet = o.quiet;
  std::ostream& text = o.json ? std::cerr : std::cout;
  const experiment::PaperExperimentResult r = experiment::runPaperExperiment(
      options, [&](const std::string& step, long done, long total) {
        if (step != current) {
          if (bar) bar->finish();
          bar = std::make_unique<ProgressBar>(step, total, quiet);
          current = step;
        }
        bar->update(done);
      });
  if (bar) bar->finish();
  if (o.json) {
    std::cout << experiment::paperExperimentJson(r) << "\n";
  } else {
    experiment::printPoseExperiment(r.pose, text);
    text << "\n";
  }
  text << "The paper's study on the twin (seed " << o.seed << (o.quick ? ", quick" : "")
       << "): paper / lscan closed form / lscan (joint refinement; measurements with it) / "
          "twin truth\n"
       << experiment::paperTableText(r.table);
  char line[160];
  std::snprintf(line, sizeof line, "experiment paper: %.1f s; report %s\n", r.seconds,
                (out / "index.html").string().c_str());
  text << line;
  if (!r.pose.complete) throw std::runtime_error("pose experiment incomplete: " + r.pose.reason);
}

}  // namespace

void registerExperimentCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "experiment", "The paper's experiments (section IV) end to end on the digital twin.");
  cmd->require_subcommand(1);

  auto pose = std::make_shared<PoseCliOptions>();
  CLI::App* p = cmd->add_subcommand(
      "pose",
      "The pose measurement experiment (IV-D, Tables III-IV): the prism target on the rotary "
      "platform is turned in --step-deg steps --trials times; at every position the twin's sweep "
      "is rendered in memory, run through the frame pipeline into a cloud in the base frame, the "
      "platform plane removed, and the cloud registered to the CAD model with no initial guess "
      "(point-pair voting, then point-to-plane ICP). The transforms between consecutive measured "
      "poses are compared with the true ones: Trans-X/Y/Z/E (mm) and Rot-X/Y/Z (Z-Y-X Euler, "
      "deg), printed next to the paper's values. With --out, writes the clouds (position_NN.ply) "
      "and the error histograms (Figs. 13-14). The robot stream of the in-memory sweep has no "
      "encoder error (the twin models it only in recordings).\n"
      "Example: lscan experiment pose --calib build/demo/calib.yaml --out /tmp/pose");
  p->add_option("--trials", pose->trials, "relative transforms (the platform takes N + 1 positions)")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  p->add_option("--step-deg", pose->step_deg, "platform turn between positions (deg)")
      ->check(CLI::Range(-90.0, 90.0))
      ->capture_default_str();
  pose->start = p->add_option("--start-deg", pose->start_deg,
                              "platform angle of the first position (deg; default: the twin's "
                              "scan angle, 30)");
  p->add_option("--speed", pose->speed_mm_s,
                "sweep speed (mm/s; default: the twin's 50, about 230 frames a position)")
      ->check(CLI::PositiveNumber);
  p->add_option("--calib,-c", pose->calib,
                "sensor model (lscan calibrate's output); default: the twin's truth");
  p->add_option("--model", pose->model, "the prism's CAD model (STL/PLY/OBJ, mm)")
      ->capture_default_str();
  p->add_option("--out,-o", pose->out, "directory for the clouds and the histograms");
  p->add_option("--seed", pose->seed, "random seed of the twin")->capture_default_str();
  p->add_flag("--json", pose->json, "print the result as one JSON object");
  p->add_flag("-q,--quiet", pose->quiet, "no progress output");
  p->add_flag("--scenes", pose->scenes,
              "instead: the scene set (docs/twin.md, \"Scan scenes\"): parts on belts and "
              "pallet edges, with clamps and neighbours, cut by the sweep or the laser line, a "
              "cylinder (measured up to its symmetry) and "
              "scenes that must be refused, each at --poses platform angles and seeds (sweep at "
              "--speed, default 100 mm/s); registered share, errors against truth and wrong "
              "poses (> 1 mm or 0.5 deg off yet registered: exit 1 if any)");
  p->add_flag("--coverage", pose->coverage,
              "instead: the covariance bench: the prism, the box and the bracket alone on the "
              "platform, each at --angles platform angles and --seeds seeds; every pose's stated "
              "covariance (docs/conventions.md, \"Pose covariance\") against the truth: per axis "
              "the share of scans with the true pose within 2 sigma (the bar: 90-98 %)");
  p->add_option("--angles", pose->angles, "with --coverage: platform angles per part")
      ->check(CLI::Range(1, 360))
      ->capture_default_str();
  p->add_option("--seeds", pose->seeds, "with --coverage: seeds per angle")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  p->add_option("--poses", pose->poses, "with --scenes: poses (angles and seeds) per scene kind")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  p->add_option("--scene", pose->scene_names,
                "with --scenes: only these kinds (repeatable): platform, belt-start-on-part, belt-box, "
                "pallet-edge, clamps, neighbour, cut-by-sweep, line-end, clutter-only, sliver, "
                "cylinder");
  p->callback([pose]() { runPose(*pose); });

  auto paper = std::make_shared<PaperCliOptions>();
  CLI::App* q = cmd->add_subcommand(
      "paper",
      "The paper's whole study on the twin: simulate the 16-image calibration dataset and "
      "calibrate it (closed form and joint refinement), simulate and run the accuracy "
      "verification (Table II), the pose experiment (Tables III-IV), then print one table of the "
      "paper's figures, lscan's and the twin's truth. Writes into --out: calib.yaml, "
      "calibration/ and verification/ (datasets with truth.yaml), clouds/position_NN.ply, PNG "
      "plots, index.html and results.json. `make demo` runs it.\n"
      "Example: lscan experiment paper --out build/demo");
  q->add_option("--out,-o", paper->out, "report directory (must be empty unless --force)")
      ->required();
  q->add_option("--model", paper->model, "the prism's CAD model (STL/PLY/OBJ, mm)")
      ->capture_default_str();
  q->add_option("--seed", paper->seed, "random seed of the twin")->capture_default_str();
  q->add_flag("--quick", paper->quick, "3 pose trials at a faster sweep instead of 10");
  q->add_flag("--force", paper->force, "write into a non-empty --out (files are overwritten)");
  q->add_flag("--json", paper->json, "print every figure as one JSON object (text to stderr)");
  q->add_flag("-q,--quiet", paper->quiet, "no progress output");
  q->callback([paper]() { runPaper(*paper); });
}

}  // namespace lscan::apps
