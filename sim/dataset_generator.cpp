#include "sim/dataset_generator.hpp"

#include <tbb/parallel_for.h>

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <string_view>
#include <system_error>
#include <vector>

#include "calib/calibration_dataset.hpp"
#include "calib/detail/file_io.hpp"
#include "calib/detail/sensor_model_nodes.hpp"
#include "calib/image.hpp"
#include "calib/input_error.hpp"
#include "calib/pose.hpp"
#include "sim/image_renderer.hpp"
#include "sim/procedure.hpp"
#include "sim/random.hpp"

namespace lscan::sim {
namespace {

constexpr std::uint64_t kStreamImage = 1;
constexpr std::uint64_t kStreamRobot = 2;

cv::Mat toMat(const Eigen::Isometry3d& T) {
  cv::Mat m;
  const Eigen::Matrix4d M = T.matrix();
  cv::eigen2cv(M, m);
  return m;
}

struct ImageJob {
  std::size_t view_index;
  ImageKind kind;
  std::filesystem::path relative_path;
  bool colour = false;  ///< one colour photo: clear view plus stripe (GenerateOptions)
};

/// The colour photo of a single-image view: three clear renders (independent noise) as B, G, R,
/// the noise-free stripe added to the laser colour's channel.
void writeColourPhoto(const std::filesystem::path& path, const GrayImage& blue,
                      const GrayImage& green, const GrayImage& red, const GrayImage& stripe,
                      calib::LaserColour colour) {
  cv::Mat bgr(red.height, red.width, CV_8UC3);
  const int lit = colour == calib::LaserColour::kBlue ? 0 : colour == calib::LaserColour::kGreen ? 1 : 2;
  for (int v = 0; v < red.height; ++v) {
    cv::Vec3b* row = bgr.ptr<cv::Vec3b>(v);
    for (int u = 0; u < red.width; ++u) {
      const std::size_t k = static_cast<std::size_t>(v) * red.width + u;
      row[u] = cv::Vec3b(blue.pixels[k], green.pixels[k], red.pixels[k]);
      row[u][lit] = static_cast<std::uint8_t>(std::min(255, row[u][lit] + stripe.pixels[k]));
    }
  }
  std::vector<std::uint8_t> png;
  if (!cv::imencode(".png", bgr, png)) {
    throw InputError(path.string(), 0, "", "cannot encode the colour image");
  }
  calib::detail::writeFileAtomically(
      path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

void writeTruth(const std::filesystem::path& path, const Scenario& s, const ProcedurePlan& plan,
                const std::vector<Eigen::Isometry3d>& reported, const std::string& kind,
                std::uint64_t seed) {
  const std::filesystem::path tmp = path.string() + ".tmp.yaml";
  {
    cv::FileStorage fs(tmp.string(), cv::FileStorage::WRITE);
    if (!fs.isOpened()) throw InputError(path.string(), 0, "", "cannot write the truth file");
    fs << "format"
       << "lscan-sim-truth";
    fs << "format_version" << 1;
    fs << "dataset" << kind;
    fs << "seed" << std::to_string(seed);
    calib::SensorModel model;
    model.camera = s.camera.model;
    model.laser_plane = s.laser.plane;
    model.T_end_cam = s.T_end_cam;
    model.mount = plan.mount;
    model.T_base_cam = plan.T_base_cam;
    calib::writeSensorModelNodes(fs, model);
    if (plan.mount == calib::Mount::kEyeToHand) fs << "T_end_board" << toMat(plan.T_end_board);
    fs << "laser_origin_cam_mm"
       << cv::Vec3d(s.laser.origin_cam_mm.x(), s.laser.origin_cam_mm.y(),
                    s.laser.origin_cam_mm.z());
    fs << "laser_thickness_sigma_mm" << s.laser.thickness_sigma_mm;
    fs << "board"
       << "{";
    fs << "square_rows" << s.board.square_rows << "square_cols" << s.board.square_cols;
    fs << "inner_corners" << cv::Vec2i(s.board.square_cols - 1, s.board.square_rows - 1);
    fs << "square_mm" << s.board.square_mm << "margin_mm" << s.board.margin_mm;
    fs << "white_reflectance" << s.board.white_reflectance;
    fs << "black_reflectance" << s.board.black_reflectance;
    fs << "type" << (s.board.charuco ? "charuco" : "chessboard");
    if (s.board.charuco) {
      fs << "marker_mm" << s.board.marker_mm << "dictionary" << s.board.dictionary;
    }
    fs << "}";
    const ImagingSpec& im = s.imaging;
    fs << "noise"
       << "{";
    fs << "noise_free" << (im.noise_free ? 1 : 0);
    fs << "electrons_per_dn" << im.electrons_per_dn << "read_noise_dn" << im.read_noise_dn;
    fs << "blur_sigma_px" << im.blur_sigma_px << "illumination_variation"
       << im.illumination_variation;
    fs << "laser_image_ambient" << im.laser_image_ambient;
    fs << "speckle_contrast" << s.laser.speckle_contrast;
    fs << "robot_pose_sigma_mm" << (im.noise_free ? 0.0 : s.robot.pose_sigma_mm);
    fs << "robot_pose_sigma_deg" << (im.noise_free ? 0.0 : radToDeg(s.robot.pose_sigma_rad));
    fs << "}";
    fs << "T_base_platform" << toMat(plan.T_base_platform);
    fs << "views"
       << "[";
    for (std::size_t i = 0; i < plan.views.size(); ++i) {
      const PlannedView& v = plan.views[i];
      fs << "{";
      fs << "view" << v.view << "target" << v.target << "robot_pose" << v.robot_pose;
      fs << "joints_rad" << std::vector<double>(v.joints.begin(), v.joints.end());
      fs << "T_base_end" << toMat(v.T_base_end);
      fs << "T_base_end_reported" << toMat(reported[i]);
      fs << "T_base_target" << toMat(v.T_base_target);
      fs << "T_cam_target" << toMat(v.T_cam_target);
      fs << "}";
    }
    fs << "]";
    fs.release();
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw InputError(path.string(), 0, "", "cannot rename the truth file: " + ec.message());
}

GenerateSummary generate(const Scenario& s, const GenerateOptions& options,
                         const ProcedurePlan& plan, const std::string& kind) {
  GenerateSummary summary;
  if (!plan.valid) {
    summary.reason = plan.reason;
    return summary;
  }
  const std::filesystem::path& dir = options.directory;
  std::error_code ec;
  std::filesystem::create_directories(dir / "images", ec);
  if (ec) throw InputError(dir.string(), 0, "", "cannot create the directory: " + ec.message());

  // Reported robot poses: one error per distinct robot pose.
  std::vector<Eigen::Isometry3d> reported;
  for (const PlannedView& v : plan.views) {
    reported.push_back(reportedStaticPose(s, v.T_base_end, options.seed, v.robot_pose));
  }

  calib::CalibrationDataset dataset;
  dataset.directory = dir;
  dataset.board.type = calib::BoardType::kChessboard;
  dataset.board.cols = s.board.square_cols - 1;
  dataset.board.rows = s.board.square_rows - 1;
  dataset.board.spacing_mm = s.board.square_mm;
  if (s.board.charuco) {
    dataset.board.type = calib::BoardType::kCharuco;
    dataset.board.marker_mm = s.board.marker_mm;
    dataset.board.dictionary = s.board.dictionary;
    dataset.board.min_corners = s.board.min_corners;
  }
  dataset.image_width = s.camera.model.width;
  dataset.image_height = s.camera.model.height;
  dataset.mount = plan.mount;
  std::vector<ImageJob> jobs;
  char name[64];
  for (std::size_t i = 0; i < plan.views.size(); ++i) {
    const PlannedView& v = plan.views[i];
    calib::Capture c;
    c.view = v.view;
    c.target = v.target;
    c.T_base_end = reported[i];
    std::snprintf(name, sizeof(name), "images/view%02d_board.png", v.view);
    c.board_image = name;
    jobs.push_back({i, ImageKind::kClear, c.board_image});
    if (v.laser_image && options.single_image_colour) {
      std::snprintf(name, sizeof(name), "images/view%02d_colour.png", v.view);
      c.board_image = name;
      c.laser_image = name;
      jobs.back() = {i, ImageKind::kLaserCalibration, c.board_image, true};
    } else if (v.laser_image) {
      std::snprintf(name, sizeof(name), "images/view%02d_laser.png", v.view);
      c.laser_image = name;
      jobs.push_back({i, ImageKind::kLaserCalibration, c.laser_image});
    }
    dataset.captures.push_back(c);
  }

  const ImageRenderer renderer(s);
  std::optional<ImageRenderer> stripe_renderer;  // the stripe alone, for colour photos
  if (options.single_image_colour) {
    dataset.laser_colour = *options.single_image_colour;
    Scenario stripe_only = s;
    stripe_only.imaging.laser_image_ambient = 0.0;
    stripe_only.imaging.noise_free = true;
    stripe_renderer.emplace(stripe_only);
  }
  std::vector<double> ms(jobs.size(), 0.0);
  std::atomic<long> done{0};
  std::mutex progress_mutex;
  tbb::parallel_for(std::size_t{0}, jobs.size(), [&](std::size_t j) {
    const ImageJob& job = jobs[j];
    const PlannedView& v = plan.views[job.view_index];
    const auto t0 = std::chrono::steady_clock::now();
    if (job.colour) {
      const SceneView scene = viewScene(s, plan, v);
      const std::uint64_t seed = deriveSeed(options.seed, kStreamImage, j);
      const GrayImage blue = renderer.render(scene, ImageKind::kClear, deriveSeed(seed, 0, 0));
      const GrayImage green = renderer.render(scene, ImageKind::kClear, deriveSeed(seed, 0, 1));
      const GrayImage red = renderer.render(scene, ImageKind::kClear, deriveSeed(seed, 0, 2));
      const GrayImage stripe = stripe_renderer->render(scene, ImageKind::kLaserCalibration, seed);
      writeColourPhoto(dir / job.relative_path, blue, green, red, stripe,
                       *options.single_image_colour);
    } else {
      const GrayImage image = renderer.render(viewScene(s, plan, v), job.kind,
                                              deriveSeed(options.seed, kStreamImage, j));
      saveGrayPng(dir / job.relative_path, image.view());
    }
    ms[j] =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const long n = ++done;
    if (options.progress) {
      const std::lock_guard<std::mutex> lock(progress_mutex);
      options.progress(n, static_cast<long>(jobs.size()));
    }
  });

  calib::writeCalibrationDataset(dataset);
  writeTruth(dir / "truth.yaml", s, plan, reported, kind, options.seed);

  std::sort(ms.begin(), ms.end());
  summary.valid = true;
  summary.views = static_cast<int>(plan.views.size());
  summary.images = static_cast<int>(jobs.size());
  summary.median_render_ms = ms.empty() ? 0.0 : ms[ms.size() / 2];
  return summary;
}

}  // namespace

Eigen::Isometry3d reportedStaticPose(const Scenario& s, const Eigen::Isometry3d& T_true,
                                     std::uint64_t seed, int robot_pose) {
  if (s.imaging.noise_free) return T_true;
  Rng rng(deriveSeed(seed, kStreamRobot, static_cast<std::uint64_t>(robot_pose)));
  Eigen::Vector3d dt, dw;
  for (int i = 0; i < 3; ++i) dt[i] = s.robot.pose_sigma_mm * rng.normal();
  for (int i = 0; i < 3; ++i) dw[i] = s.robot.pose_sigma_rad * rng.normal();
  Eigen::Isometry3d T = T_true;
  T.translation() += dt;
  T.linear() = rotationFromVector(dw) * T_true.linear();
  return T;
}

GenerateSummary generateCalibrationDataset(const Scenario& scenario,
                                           const GenerateOptions& options) {
  return generate(scenario, options,
                  options.mount == calib::Mount::kEyeToHand ? planEyeToHandCalibration(scenario)
                                                            : planCalibration(scenario),
                  "calibration");
}

GenerateSummary generateVerificationDataset(const Scenario& scenario,
                                            const GenerateOptions& options) {
  return generate(scenario, options, planVerification(scenario), "verification");
}

}  // namespace lscan::sim
