// `lscan simulate calibration|verification|scan|model`: writes datasets of the digital twin (sim/,
// docs/twin.md) in the documented formats, with truth.yaml beside them.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>

#include "apps/cli_common.hpp"
#include "calib/input_error.hpp"
#include "sim/dataset_generator.hpp"
#include "sim/part_models.hpp"
#include "sim/prism_model.hpp"
#include "sim/scan_scene.hpp"
#include "sim/scan_generator.hpp"
#include "sim/scenario.hpp"
#include "sim/stl_io.hpp"

namespace lscan::apps {
namespace {

struct SimulateOptions {
  std::string out;
  std::string scenario;
  std::uint64_t seed = 1;
  bool noise_free = false;
  bool force = false;
  bool quiet = false;
};

void addCommonOptions(CLI::App* cmd, SimulateOptions& o) {
  cmd->add_option("--out", o.out, "output directory (created; must be empty unless --force)")
      ->required();
  cmd->add_option("--scenario", o.scenario,
                  "scenario YAML (default: the built-in paper rig, = config/scenario-paper.yaml)");
  cmd->add_option("--seed", o.seed, "random seed; the output depends only on it and the scenario")
      ->capture_default_str();
  cmd->add_flag("--noise-free", o.noise_free,
                "no sensor noise, speckle or robot pose error (imaging.noise_free)");
  cmd->add_flag("--force", o.force, "write into a non-empty directory, overwriting its files");
  cmd->add_flag("-q,--quiet", o.quiet, "no progress bar");
}

void checkOutputDirectory(const std::filesystem::path& dir, bool force) {
  std::error_code ec;
  if (!std::filesystem::exists(dir, ec)) return;
  if (!std::filesystem::is_directory(dir, ec)) {
    throw InputError(dir.string(), 0, "--out", "exists and is not a directory");
  }
  if (!force && !std::filesystem::is_empty(dir, ec)) {
    throw InputError(dir.string(), 0, "--out",
                     "directory is not empty (use --force to overwrite its files)");
  }
}

using Generator = sim::GenerateSummary (*)(const sim::Scenario&, const sim::GenerateOptions&);

void run(const SimulateOptions& o, const char* kind, Generator generate,
         std::optional<calib::LaserColour> single_image_colour = std::nullopt,
         calib::Mount mount = calib::Mount::kEyeInHand) {
  sim::Scenario scenario =
      o.scenario.empty() ? sim::defaultScenario() : sim::readScenario(o.scenario);
  if (o.noise_free) scenario.imaging.noise_free = true;
  const std::filesystem::path dir(o.out);
  checkOutputDirectory(dir, o.force);

  std::unique_ptr<ProgressBar> sized;
  sim::GenerateOptions g;
  g.directory = dir;
  g.seed = o.seed;
  g.single_image_colour = single_image_colour;
  g.mount = mount;
  g.progress = [&](long done, long total) {
    if (!sized)
      sized = std::make_unique<ProgressBar>(std::string("simulate ") + kind, total, o.quiet);
    sized->update(done);
  };
  const auto t0 = std::chrono::steady_clock::now();
  const sim::GenerateSummary s = generate(scenario, g);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (sized) sized->finish();
  if (!s.valid) {
    throw InputError(o.scenario.empty() ? "<built-in scenario>" : o.scenario, 0, "", s.reason);
  }
  char line[512];
  std::snprintf(
      line, sizeof(line),
      "simulate %s: %d views, %d images in %s (seed %llu, %s%s), median render %.1f ms "
      "an image, %.1f s in all",
      kind, s.views, s.images, dir.string().c_str(), static_cast<unsigned long long>(o.seed),
      mount == calib::Mount::kEyeToHand ? "eye_to_hand, " : "",
      scenario.imaging.noise_free ? "noise-free" : "with noise", s.median_render_ms, seconds);
  std::cout << line << "\n";
}

struct ScanCliOptions {
  SimulateOptions common;
  double angle_deg = 0.0;
  double speed_mm_s = 0.0;
  CLI::Option* angle = nullptr;  ///< given: overrides scan.platform_angle_deg
  CLI::Option* speed = nullptr;  ///< given: overrides scan.sweep_speed_mm_s
  bool png = false;
  sim::ScanScene scene;
  std::string part = "prism";
  std::string support = "platform";
  bool no_part = false;
  std::string sweep = "straight";
  double clock_offset_ms = 0.0;
  CLI::Option* clock_offset = nullptr;  ///< given: robot.csv on a clock offset the recording hides
};

void runScan(const ScanCliOptions& o) {
  sim::Scenario scenario = o.common.scenario.empty() ? sim::defaultScenario()
                                                     : sim::readScenario(o.common.scenario);
  if (o.common.noise_free) scenario.imaging.noise_free = true;
  sim::ScanSpec spec = scenario.scan;
  sim::ScanScene scene = o.scene;
  const std::optional<sim::PartKind> part = sim::parsePartKind(o.part);
  if (!part) {
    throw InputError("<command line>", 0, "--part",
                     "unknown part '" + o.part + "' (prism, box, bracket or cylinder)");
  }
  scene.part = *part;
  scene.part_present = !o.no_part;
  if (!sim::parseSupportKind(o.support, scene.support)) {
    throw InputError("<command line>", 0, "--support",
                     "unknown support '" + o.support + "' (platform, belt or pallet-edge)");
  }
  try {
    sim::validateScene(scene);
  } catch (const std::invalid_argument& e) {
    throw InputError("<command line>", 0, "", e.what());
  }
  if (o.angle->count() > 0) spec.platform_angle_deg = o.angle_deg;
  if (o.speed->count() > 0) spec.sweep_speed_mm_s = o.speed_mm_s;
  sim::SweepKind sweep = sim::SweepKind::kStraight;
  if (!sim::parseSweepKind(o.sweep, sweep)) {
    throw InputError("<command line>", 0, "--sweep",
                     "unknown sweep '" + o.sweep + "' (straight, back_and_forth or ramp)");
  }
  const bool offset_hidden = o.clock_offset->count() > 0;
  if (offset_hidden) {
    if (!std::isfinite(o.clock_offset_ms) || std::abs(o.clock_offset_ms) > 1000.0) {
      throw InputError("<command line>", 0, "--clock-offset-ms",
                       "must be a number of milliseconds within +-1000");
    }
    spec.robot_clock_offset_ns = std::llround(o.clock_offset_ms * 1e6);
  }
  const std::filesystem::path dir(o.common.out);
  checkOutputDirectory(dir, o.common.force);
  std::unique_ptr<ProgressBar> bar;
  sim::ScanOptions g;
  g.directory = dir;
  g.seed = o.common.seed;
  g.png = o.png;
  g.scene = scene;
  g.sweep = sweep;
  g.offset_known = !offset_hidden;
  g.progress = [&](long done, long total) {
    if (!bar) bar = std::make_unique<ProgressBar>("simulate scan", total, o.common.quiet);
    bar->update(done);
  };
  const auto t0 = std::chrono::steady_clock::now();
  const sim::ScanSummary s = sim::generateScanRecording(scenario, spec, g);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (bar) bar->finish();
  if (!s.valid) {
    throw InputError(o.common.scenario.empty() ? "<built-in scenario>" : o.common.scenario, 0, "",
                     s.reason);
  }
  char line[512];
  std::snprintf(line, sizeof(line),
                "simulate scan: %d frames, %d robot samples in %s (seed %llu, %s, %s%s on the %s, "
                "platform %.1f deg, %.1f mm/s, %s sweep, clock offset %.3f ms%s), median render "
                "%.1f ms a frame, %.1f s in all",
                s.frames, s.robot_samples, dir.string().c_str(),
                static_cast<unsigned long long>(o.common.seed),
                scenario.imaging.noise_free ? "noise-free" : "with noise",
                scene.part_present ? sim::partKindName(scene.part) : "no part",
                scene.clamps > 0 || scene.neighbour ? " with clutter" : "",
                sim::supportKindName(scene.support), spec.platform_angle_deg,
                spec.sweep_speed_mm_s, sim::sweepKindName(sweep),
                static_cast<double>(spec.robot_clock_offset_ns) * 1e-6,
                offset_hidden ? ", sequence.yaml says 0" : "", s.median_render_ms, seconds);
  std::cout << line << "\n";
}

void runModel(const std::string& out, const std::string& kind, bool force) {
  const std::filesystem::path path(out);
  const std::optional<sim::PartKind> part = sim::parsePartKind(kind);
  if (!part) {
    throw InputError("<command line>", 0, "--kind",
                     "unknown part '" + kind + "' (prism, box, bracket or cylinder)");
  }
  std::error_code ec;
  if (!force && std::filesystem::exists(path, ec)) {
    throw InputError(path.string(), 0, "--out", "exists (use --force to overwrite it)");
  }
  const sim::Mesh mesh = sim::partMesh(*part);
  sim::writeBinaryStl(path, mesh);
  char line[512];
  std::snprintf(line, sizeof(line), "simulate model: %zu faces, %.0f mm^2 in %s", mesh.faces.size(),
                sim::meshArea(mesh), path.string().c_str());
  std::cout << line << "\n";
}

}  // namespace

void addSimulateCellCommand(CLI::App* simulate);  // `simulate cell` (apps/cmd_simulate_cell.cpp)

void registerSimulateCommand(CLI::App& app) {
  CLI::App* sim = app.add_subcommand(
      "simulate", "Write datasets of the digital twin of the paper's rig (docs/twin.md)");
  sim->require_subcommand(1);

  auto cal = std::make_shared<SimulateOptions>();
  auto cal_colour = std::make_shared<std::string>();
  auto cal_mount = std::make_shared<std::string>("eye_in_hand");
  CLI::App* c = sim->add_subcommand(
      "calibration",
      "The paper's calibration procedure (III-E): 4 target placements at pose I, then 6 robot "
      "poses with a board and a laser image each; 16 images, truth.yaml. With --mount "
      "eye_to_hand the sensor is fixed above the platform and the robot presents the board, "
      "held on a plate at its flange, in the same 10 camera-to-board poses (10 robot poses, "
      "dataset.yaml mount: eye_to_hand; truth.yaml with T_base_cam and T_end_board)");
  addCommonOptions(c, *cal);
  c->add_option("--laser-colour", *cal_colour,
                "write each laser view as one colour photo (laser on, board lit; captures.csv "
                "laser_image = board_image) with a red, green or blue line, instead of a laser "
                "and a clear image")
      ->check(CLI::IsMember({"red", "green", "blue"}));
  c->add_option("--mount", *cal_mount,
                "eye_in_hand (the camera on the flange, the board on the platform) or eye_to_hand "
                "(the camera fixed above the platform, the board on the flange)")
      ->check(CLI::IsMember({"eye_in_hand", "eye_to_hand"}))
      ->capture_default_str();
  c->callback([cal, cal_colour, cal_mount]() {
    std::optional<calib::LaserColour> colour;
    if (*cal_colour == "red") colour = calib::LaserColour::kRed;
    if (*cal_colour == "green") colour = calib::LaserColour::kGreen;
    if (*cal_colour == "blue") colour = calib::LaserColour::kBlue;
    const calib::Mount mount =
        *cal_mount == "eye_to_hand" ? calib::Mount::kEyeToHand : calib::Mount::kEyeInHand;
    run(*cal, "calibration", &sim::generateCalibrationDataset, colour, mount);
  });

  auto ver = std::make_shared<SimulateOptions>();
  CLI::App* v = sim->add_subcommand(
      "verification",
      "The verification experiment (IV-C): board fixed, 4 robot poses 20 mm apart, the stripe "
      "crossing the grid lines; truth.yaml");
  addCommonOptions(v, *ver);
  v->callback([ver]() { run(*ver, "verification", &sim::generateVerificationDataset); });

  auto scan = std::make_shared<ScanCliOptions>();
  CLI::App* sc = sim->add_subcommand(
      "scan",
      "A scan recording (IV-D): the robot sweeps the sensor over a part (default: the prism "
      "target) on a support (default: the whole rotary platform); 93 fps frames, 125 Hz robot "
      "poses, truth.yaml. The scene options (docs/twin.md, \"Scan scenes\") put the part on a "
      "belt or a pallet edge, clamps and a neighbour beside it, start and end the sweep on it "
      "or shorten the laser line.\n"
      "Example: lscan simulate scan --out /tmp/s --part box --support belt --clamps 1 "
      "--sweep-start-mm -10 --sweep-length-mm 70");
  addCommonOptions(sc, scan->common);
  scan->angle = sc->add_option("--angle", scan->angle_deg,
                               "platform rotation, degrees (default: scan.platform_angle_deg, 30)");
  scan->speed = sc->add_option("--speed", scan->speed_mm_s,
                               "sweep speed, mm/s (default: scan.sweep_speed_mm_s, 50)")
                    ->check(CLI::PositiveNumber);
  sc->add_flag("--png", scan->png, "frames/NNNNNN.png instead of frames.raw");
  sim::ScanScene& scene = scan->scene;
  sc->add_option("--part", scan->part, "the part: prism, box, bracket or cylinder")
      ->capture_default_str();
  sc->add_flag("--no-part", scan->no_part, "leave the part out (only the clutter and the support)");
  sc->add_option("--part-offset-mm", scene.part_offset_x_mm,
                 "the part's shift across the sweep (base x) from the platform's centre");
  sc->add_option("--support", scan->support,
                 "what the part stands on: platform (the whole square), belt (a strip along the "
                 "sweep, --belt-width-mm wide) or pallet-edge (ends --pallet-edge-mm past the "
                 "part's centre along +x)")
      ->capture_default_str();
  sc->add_option("--belt-width-mm", scene.belt_width_mm, "width of the belt across the sweep")
      ->capture_default_str();
  sc->add_option("--pallet-edge-mm", scene.pallet_edge_mm,
                 "where the pallet ends past the part's centre (+x)")
      ->capture_default_str();
  sc->add_option("--sweep-start-mm", scene.sweep_start_mm,
                 "where the stripe starts (on the support's plane) along the sweep from the "
                 "part's centre; with --sweep-length-mm (default: 15 mm before the part)");
  sc->add_option("--sweep-length-mm", scene.sweep_length_mm,
                 "how far the stripe travels (default: to 15 mm after the part)");
  sc->add_option("--clamps", scene.clamps,
                 "fixture blocks touching the part (1: on its +x side, 2: both sides)")
      ->check(CLI::Range(0, 2));
  sc->add_flag("--neighbour", scene.neighbour,
               "another part beside this one (+x): the cylinder, or the box next to a cylinder");
  sc->add_option("--neighbour-gap-mm", scene.neighbour_gap_mm,
                 "gap between the parts' bounding circles")
      ->capture_default_str();
  sc->add_option("--line-length-mm", scene.line_length_mm,
                 "length of the laser line across the sweep (0: the whole view)")
      ->capture_default_str();
  sc->add_option("--sweep", scan->sweep,
                 "how the sensor travels: straight (once, constant speed), back_and_forth "
                 "(forward, a turn at 500 mm/s^2, back over the same line: for `lscan timing`) or "
                 "ramp (once, the speed rising from 0.5 to 1.5 x --speed)")
      ->check(CLI::IsMember({"straight", "back_and_forth", "ramp"}))
      ->capture_default_str();
  scan->clock_offset = sc->add_option(
      "--clock-offset-ms", scan->clock_offset_ms,
      "true robot-camera clock offset (camera clock = robot clock + this): robot.csv's stamps "
      "follow it but sequence.yaml says robot_clock_offset_ns: 0, so a reader is wrong by "
      "exactly this (truth.yaml keeps it). Default: scan.robot_clock_offset_ns (3.2 ms), "
      "recorded in sequence.yaml");
  sc->callback([scan]() { runScan(*scan); });

  auto model = std::make_shared<SimulateOptions>();
  auto kind = std::make_shared<std::string>("prism");
  CLI::App* m = sim->add_subcommand(
      "model",
      "Write a part's CAD model (binary STL, mm): the prism target (models/prism.stl), a box with "
      "a step and a boss, an L bracket with holes or a cylinder (symmetric); docs/twin.md");
  m->add_option("--out", model->out, "the STL file to write")->required();
  m->add_option("--kind", *kind, "prism, box, bracket or cylinder")->capture_default_str();
  m->add_flag("--force", model->force, "overwrite an existing file");
  m->callback([model, kind]() { runModel(model->out, *kind, model->force); });
  addSimulateCellCommand(sim);
}

}  // namespace lscan::apps
