// `lscan pose INPUT --model MODEL`: the pose of the CAD model in a scanned cloud (paper IV-D),
// from no initial guess; `lscan pose --relative A B ...`: the transforms between consecutive
// measured poses and, with twin truth, their errors as in the paper's Tables III-IV.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "apps/cli_common.hpp"
#include "apps/cloud_input.hpp"
#include "apps/config/pipeline_config.hpp"
#include "apps/config/registration_config.hpp"
#include "apps/pose_file.hpp"
#include "apps/pose_measurement.hpp"
#include "apps/pose_uncertainty.hpp"
#include "apps/scan_to_cloud.hpp"
#include "calib/input_error.hpp"
#include "calib/pose.hpp"
#include "calib/robot_pose_format.hpp"
#include "calib/scan_recording.hpp"
#include "calib/sensor_model_io.hpp"
#include "pipeline/pose_interpolation.hpp"
#include "registration/mesh_io.hpp"
#include "registration/relative_pose.hpp"

namespace lscan::apps {
namespace {

namespace fs = std::filesystem;

/// Exit code of a measurement that did not register (1: bad input, 2: usage).
constexpr int kExitNotRegistered = 3;

struct PoseOptions {
  std::vector<std::string> inputs;
  std::string model;
  std::string model_unit = "mm";
  std::string calib;
  std::string config;
  std::string pipeline_config;
  std::string truth;
  std::string out;
  std::vector<double> guess;
  bool relative = false;
  bool no_support_crop = false;
  bool json = false;
  bool quiet = false;
};

double msFrom(std::int64_t ns) { return static_cast<double>(ns) * 1e-6; }

std::int64_t nsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t)
      .count();
}

std::string jsonVector(const Eigen::Vector3d& v, int precision = 9) {
  return "[" + formatSignificant(v.x(), precision) + ", " + formatSignificant(v.y(), precision) +
         ", " + formatSignificant(v.z(), precision) + "]";
}

std::string jsonMatrix(const Eigen::Matrix4d& M) {
  std::string s = "[";
  for (int r = 0; r < 4; ++r) {
    s += r ? ", [" : "[";
    for (int c = 0; c < 4; ++c) s += (c ? ", " : "") + formatSignificant(M(r, c), 12);
    s += "]";
  }
  return s + "]";
}

/// Z-Y-X Euler angles (rx, ry, rz) in degrees.
Eigen::Vector3d eulerDeg(const Eigen::Matrix3d& R) {
  return eulerZyxFromRotation(R) * radToDeg(1.0);
}

/// The pose in every form the command prints, as text lines.
void printPoseText(std::ostream& os, const std::string& name, const Eigen::Isometry3d& T) {
  const Eigen::Vector3d rotvec = rotationVector(T.linear());
  const double angle = rotvec.norm();
  const Eigen::Vector3d axis =
      angle > 0 ? Eigen::Vector3d(rotvec / angle) : Eigen::Vector3d::UnitZ();
  os << name << " (4x4, mm):\n" << std::fixed;
  for (int r = 0; r < 4; ++r) {
    os << "  ";
    for (int c = 0; c < 4; ++c) os << std::setw(12) << std::setprecision(c < 3 ? 8 : 4) << T(r, c);
    os << "\n";
  }
  os << std::defaultfloat;
  const Eigen::Vector3d e = eulerDeg(T.linear());
  os << "translation_mm: " << formatSignificant(T.translation().x(), 8) << " "
     << formatSignificant(T.translation().y(), 8) << " "
     << formatSignificant(T.translation().z(), 8) << "\n";
  os << "euler_zyx_deg (rx ry rz, R = Rz(rz) Ry(ry) Rx(rx)): " << formatSignificant(e.x(), 8) << " "
     << formatSignificant(e.y(), 8) << " " << formatSignificant(e.z(), 8) << "\n";
  os << "axis_angle: axis " << formatSignificant(axis.x(), 6) << " "
     << formatSignificant(axis.y(), 6) << " " << formatSignificant(axis.z(), 6) << ", angle "
     << formatSignificant(radToDeg(angle), 8) << " deg (rotation vector "
     << formatSignificant(rotvec.x(), 8) << " " << formatSignificant(rotvec.y(), 8) << " "
     << formatSignificant(rotvec.z(), 8) << " rad)\n";
}

std::string jsonPose(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d rotvec = rotationVector(T.linear());
  return "{\"matrix\": " + jsonMatrix(T.matrix()) +
         ", \"translation_mm\": " + jsonVector(T.translation()) +
         ", \"euler_zyx_deg\": " + jsonVector(eulerDeg(T.linear())) +
         ", \"rotation_vector_rad\": " + jsonVector(rotvec) +
         ", \"angle_deg\": " + formatSignificant(radToDeg(rotvec.norm()), 10) + "}";
}

bool isPoseFile(const std::string& input) {
  const std::string ext = fs::path(input).extension().string();
  return (ext == ".yaml" || ext == ".yml") && !fs::is_directory(input);
}

/// One input measured (or read from a pose.yaml).
struct Measured {
  std::string input;
  std::optional<PoseMeasurement> measurement;  ///< empty for a pose.yaml
  Eigen::Isometry3d T_base_object = Eigen::Isometry3d::Identity();
  bool registered = false;
  std::string reason;
  std::optional<Eigen::Isometry3d> truth;
  std::string truth_file;
  std::size_t points_in_file = 0;
  std::int64_t load_ns = 0;
  std::optional<registration::PoseCovariance> covariance;  ///< when registered
};

/// The model, prepared on first use (pose.yaml inputs need none).
class ModelCache {
 public:
  /// Reads the registration configuration now, so that a bad one fails before any work.
  explicit ModelCache(const PoseOptions& o)
      : options_(o),
        config_(o.config.empty() ? RegistrationConfig{} : readRegistrationConfig(o.config)) {}
  const PoseMeasurer& get() {
    if (measurer_) return *measurer_;
    if (options_.model.empty()) {
      throw CLI::ValidationError("--model", "measuring a cloud or recording needs --model FILE");
    }
    registration::MeshLoadOptions load;
    load.file_unit = options_.model_unit == "m" ? registration::LengthUnit::kMetre
                                                : registration::LengthUnit::kMillimetre;
    const registration::TriangleMesh mesh = registration::loadMesh(options_.model, load);
    PoseMeasurementOptions m;
    m.sampling = config_.sampling;
    m.model = config_.model;
    m.global = config_.global_alignment;
    m.global.icp = config_.icp;
    m.support = config_.support;
    m.symmetry = config_.symmetry;
    if (options_.no_support_crop) m.support.enabled = false;
    measurement_options_ = m;
    measurer_ = std::make_unique<PoseMeasurer>(mesh, options_.model, m);
    return *measurer_;
  }
  const PoseMeasurementOptions& measurementOptions() const { return measurement_options_; }
  const RegistrationConfig& config() const { return config_; }
  std::int64_t preparation_ns() const { return measurer_ ? measurer_->preparation_ns() : 0; }

 private:
  const PoseOptions& options_;
  RegistrationConfig config_;
  PoseMeasurementOptions measurement_options_;
  std::unique_ptr<PoseMeasurer> measurer_;
};

std::optional<Eigen::Isometry3d> guessFrom(const PoseOptions& o) {
  if (o.guess.empty()) return std::nullopt;
  const PoseParseResult parsed =
      poseFromFields(o.guess, PoseFormat::kEulerZyxDeg, LengthUnit::kMillimetre);
  if (!parsed.pose) throw CLI::ValidationError("--guess", parsed.error.reason);
  return parsed.pose;
}

Measured measureInput(const std::string& input, const PoseOptions& o, ModelCache& models,
                      bool with_explicit_truth) {
  Measured m;
  m.input = input;
  if (isPoseFile(input)) {
    const PoseRecord record = readPoseFile(input);
    m.T_base_object = record.T_base_object;
    m.registered = true;
    m.truth = record.truth_T_base_object;
    m.truth_file = record.truth_file;
    return m;
  }
  // Validate every file before the expensive model preparation.
  const auto load_start = std::chrono::steady_clock::now();
  std::vector<Eigen::Vector3d> points;
  std::optional<Eigen::Vector3d> viewpoint;
  // For the covariance: each point's frame and line, each frame's flange pose and time.
  std::vector<std::uint32_t> frames;
  std::vector<std::uint16_t> lines;
  std::vector<Eigen::Isometry3d> T_base_end;
  std::vector<std::int64_t> frame_t_ns;
  std::optional<calib::LoadedSensorModel> sensor_model;
  if (fs::is_directory(input)) {
    if (o.calib.empty()) {
      throw InputError(input, 0, "--calib",
                       "a scan recording needs the sensor model (--calib calib.yaml)");
    }
    const calib::LoadedSensorModel sensor = calib::readSensorModel(o.calib);
    const calib::ScanRecording recording = calib::readScanRecording(input);
    const PipelineConfig pipeline_config =
        o.pipeline_config.empty() ? PipelineConfig{} : readPipelineConfig(o.pipeline_config);
    ScanToCloudOptions scan;
    scan.pipeline = pipeline_config.frame;
    scan.cloud_filter = pipeline_config.cloud_filter;
    // No outlier removal here: the statistical filter deletes the sparse points of walls seen at
    // grazing angles, the only ones holding the horizontal position (on the CLI test's recording
    // it kept 39 of 205 such points, all on one face: 0.47 mm off truth, 0.06 mm without it).
    // ICP's robust kernel and the support-plane crop deal with outliers.
    scan.cloud_filter.outlier = pipeline::OutlierFilter::kNone;
    scan.show_progress = !(o.quiet || o.json);
    ScanToCloudResult scanned = scanToCloud(sensor, o.calib, recording, scan);
    m.points_in_file = scanned.cloud.size();
    points = std::move(scanned.cloud.points_base_mm);
    frames = std::move(scanned.cloud.frame);
    lines = std::move(scanned.cloud.line);
    viewpoint = scanned.mean_camera_base_mm;
    frame_t_ns = recording.frame_t_ns;
    const pipeline::RobotTrajectory trajectory(recording.robot,
                                               recording.info.robot_clock_offset_ns, scan.pipeline.pose);
    T_base_end.assign(frame_t_ns.size(), Eigen::Isometry3d::Identity());
    for (std::size_t f = 0; f < frame_t_ns.size(); ++f) {
      const pipeline::InterpolatedPose pose = trajectory.at(frame_t_ns[f]);
      if (pose.status == pipeline::PoseQueryStatus::kOk) T_base_end[f] = pose.T_base_end;
    }
    sensor_model = sensor;
    const fs::path truth = fs::path(input) / "truth.yaml";
    if (!with_explicit_truth && fs::is_regular_file(truth)) {
      m.truth = readTruthObjectPose(truth);
      m.truth_file = truth.string();
    }
    if (points.empty()) {
      throw InputError(input, 0, "", "the frame pipeline produced no points (see lscan scan)");
    }
  } else {
    CloudInput cloud = readCloudInput(input);
    m.points_in_file = cloud.points_in_file;
    points = std::move(cloud.points_mm);
  }
  if (with_explicit_truth) {
    m.truth = readTruthObjectPose(o.truth);
    m.truth_file = o.truth;
  }
  m.load_ns = nsSince(load_start);
  const PoseMeasurer& measurer = models.get();
  m.measurement = measurer.measure(points, viewpoint, guessFrom(o));
  m.registered = m.measurement->registered;
  m.reason = m.measurement->reason;
  m.T_base_object = m.measurement->T_base_object;
  if (m.registered) {
    PoseUncertaintyInput u;
    u.points_base_mm = points;
    u.frame = frames;
    u.line = lines;
    u.T_base_end_by_frame = T_base_end;
    u.frame_t_ns = frame_t_ns;
    u.viewpoint_base_mm = viewpoint.value_or(defaultViewpointBaseMm(points));
    if (sensor_model) {
      u.sensor = &sensor_model->model;
      u.sigmas = sensor_model->info.sigmas;
    }
    u.robot = models.config().robot_noise;
    m.covariance = measurementCovariance(measurer, models.measurementOptions(), *m.measurement, u);
    if (frames.empty() && m.covariance->valid) {
      m.covariance->warnings.push_back(
          "a cloud file carries no frame and line per point: its points are taken as independent "
          "and the calibration's uncertainty is left out (measure the recording for both)");
    }
  }
  return m;
}

void writeOut(const PoseOptions& o, const Measured& m) {
  const PoseMeasurement& pm = *m.measurement;
  PoseRecord record;
  record.input = m.input;
  record.model = o.model;
  record.T_base_object = m.T_base_object;
  record.fitness = pm.icp.fitness;
  record.inlier_rmse_mm = pm.icp.inlier_rmse_mm;
  record.inlier_count = pm.icp.inlier_count;
  record.points = static_cast<long>(pm.points_used);
  record.iterations = pm.icp.iterations;
  record.condition_ratio = pm.icp.condition_ratio;
  record.information = pm.icp.information;
  if (m.covariance && m.covariance->valid) {
    record.covariance = m.covariance->covariance;
    record.covariance_warnings = m.covariance->warnings;
  }
  record.truth_T_base_object = m.truth;
  record.truth_file = m.truth_file;
  writePoseFile(o.out, record);
}

void runSingle(const PoseOptions& o) {
  if (o.inputs.size() != 1) {
    throw CLI::ValidationError("INPUT", "exactly one input without --relative (got " +
                                            std::to_string(o.inputs.size()) + ")");
  }
  if (isPoseFile(o.inputs[0])) {
    throw CLI::ValidationError("INPUT", "a pose.yaml is read only with --relative");
  }
  if (!o.out.empty()) {
    const fs::path dir = fs::path(o.out).parent_path();
    if (!dir.empty() && !fs::is_directory(dir)) {
      throw InputError(o.out, 0, "--out", "the output's directory does not exist");
    }
  }
  ModelCache models(o);
  const Measured m = measureInput(o.inputs[0], o, models, !o.truth.empty());
  const PoseMeasurement& pm = *m.measurement;
  const registration::IcpResult& icp = pm.icp;
  std::optional<PoseDifference> truth_error;
  if (m.registered && m.truth) truth_error = poseDifference(m.T_base_object, *m.truth);

  if (o.json) {
    std::ostringstream j;
    j << "{\"input\": \"" << jsonEscape(m.input) << "\", \"model\": \"" << jsonEscape(o.model)
      << "\", \"registered\": " << (m.registered ? "true" : "false");
    if (!m.registered) j << ", \"reason\": \"" << jsonEscape(m.reason) << "\"";
    if (m.registered) j << ", \"T_base_object\": " << jsonPose(m.T_base_object);
    if (m.registered && m.covariance && m.covariance->valid)
      j << ", " << covarianceJsonMembers(*m.covariance);
    j << ", \"symmetry\": \"" << pm.symmetry.name() << "\", \"symmetry_order\": "
      << pm.symmetry.order();
    if (m.registered && pm.symmetry.axial) {
      j << ", \"free_axis_base\": " << jsonVector(pm.free_axis_base)
        << ", \"free_axis_point_base_mm\": " << jsonVector(pm.free_point_base_mm);
    }
    j << ", \"fitness\": " << formatSignificant(icp.fitness, 8)
      << ", \"inlier_rmse_mm\": " << formatSignificant(icp.inlier_rmse_mm, 8)
      << ", \"inlier_count\": " << icp.inlier_count
      << ", \"region_count\": " << icp.region_count
      << ", \"coverage\": " << formatSignificant(pm.coverage.share(), 6)
      << ", \"iterations\": " << icp.iterations
      << ", \"converged\": " << (icp.converged ? "true" : "false")
      << ", \"condition_ratio\": " << formatSignificant(icp.condition_ratio, 6)
      << ", \"global\": " << (pm.global ? "true" : "false")
      << ", \"hypotheses_scored\": " << pm.hypotheses_scored
      << ", \"runner_up_fitness\": " << formatSignificant(pm.runner_up_fitness, 6)
      << ", \"points_in_file\": " << m.points_in_file << ", \"points_used\": " << pm.points_used
      << ", \"support_plane_removed\": " << pm.support.removed;
    j << ", \"time_ms\": {\"load\": " << formatSignificant(msFrom(m.load_ns), 6)
      << ", \"model\": " << formatSignificant(msFrom(models.preparation_ns()), 6)
      << ", \"crop\": " << formatSignificant(msFrom(pm.crop_ns), 6)
      << ", \"global\": " << formatSignificant(msFrom(pm.global_ns), 6)
      << ", \"icp\": " << formatSignificant(msFrom(pm.icp_ns), 6) << "}";
    if (m.truth) {
      j << ", \"truth_file\": \"" << jsonEscape(m.truth_file) << "\"";
      if (truth_error) {
        j << ", \"truth_translation_error_mm\": "
          << formatSignificant(truth_error->translation_mm, 8) << ", \"truth_rotation_error_deg\": "
          << formatSignificant(radToDeg(truth_error->rotation_rad), 8);
      }
    }
    if (m.registered && !o.out.empty()) j << ", \"output\": \"" << jsonEscape(o.out) << "\"";
    j << "}";
    std::cout << j.str() << "\n";
  } else {
    std::ostream& os = std::cout;
    os << "input: " << m.input << "\n";
    os << "points: " << m.points_in_file << " in the input, " << pm.points_used << " registered";
    if (pm.support.found) {
      os << " (support plane removed: " << pm.support.removed << " points)";
    } else if (!pm.support.note.empty()) {
      os << " (no support plane removed: " << pm.support.note << ")";
    }
    os << "\n";
    if (m.registered) {
      printPoseText(os, "T_base_object", m.T_base_object);
      if (m.covariance && m.covariance->valid) {
        const Eigen::Matrix<double, 6, 1> s = edgeSigmas(*m.covariance);
        os << "1-sigma (base frame; docs/conventions.md, \"Pose covariance\"): tx ty tz "
           << formatSignificant(s(0), 3) << " " << formatSignificant(s(1), 3) << " "
           << formatSignificant(s(2), 3) << " mm, rx ry rz " << formatSignificant(s(3), 3) << " "
           << formatSignificant(s(4), 3) << " " << formatSignificant(s(5), 3) << " deg ("
           << formatSignificant(m.covariance->effective_points, 4) << " effective of "
           << m.covariance->points << " points"
           << (m.covariance->calibration_included ? ", with the calibration's sigmas" : "")
           << ")\n";
        for (const std::string& w : m.covariance->warnings) os << "warning: " << w << "\n";
      }
      if (pm.symmetry.axial) {
        os << "symmetry: " << pm.symmetry.name()
           << ": the pose is fixed up to a rotation about the free axis (base frame) "
           << formatSignificant(pm.free_axis_base.x(), 6) << " "
           << formatSignificant(pm.free_axis_base.y(), 6) << " "
           << formatSignificant(pm.free_axis_base.z(), 6) << " through "
           << formatSignificant(pm.free_point_base_mm.x(), 8) << " "
           << formatSignificant(pm.free_point_base_mm.y(), 8) << " "
           << formatSignificant(pm.free_point_base_mm.z(), 8)
           << " mm; the pose shown is the one whose rotation is nearest the identity\n";
      } else if (!pm.symmetry.none()) {
        os << "symmetry: discrete, " << pm.symmetry.order()
           << " equivalent poses; the one whose rotation is nearest the identity is shown\n";
      }
    } else {
      os << "registered: no (" << m.reason << ")\n";
    }
    os << "fitness: " << formatSignificant(icp.fitness, 6)
       << "  coverage: " << formatSignificant(pm.coverage.share(), 6)
       << "  inlier_rmse_mm: " << formatSignificant(icp.inlier_rmse_mm, 6)
       << "  inliers: " << icp.inlier_count << "  iterations: " << icp.iterations
       << "  condition_ratio: " << formatSignificant(icp.condition_ratio, 3) << "\n";
    if (pm.global) {
      os << "global alignment: " << pm.hypotheses_scored << " pose clusters, "
         << pm.hypotheses_refined << " screened, runner-up fitness "
         << formatSignificant(pm.runner_up_fitness, 3) << "\n";
    }
    os << "time_ms: load " << formatSignificant(msFrom(m.load_ns), 4) << ", model "
       << formatSignificant(msFrom(models.preparation_ns()), 4) << ", crop "
       << formatSignificant(msFrom(pm.crop_ns), 4) << ", global "
       << formatSignificant(msFrom(pm.global_ns), 4) << ", icp "
       << formatSignificant(msFrom(pm.icp_ns), 4) << "\n";
    if (truth_error) {
      os << "against truth (" << m.truth_file << "): translation error "
         << formatSignificant(truth_error->translation_mm, 4) << " mm, rotation error "
         << formatSignificant(radToDeg(truth_error->rotation_rad), 4) << " deg\n";
    }
  }
  if (!m.registered) {
    std::cerr << "lscan pose: not registered: " << m.reason << "\n";
    throw CLI::RuntimeError(kExitNotRegistered);
  }
  if (!o.out.empty()) {
    writeOut(o, m);
    if (!o.json) std::cout << "output: " << o.out << "\n";
  }
}

void runRelative(const PoseOptions& o) {
  if (o.inputs.size() < 2) {
    throw CLI::ValidationError("INPUT", "--relative needs at least two inputs (got " +
                                            std::to_string(o.inputs.size()) + ")");
  }
  if (!o.truth.empty()) {
    throw CLI::ValidationError(
        "--truth", "not with --relative (truth comes from each pose.yaml or recording)");
  }
  if (!o.out.empty()) throw CLI::ValidationError("--out", "not with --relative");
  ModelCache models(o);
  std::vector<Measured> measured;
  for (const std::string& input : o.inputs) {
    measured.push_back(measureInput(input, o, models, false));
    if (!measured.back().registered) {
      std::cerr << "lscan pose: not registered: " << input << ": " << measured.back().reason
                << "\n";
      if (o.json) {
        std::cout << "{\"registered\": false, \"input\": \"" << jsonEscape(input)
                  << "\", \"reason\": \"" << jsonEscape(measured.back().reason) << "\"}\n";
      }
      throw CLI::RuntimeError(kExitNotRegistered);
    }
  }
  std::vector<registration::RelativePoseError> errors;
  std::ostringstream j;
  j << "{\"pairs\": [";
  for (std::size_t k = 0; k + 1 < measured.size(); ++k) {
    const Measured& a = measured[k];
    const Measured& b = measured[k + 1];
    const Eigen::Isometry3d T_a_b = registration::relativePose(a.T_base_object, b.T_base_object);
    std::optional<Eigen::Isometry3d> T_a_b_true;
    std::optional<registration::RelativePoseError> error;
    if (a.truth && b.truth) {
      T_a_b_true = registration::relativePose(*a.truth, *b.truth);
      error = registration::relativePoseError(T_a_b, *T_a_b_true);
      errors.push_back(*error);
    }
    if (o.json) {
      j << (k ? ", " : "") << "{\"a\": \"" << jsonEscape(a.input) << "\", \"b\": \""
        << jsonEscape(b.input) << "\", \"T_a_b\": " << jsonPose(T_a_b);
      if (error) {
        j << ", \"T_a_b_true\": " << jsonPose(*T_a_b_true)
          << ", \"trans_error_mm\": " << jsonVector(error->translation_mm)
          << ", \"trans_error_e_mm\": " << formatSignificant(error->translation_norm_mm, 9)
          << ", \"rot_error_zyx_deg\": " << jsonVector(error->rotation_zyx_rad * radToDeg(1.0));
      }
      j << "}";
    } else {
      std::cout << "pair " << k + 1 << ": " << a.input << " -> " << b.input << "\n";
      printPoseText(std::cout, "T_a_b = T_base_object_a^-1 * T_base_object_b", T_a_b);
      if (error) {
        const Eigen::Vector3d rot = error->rotation_zyx_rad * radToDeg(1.0);
        const Eigen::Vector3d e_true = eulerDeg(T_a_b_true->linear());
        std::cout << "true: translation_mm " << formatSignificant(T_a_b_true->translation().x(), 6)
                  << " " << formatSignificant(T_a_b_true->translation().y(), 6) << " "
                  << formatSignificant(T_a_b_true->translation().z(), 6) << ", euler_zyx_deg "
                  << formatSignificant(e_true.x(), 6) << " " << formatSignificant(e_true.y(), 6)
                  << " " << formatSignificant(e_true.z(), 6) << "\n";
        std::cout << "error: Trans-X " << formatSignificant(error->translation_mm.x(), 4)
                  << " Trans-Y " << formatSignificant(error->translation_mm.y(), 4) << " Trans-Z "
                  << formatSignificant(error->translation_mm.z(), 4) << " Trans-E "
                  << formatSignificant(error->translation_norm_mm, 4) << " mm; Rot-X "
                  << formatSignificant(rot.x(), 4) << " Rot-Y " << formatSignificant(rot.y(), 4)
                  << " Rot-Z " << formatSignificant(rot.z(), 4) << " deg\n";
      } else {
        std::cout << "(no truth for both: errors not computed)\n";
      }
    }
  }
  j << "]";
  const registration::RelativePoseErrorSummary s =
      registration::summarizeRelativePoseErrors(errors);
  if (o.json) {
    if (s.trials > 0) {
      j << ", \"mean_abs_trans_error_mm\": " << jsonVector(s.mean_abs_translation_mm)
        << ", \"mean_trans_error_e_mm\": " << formatSignificant(s.mean_translation_norm_mm, 9)
        << ", \"mean_abs_rot_error_zyx_deg\": "
        << jsonVector(s.mean_abs_rotation_zyx_rad * radToDeg(1.0))
        << ", \"pairs_with_truth\": " << s.trials;
    }
    j << "}";
    std::cout << j.str() << "\n";
  } else if (s.trials > 0) {
    const Eigen::Vector3d rot = s.mean_abs_rotation_zyx_rad * radToDeg(1.0);
    std::cout << "mean absolute errors over " << s.trials << " pair(s) (paper Tables III-IV: "
              << "1.334 0.511 0.925 1.855 mm; 0.639 0.244 0.310 deg):\n"
              << "  Trans-X " << formatSignificant(s.mean_abs_translation_mm.x(), 4) << " Trans-Y "
              << formatSignificant(s.mean_abs_translation_mm.y(), 4) << " Trans-Z "
              << formatSignificant(s.mean_abs_translation_mm.z(), 4) << " Trans-E "
              << formatSignificant(s.mean_translation_norm_mm, 4) << " mm\n"
              << "  Rot-X " << formatSignificant(rot.x(), 4) << " Rot-Y "
              << formatSignificant(rot.y(), 4) << " Rot-Z " << formatSignificant(rot.z(), 4)
              << " deg\n";
  }
}

}  // namespace

void registerPoseCommand(CLI::App& app) {
  auto opts = std::make_shared<PoseOptions>();
  CLI::App* cmd = app.add_subcommand(
      "pose",
      "Measure the pose of a CAD model in a scanned cloud (paper IV-D), from no initial guess.\n"
      "INPUT is a cloud (.pcd / .ply, mm, robot base frame) or a scan recording directory (then\n"
      "the frame pipeline of `lscan scan` runs first with --calib, without its outlier filter:\n"
      "that one removes the sparse points of walls seen at grazing angles, which hold the\n"
      "position; for a cloud from `lscan scan`, use its --config with outlier: none). The\n"
      "support plane the object stands on is removed, the model is found by point-pair-feature\n"
      "voting and refined by\n"
      "point-to-plane ICP (Tukey kernel). Prints T_base_object (maps object coordinates into the\n"
      "base frame) as a 4x4 matrix, its translation (mm), its rotation as Z-Y-X Euler angles in\n"
      "degrees (rx ry rz with R = Rz(rz) * Ry(ry) * Rx(rx): about the fixed x axis by rx, then\n"
      "the fixed y by ry, then the fixed z by rz, or equally z, then the new y, then the new x;\n"
      "the paper's Table IV convention) and as\n"
      "axis-angle, the fitness (share of points within 2 mm of the model), the inlier RMSE\n"
      "(point-to-plane, mm) and the time of each stage. A scan that does not register (too\n"
      "little overlap, ambiguous, another object) exits with code 3 and prints the reason, never\n"
      "a pose.\n"
      "--relative A B [C ...]: A, B, ... are pose.yaml files (from --out) or inputs to measure;\n"
      "prints for each consecutive pair T_a_b = T_base_object_a^-1 * T_base_object_b (where the\n"
      "object frame of b lies in that of a: a turn of the platform by theta about the object's\n"
      "vertical axis gives Rz(theta)). Where both carry twin truth (a recording's truth.yaml, or\n"
      "truth_T_base_object in pose.yaml), the errors as in Tables III-IV: Trans-X/Y/Z = t(T_a_b) "
      "-\n"
      "t(T_a_b true) (mm, frame a), Trans-E its length, Rot-X/Y/Z the Z-Y-X Euler angles of\n"
      "R_true^T * R_measured (deg), and their mean absolute values over all pairs.");
  cmd->add_option("inputs", opts->inputs,
                  "cloud (.pcd/.ply), scan recording directory, or (with --relative) pose.yaml")
      ->required();
  cmd->add_option("--model", opts->model, "CAD model (.stl, .ply, .obj), e.g. models/prism.stl");
  cmd->add_option("--model-unit", opts->model_unit, "unit of the model file's numbers")
      ->check(CLI::IsMember({"mm", "m"}))
      ->capture_default_str();
  cmd->add_option("--calib", opts->calib, "sensor model YAML, for a scan recording input");
  cmd->add_option(
      "--config", opts->config,
      "registration configuration YAML (config/registration.yaml; `lscan config show`)");
  cmd->add_option("--pipeline-config", opts->pipeline_config,
                  "pipeline configuration YAML for a recording input (as `lscan scan --config`)");
  cmd->add_option("--truth", opts->truth,
                  "a twin truth.yaml whose T_base_object is compared with the result (a "
                  "recording's own truth.yaml is used without this)");
  cmd->add_option("--guess", opts->guess,
                  "skip the global alignment; ICP from T_base_object = x y z (mm) rx ry rz "
                  "(Z-Y-X Euler, deg)")
      ->expected(6);
  cmd->add_option("--out", opts->out, "write the registered pose as pose.yaml (atomically)");
  cmd->add_flag("--relative", opts->relative, "transforms between consecutive inputs' poses");
  cmd->add_flag("--keep-support", opts->no_support_crop,
                "do not remove the support plane (the cloud holds the object only)");
  cmd->add_flag("--json", opts->json, "print one JSON object on stdout");
  cmd->add_flag("-q,--quiet", opts->quiet, "no progress bar");
  cmd->callback([opts]() {
    if (opts->relative) {
      runRelative(*opts);
    } else {
      runSingle(*opts);
    }
  });
}

}  // namespace lscan::apps
