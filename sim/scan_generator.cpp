#include "sim/scan_generator.hpp"

#include <tbb/parallel_for.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <system_error>

#include "calib/camera_model.hpp"
#include "calib/detail/sensor_model_nodes.hpp"
#include "calib/input_error.hpp"
#include "calib/pose.hpp"
#include "calib/scan_recording.hpp"
#include "sim/laser_sheet.hpp"
#include "sim/procedure.hpp"
#include "sim/random.hpp"
#include "sim/robot_stream_error.hpp"
#include "sim/ur5_kinematics.hpp"

namespace lscan::sim {
namespace {

constexpr std::uint64_t kStreamFrameTime = 11;
constexpr std::uint64_t kStreamRobot = 12;
constexpr std::uint64_t kStreamFrame = 14;

/// A face in the camera frame, ready for ray tests (Moller & Trumbore 1997).
struct FaceCam {
  Eigen::Vector3d a, e1, e2, normal;  ///< normal: unit, outward
  SurfaceMaterial material;
};

/// A profile to draw: a Gaussian across column round(u) (per_column) or across row round(v).
struct DrawOp {
  double u, v, sigma_px, peak_dn;
  bool per_column;
};

/// The width (1-sigma, px) of the stripe's profile across image column round(u) (per_column) or
/// row round(v) at the image of the surface point P (camera frame, mm; surface normal N, laser
/// plane normal n_L), before the optical blur. The sheet (1-sigma thickness sigma_mm along n_L)
/// meets the surface in a band: along the unit surface direction g^ = (n_L - (n_L . N) N) / |.|
/// the distance to the plane grows by |n_L - (n_L . N) N| = sin(angle between the planes) per mm,
/// along l = n_L x N it is constant. With a = J l and b = J g^ (J: the projection's Jacobian at P,
/// central differences of calib::project), a step of one pixel along the column (du = 0) moves
/// |a_x| / |a_x b_y - a_y b_x| mm along g^, so
///   sigma_px = sigma_mm |a_x b_y - a_y b_x| / (|a_x| |n_L - (n_L . N) N|)   (a_y for rows).
double profileSigmaPx(const calib::CameraModel& cam, const Eigen::Vector3d& P,
                      const Eigen::Vector3d& N, const Eigen::Vector3d& n_L, double sigma_mm,
                      bool per_column) {
  constexpr double kMaxSigmaPx = 50.0;  // a sheet grazing the surface: a broad glow, capped
  const Eigen::Vector3d g = n_L - n_L.dot(N) * N;
  const double g_norm = g.norm();
  const Eigen::Vector3d l = n_L.cross(N);
  const double l_norm = l.norm();
  if (g_norm < 1e-9 || l_norm < 1e-9) return kMaxSigmaPx;
  const auto image = [&](const Eigen::Vector3d& dir) -> std::optional<Eigen::Vector2d> {
    constexpr double kStepMm = 0.01;
    const auto plus = calib::project(cam, P + kStepMm * dir);
    const auto minus = calib::project(cam, P - kStepMm * dir);
    if (!plus || !minus) return std::nullopt;
    return Eigen::Vector2d((*plus - *minus) / (2.0 * kStepMm));
  };
  const auto a = image(l / l_norm), b = image(g / g_norm);
  const int axis = per_column ? 0 : 1;
  if (!a || !b || std::abs((*a)[axis]) < 1e-12) return kMaxSigmaPx;
  const double det = std::abs(a->x() * b->y() - a->y() * b->x());
  return std::min(kMaxSigmaPx, sigma_mm * det / (std::abs((*a)[axis]) * g_norm));
}

/// Mean length (columns) of a spurious reflection on the glass face: a ghost segment of the
/// stripe, not isolated peaks.
constexpr int kGhostRunColumns = 16;

/// Whether the open segment origin + t dir, t in (0, 1 - 1e-7), hits face f.
bool hitsBefore(const FaceCam& f, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) {
  const Eigen::Vector3d p = dir.cross(f.e2);
  const double det = f.e1.dot(p);
  if (std::abs(det) < 1e-12) return false;
  const double inv = 1.0 / det;
  const Eigen::Vector3d s = origin - f.a;
  const double b1 = s.dot(p) * inv;
  if (b1 < 0.0 || b1 > 1.0) return false;
  const Eigen::Vector3d q = s.cross(f.e1);
  const double b2 = dir.dot(q) * inv;
  if (b2 < 0.0 || b1 + b2 > 1.0) return false;
  const double t = f.e2.dot(q) * inv;
  return t > 1e-7 && t < 1.0 - 1e-7;
}

bool blocked(const std::vector<FaceCam>& faces, std::size_t self, const Eigen::Vector3d& origin,
             const Eigen::Vector3d& point) {
  const Eigen::Vector3d dir = point - origin;
  for (std::size_t i = 0; i < faces.size(); ++i) {
    if (i != self && hitsBefore(faces[i], origin, dir)) return true;
  }
  return false;
}

cv::Mat toMat(const Eigen::Isometry3d& T) {
  cv::Mat m;
  const Eigen::Matrix4d M = T.matrix();
  cv::eigen2cv(M, m);
  return m;
}

}  // namespace

const char* sweepKindName(SweepKind kind) {
  switch (kind) {
    case SweepKind::kStraight:
      return "straight";
    case SweepKind::kBackAndForth:
      return "back_and_forth";
    case SweepKind::kRamp:
      return "ramp";
  }
  return "straight";
}

bool parseSweepKind(const std::string& name, SweepKind& kind) {
  for (SweepKind k : {SweepKind::kStraight, SweepKind::kBackAndForth, SweepKind::kRamp}) {
    if (name == sweepKindName(k)) {
      kind = k;
      return true;
    }
  }
  return false;
}

double sweepTravelMm(SweepKind kind, double v, double length_mm, double tau) {
  switch (kind) {
    case SweepKind::kStraight:
      return v * tau;
    case SweepKind::kRamp: {
      // v(tau) = 0.5 v + (v / T) tau over T = length / v: 0.5 v at the start, 1.5 v at the end.
      const double T = length_mm / v;
      return 0.5 * v * tau + 0.5 * (v / T) * tau * tau;
    }
    case SweepKind::kBackAndForth: {
      const double t1 = length_mm / v;                     // end of the forward leg
      const double turn = 2.0 * v / kTurnAccelerationMmS2;  // the turn: v to -v
      if (tau <= t1) return v * tau;
      if (tau <= t1 + turn) {
        const double u = tau - t1;
        return length_mm + v * u - 0.5 * kTurnAccelerationMmS2 * u * u;
      }
      return length_mm - v * (tau - t1 - turn);
    }
  }
  return v * tau;
}

double sweepDurationS(SweepKind kind, double v, double length_mm) {
  return kind == SweepKind::kBackAndForth ? 2.0 * length_mm / v + 2.0 * v / kTurnAccelerationMmS2
                                          : length_mm / v;
}

Eigen::Isometry3d ScanPlan::trueTBaseEnd(std::int64_t t_cam_ns, const Scenario& s) const {
  Eigen::Isometry3d T_base_cam = T_base_cam_start;
  const double speed = velocity_base_mm_s.norm();
  const double tau = static_cast<double>(t_cam_ns - t_start_ns) * 1e-9;
  if (speed > 0.0) {
    T_base_cam.translation() +=
        velocity_base_mm_s / speed * sweepTravelMm(sweep, speed, sweep_length_mm, tau);
  }
  return T_base_cam * s.T_end_cam.inverse();
}

ScanPlan planScan(const Scenario& s, const ScanSpec& spec, std::uint64_t seed, int max_frames,
                  const ScanScene& scene, SweepKind sweep) {
  ScanPlan plan;
  plan.sweep = sweep;
  plan.T_base_platform.translation() = s.platform.centre_base_mm;
  const SceneLayout layout =
      layoutScene(s, scene, plan.T_base_platform, degToRad(spec.platform_angle_deg));
  plan.T_base_object = layout.T_base_object;
  if (!(spec.sweep_speed_mm_s > 0) || !(spec.frame_rate_hz > 0) || !(spec.robot_rate_hz > 0)) {
    plan.reason = "sweep speed, frame rate and robot rate must be > 0";
    return plan;
  }
  // Camera looking straight down, its x along base x, y along -base y.
  Eigen::Matrix3d R_base_cam;
  R_base_cam.col(0) = Eigen::Vector3d::UnitX();
  R_base_cam.col(1) = -Eigen::Vector3d::UnitY();
  R_base_cam.col(2) = -Eigen::Vector3d::UnitZ();
  // The stripe on the platform lies at camera y = y_s (laser plane n . p = d at z = standoff).
  const calib::LaserPlane& L = s.laser.plane;
  if (std::abs(L.normal_cam.y()) < 1e-6) {
    plan.reason = "the laser plane does not cross the camera's y axis";
    return plan;
  }
  const double y_s = (L.distance_mm - L.normal_cam.z() * spec.standoff_mm) / L.normal_cam.y();
  // The stripe on a surface h above the platform lies h |n_z / n_y| further along y (parallax).
  const double parallax =
      layout.part_height_mm * std::abs(L.normal_cam.z() / L.normal_cam.y());
  const double reach = layout.part_radius_mm + spec.sweep_margin_mm + parallax;
  const bool default_sweep = std::isnan(scene.sweep_start_mm);
  const double start_y = default_sweep ? -reach : scene.sweep_start_mm;
  const double length = default_sweep ? 2.0 * reach : scene.sweep_length_mm;
  const Eigen::Vector3d c = s.platform.centre_base_mm;
  plan.T_base_cam_start.linear() = R_base_cam;
  // Stripe at base y = camera y - y_s (camera y axis is -base y).
  plan.T_base_cam_start.translation() =
      Eigen::Vector3d(c.x(), c.y() + start_y + y_s, c.z() + spec.standoff_mm);
  plan.velocity_base_mm_s = Eigen::Vector3d(0.0, spec.sweep_speed_mm_s, 0.0);
  plan.sweep_length_mm = length;
  plan.t_start_ns = 1'000'000'000;
  const double duration_s = sweepDurationS(sweep, spec.sweep_speed_mm_s, length);
  int n = static_cast<int>(std::floor(duration_s * spec.frame_rate_hz)) + 1;
  int first = 0;
  if (max_frames > 0 && max_frames < n) {
    first = (n - max_frames) / 2;
    n = max_frames;
  }
  const double period_ns = 1e9 / spec.frame_rate_hz;
  Rng rng(deriveSeed(seed, kStreamFrameTime, 0));
  for (int i = 0; i < n; ++i) {
    const double jitter = s.imaging.noise_free ? 0.0 : spec.frame_jitter_ns * rng.normal();
    plan.frame_t_ns.push_back(plan.t_start_ns + std::llround((first + i) * period_ns + jitter));
  }
  // Robot samples on the robot clock covering the frames with 50 ms to spare.
  const double robot_period_ns = 1e9 / spec.robot_rate_hz;
  const std::int64_t lo = plan.frame_t_ns.front() - 50'000'000 - spec.robot_clock_offset_ns;
  const std::int64_t hi = plan.frame_t_ns.back() + 50'000'000 - spec.robot_clock_offset_ns;
  for (auto k = static_cast<std::int64_t>(std::ceil(lo / robot_period_ns));; ++k) {
    const std::int64_t t = std::llround(k * robot_period_ns);
    if (t > hi) break;
    plan.robot_t_ns.push_back(t);
  }
  // Reachability: both ends of the sweep in joint space, and the far end of a turn.
  const Ur5Dh dh{s.robot.dh_d_mm, s.robot.dh_a_mm};
  std::vector<std::int64_t> checked{plan.robot_t_ns.front() + spec.robot_clock_offset_ns,
                                    plan.robot_t_ns.back() + spec.robot_clock_offset_ns};
  if (sweep == SweepKind::kBackAndForth) {
    const double turn_mid_s =
        length / spec.sweep_speed_mm_s + spec.sweep_speed_mm_s / kTurnAccelerationMmS2;
    checked.push_back(plan.t_start_ns + std::llround(turn_mid_s * 1e9));
  }
  for (std::int64_t t : checked) {
    if (!ur5InverseNearest(dh, plan.trueTBaseEnd(t, s), ur5HomeJoints())) {
      plan.reason = "the sweep leaves the UR5's reach";
      return plan;
    }
  }
  plan.valid = true;
  return plan;
}

ScanRenderer::ScanRenderer(const Scenario& scenario, const ScanSpec& spec, Mesh object,
                           const Eigen::Isometry3d& T_base_object,
                           const Eigen::Isometry3d& T_base_platform)
    : scenario_(scenario), spec_(spec), scene_(std::move(object)) {
  for (auto& v : scene_.vertices_mm) v = T_base_object * v;
  const double h = scenario.platform.half_size_mm;
  const int b = static_cast<int>(scene_.vertices_mm.size());
  for (const auto& xy : {Eigen::Vector2d(-h, -h), Eigen::Vector2d(h, -h), Eigen::Vector2d(h, h),
                         Eigen::Vector2d(-h, h)}) {
    scene_.vertices_mm.push_back(T_base_platform * Eigen::Vector3d(xy.x(), xy.y(), 0.0));
  }
  scene_.faces.push_back({b, b + 1, b + 2});
  scene_.faces.push_back({b, b + 2, b + 3});
  scene_.materials.push_back(SurfaceMaterial::kPlatform);
  scene_.materials.push_back(SurfaceMaterial::kPlatform);
}

ScanRenderer::ScanRenderer(const Scenario& scenario, const ScanSpec& spec, Mesh scene_base,
                           double line_length_mm)
    : scenario_(scenario),
      spec_(spec),
      scene_(std::move(scene_base)),
      line_half_length_mm_(0.5 * line_length_mm) {}

void ScanRenderer::render(const Eigen::Isometry3d& T_base_cam, std::uint64_t seed, GrayImage& out,
                          std::vector<StripeSample>* drawn) const {
  const Scenario& s = scenario_;
  const calib::CameraModel& cam = s.camera.model;
  const int w = cam.width, h = cam.height;
  if (out.width != w || out.height != h) out = GrayImage(w, h);
  // Scratch reused across frames on each thread (no per-frame allocation after the first).
  thread_local std::vector<Eigen::Vector3d> verts;
  thread_local std::vector<double> dist;
  thread_local std::vector<FaceCam> faces;
  thread_local std::vector<DrawOp> ops;
  thread_local std::vector<float> band;
  thread_local std::vector<float> band_blurred;
  const Eigen::Isometry3d T_cam_base = T_base_cam.inverse();
  verts.resize(scene_.vertices_mm.size());
  dist.resize(verts.size());
  const Eigen::Vector3d n = s.laser.plane.normal_cam;
  const double d = s.laser.plane.distance_mm;
  for (std::size_t i = 0; i < verts.size(); ++i) {
    verts[i] = T_cam_base * scene_.vertices_mm[i];
    dist[i] = n.dot(verts[i]) - d;
  }
  faces.resize(scene_.faces.size());
  for (std::size_t f = 0; f < faces.size(); ++f) {
    const auto& idx = scene_.faces[f];
    FaceCam& fc = faces[f];
    fc.a = verts[idx[0]];
    fc.e1 = verts[idx[1]] - fc.a;
    fc.e2 = verts[idx[2]] - fc.a;
    fc.normal = fc.e1.cross(fc.e2).normalized();
    fc.material = scene_.materials[f];
  }
  const Eigen::Vector3d& emitter = s.laser.origin_cam_mm;
  const bool noisy = !s.imaging.noise_free;
  Rng rng(seed);
  ops.clear();
  if (drawn) drawn->clear();

  auto pointAt = [&](const Eigen::Vector3d& P0, const Eigen::Vector3d& P1, double t) {
    return Eigen::Vector3d(P0 + t * (P1 - P0));
  };
  for (std::size_t f = 0; f < faces.size(); ++f) {
    const auto& idx = scene_.faces[f];
    const FaceCam& fc = faces[f];
    // The segment where the laser plane crosses the face.
    Eigen::Vector3d ends[2];
    int count = 0;
    for (int k = 0; k < 3 && count < 2; ++k) {
      const int ia = idx[k], ib = idx[(k + 1) % 3];
      if ((dist[ia] > 0) == (dist[ib] > 0)) continue;
      const double t = dist[ia] / (dist[ia] - dist[ib]);
      ends[count++] = verts[ia] + t * (verts[ib] - verts[ia]);
    }
    if (count < 2) continue;
    if (fc.normal.dot(ends[0]) >= 0.0) continue;  // back face: the camera sees its inside
    const auto uv0 = calib::project(cam, ends[0]);
    const auto uv1 = calib::project(cam, ends[1]);
    if (!uv0 || !uv1) continue;
    const Eigen::Vector2d delta = *uv1 - *uv0;
    const bool per_column = std::abs(delta.x()) >= std::abs(delta.y());
    const int axis = per_column ? 0 : 1;
    const double a0 = (*uv0)[axis], a1 = (*uv1)[axis];
    if (std::abs(a1 - a0) < 1e-9) continue;
    const int limit = per_column ? w - 1 : h - 1;
    const int k0 = std::max(0, static_cast<int>(std::ceil(std::min(a0, a1))));
    const int k1 = std::min(limit, static_cast<int>(std::floor(std::max(a0, a1))));
    const double reflectance = fc.material == SurfaceMaterial::kPlatform ? s.platform.reflectance
                               : fc.material == SurfaceMaterial::kGlass  ? spec_.glass_reflectance
                                                                        : spec_.housing_reflectance;
    int ghost_left = 0;  // columns left in the current spurious reflection
    double ghost_offset = 0.0, ghost_slope = 0.0, ghost_strength = 0.0;
    for (int k = k0; k <= k1; ++k) {
      // Solve axis(project(P(t))) = k by secant steps from the linear guess.
      double t = (k - a0) / (a1 - a0);
      Eigen::Vector3d P = pointAt(ends[0], ends[1], t);
      Eigen::Vector2d uv = *calib::project(cam, P);
      for (int it = 0; it < 3 && std::abs(uv[axis] - k) > 1e-9; ++it) {
        t -= (uv[axis] - k) / (a1 - a0);
        P = pointAt(ends[0], ends[1], t);
        uv = *calib::project(cam, P);
      }
      if (uv.x() < -0.5 || uv.x() > w - 0.5 || uv.y() < -0.5 || uv.y() > h - 0.5) continue;
      if (line_half_length_mm_ > 0.0 && std::abs(P.x()) > line_half_length_mm_) continue;
      const Eigen::Vector3d to_emitter = emitter - P;
      const double range = to_emitter.norm();
      const double cos_incidence = fc.normal.dot(to_emitter) / range;
      if (cos_incidence <= 0.0) continue;                           // faces away from the laser
      if (blocked(faces, f, Eigen::Vector3d::Zero(), P)) continue;  // occluded
      if (blocked(faces, f, emitter, P)) continue;                  // shadowed
      const double sigma =
          profileSigmaPx(cam, P, fc.normal, n, sheetSigmaMm(s.laser, range), per_column);
      double peak = s.laser.peak_white_dn_at_250mm * reflectance * cos_incidence *
                    sheetIrradiance(s.laser, 0.0, range);
      if (noisy && s.laser.speckle_contrast > 0) {
        peak *= std::max(0.0, 1.0 + s.laser.speckle_contrast * rng.normal());
      }
      ops.push_back({uv.x(), uv.y(), sigma, peak, per_column});
      if (drawn) drawn->push_back({uv.x(), uv.y(), P, fc.material, per_column});
      // Spurious reflections on the glass face: ghost segments of the stripe (runs of about
      // kGhostRunColumns columns, offset by 4 sigma + U(0, max offset), drifting by up to 0.2 px
      // a column), so that a fraction spurious_rate of the face's columns carries one.
      if (noisy && per_column && fc.material == SurfaceMaterial::kGlass) {
        if (ghost_left == 0 && rng.uniform() < spec_.spurious_rate / kGhostRunColumns) {
          ghost_left = 1 + static_cast<int>(rng.uniform() * (2 * kGhostRunColumns - 1));
          ghost_offset = (rng.uniform() < 0.5 ? -1.0 : 1.0) *
                         (4.0 * sigma + rng.uniform() * spec_.spurious_max_offset_px);
          ghost_slope = 0.4 * (rng.uniform() - 0.5);
          ghost_strength = spec_.spurious_strength * (0.5 + 0.5 * rng.uniform());
        }
        if (ghost_left > 0) {
          ops.push_back({uv.x(), uv.y() + ghost_offset, sigma, peak * ghost_strength, true});
          ghost_offset += ghost_slope;
          --ghost_left;
        }
      }
    }
  }
  // The band of rows the stripe occupies, with room for the blur.
  const double blur = s.imaging.blur_sigma_px;
  const int blur_rows = blur > 0 ? static_cast<int>(std::ceil(4.0 * blur)) + 1 : 0;
  int r0 = h, r1 = -1;
  for (const DrawOp& op : ops) {
    const double reach = (op.per_column ? 4.0 * op.sigma_px : 0.5) + blur_rows;
    r0 = std::min(r0, std::max(0, static_cast<int>(std::floor(op.v - reach))));
    r1 = std::max(r1, std::min(h - 1, static_cast<int>(std::ceil(op.v + reach))));
  }
  const std::size_t band_rows = r1 >= r0 ? static_cast<std::size_t>(r1 - r0 + 1) : 0;
  band.assign(band_rows * w, 0.0f);
  // Each profile integrated over the pixels it covers: peak * integral of
  // exp(-(x - centre)^2 / 2 sigma^2) over [k - 1/2, k + 1/2].
  for (const DrawOp& op : ops) {
    const double reach = 4.0 * op.sigma_px;
    const double inv = 1.0 / (std::sqrt(2.0) * op.sigma_px);
    const double scale = op.peak_dn * op.sigma_px * std::sqrt(3.141592653589793 / 2.0);
    const double centre = op.per_column ? op.v : op.u;
    const int lo = std::max(op.per_column ? r0 : 0, static_cast<int>(std::ceil(centre - reach)));
    const int hi =
        std::min(op.per_column ? r1 : w - 1, static_cast<int>(std::floor(centre + reach)));
    const int fixed = static_cast<int>(std::lround(op.per_column ? op.u : op.v));
    if (!op.per_column && (fixed < r0 || fixed > r1)) continue;
    double erf_lo = std::erf((lo - 0.5 - centre) * inv);
    for (int k = lo; k <= hi; ++k) {
      const double erf_hi = std::erf((k + 0.5 - centre) * inv);
      const float value = static_cast<float>(scale * (erf_hi - erf_lo));
      erf_lo = erf_hi;
      if (op.per_column) {
        band[static_cast<std::size_t>(k - r0) * w + fixed] += value;
      } else {
        band[static_cast<std::size_t>(fixed - r0) * w + k] += value;
      }
    }
  }
  // Optical blur, as in the board images (sim/image_renderer): over the band, 2-D, so that the
  // speckle and the spurious peaks of neighbouring columns blend as they do on the sensor.
  if (blur > 0 && band_rows > 0) {
    band_blurred.resize(band.size());
    const cv::Mat src(static_cast<int>(band_rows), w, CV_32F, band.data());
    cv::Mat dst(static_cast<int>(band_rows), w, CV_32F, band_blurred.data());
    cv::GaussianBlur(src, dst, cv::Size(0, 0), blur, blur, cv::BORDER_REFLECT);
    std::swap(band, band_blurred);
  }
  // Sensor: ambient, shot noise (variance signal / electrons_per_dn), read noise, 8 bits.
  const float ambient = static_cast<float>(s.imaging.scan_ambient_dn);
  const float inv_e = static_cast<float>(1.0 / s.imaging.electrons_per_dn);
  const float read2 = static_cast<float>(s.imaging.read_noise_dn * s.imaging.read_noise_dn);
  const float ambient_sigma = std::sqrt(ambient * inv_e + read2);
  const auto quantise = [](float x) {  // round half up, clip to 0..255, branch-free
    return static_cast<std::uint8_t>(static_cast<int>(std::min(std::max(x + 0.5f, 0.0f), 255.0f)));
  };
  for (int v = 0; v < h; ++v) {
    std::uint8_t* row = out.row(v);
    const bool in_band = v >= r0 && v <= r1;
    if (!in_band) {  // the even background
      if (noisy) {
        int u = 0;
        for (; u + 1 < w; u += 2) {
          float z0, z1;
          rng.fastNormalPair(z0, z1);
          row[u] = quantise(ambient + ambient_sigma * z0);
          row[u + 1] = quantise(ambient + ambient_sigma * z1);
        }
        if (u < w) row[u] = quantise(ambient + ambient_sigma * rng.fastNormal());
      } else {
        std::fill(row, row + w, quantise(ambient));
      }
      continue;
    }
    const float* radiance = &band[static_cast<std::size_t>(v - r0) * w];
    for (int u = 0; u < w; ++u) {
      float x = ambient;
      float sigma = ambient_sigma;
      if (radiance[u] > 0.0f) {
        x += radiance[u];
        sigma = std::sqrt(x * inv_e + read2);
      }
      if (noisy) x += sigma * rng.fastNormal();
      row[u] = quantise(x);
    }
  }
}

ScanSummary generateScanRecording(const Scenario& s, const ScanSpec& spec,
                                  const ScanOptions& options) {
  ScanSummary summary;
  validateScene(options.scene);
  const ScanPlan plan =
      planScan(s, spec, options.seed, options.max_frames, options.scene, options.sweep);
  if (!plan.valid) {
    summary.reason = plan.reason;
    return summary;
  }
  const std::filesystem::path& dir = options.directory;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir.string(), 0, "", "cannot create the directory: " + ec.message());
  std::filesystem::remove(dir / "sequence.yaml", ec);  // --force: overwrite an old recording

  calib::SequenceInfo info;
  info.width = s.camera.model.width;
  info.height = s.camera.model.height;
  info.frame_rate_hz = spec.frame_rate_hz;
  info.storage = options.png ? calib::FrameStorage::kPngDirectory : calib::FrameStorage::kRaw;
  info.frames = options.png ? "frames/" : "frames.raw";
  info.robot_clock_offset_ns = options.offset_known ? spec.robot_clock_offset_ns : 0;
  calib::ScanRecordingWriter writer(dir, info);

  // Reported robot stream: the true pose with the controller's error (sim/robot_stream_error).
  const bool noisy = !s.imaging.noise_free;
  const RobotStreamError robot_error(spec, deriveSeed(options.seed, kStreamRobot, 0), noisy);
  std::vector<Eigen::Isometry3d> robot_true;
  for (std::size_t j = 0; j < plan.robot_t_ns.size(); ++j) {
    const std::int64_t t = plan.robot_t_ns[j];
    const Eigen::Isometry3d T = plan.trueTBaseEnd(t + spec.robot_clock_offset_ns, s);
    robot_true.push_back(T);
    const calib::RobotSample sample{t, robot_error.reported(T, t, j)};
    writer.addRobotSample(sample);
  }

  const ScanRenderer renderer(
      s, spec,
      layoutScene(s, options.scene, plan.T_base_platform, degToRad(spec.platform_angle_deg)).mesh,
      options.scene.line_length_mm);
  const int n = static_cast<int>(plan.frame_t_ns.size());
  constexpr int kBatch = 16;
  std::vector<GrayImage> batch(kBatch);
  std::vector<double> render_ms(n);
  std::vector<Eigen::Isometry3d> frame_true(n);
  for (int first = 0; first < n; first += kBatch) {
    const int count = std::min(kBatch, n - first);
    tbb::parallel_for(0, count, [&](int b) {
      const int i = first + b;
      frame_true[i] = plan.trueTBaseEnd(plan.frame_t_ns[i], s);
      const auto t0 = std::chrono::steady_clock::now();
      renderer.render(frame_true[i] * s.T_end_cam, deriveSeed(options.seed, kStreamFrame, i),
                      batch[b]);
      render_ms[i] =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    });
    for (int b = 0; b < count; ++b) writer.addFrame(batch[b].view(), plan.frame_t_ns[first + b]);
    if (options.progress) options.progress(first + count, n);
  }

  // truth.yaml
  const std::filesystem::path truth = dir / "truth.yaml";
  const std::filesystem::path tmp = dir / ".truth.tmp.yaml";
  {
    cv::FileStorage fs(tmp.string(), cv::FileStorage::WRITE);
    if (!fs.isOpened()) throw InputError(truth.string(), 0, "", "cannot write the truth file");
    fs << "format"
       << "lscan-sim-truth";
    fs << "format_version" << 1;
    fs << "dataset"
       << "scan";
    fs << "seed" << std::to_string(options.seed);
    calib::SensorModel model;
    model.camera = s.camera.model;
    model.laser_plane = s.laser.plane;
    model.T_end_cam = s.T_end_cam;
    calib::writeSensorModelNodes(fs, model);
    fs << "noise_free" << (noisy ? 0 : 1);
    const ScanScene& scene = options.scene;
    fs << "object_model" << std::string("models/") + partKindName(scene.part) + ".stl";
    fs << "scene"
       << "{";
    fs << "part" << partKindName(scene.part) << "part_present" << (scene.part_present ? 1 : 0);
    fs << "part_offset_x_mm" << scene.part_offset_x_mm;
    fs << "support" << supportKindName(scene.support);
    fs << "belt_width_mm" << scene.belt_width_mm << "pallet_edge_mm" << scene.pallet_edge_mm;
    if (!std::isnan(scene.sweep_start_mm)) {
      fs << "sweep_start_mm" << scene.sweep_start_mm << "sweep_length_mm"
         << scene.sweep_length_mm;
    }
    fs << "clamps" << scene.clamps << "neighbour" << (scene.neighbour ? 1 : 0);
    fs << "line_length_mm" << scene.line_length_mm;
    fs << "}";
    fs << "T_base_object" << toMat(plan.T_base_object);
    fs << "T_base_platform" << toMat(plan.T_base_platform);
    fs << "platform_angle_deg" << spec.platform_angle_deg;
    fs << "sweep" << sweepKindName(plan.sweep);
    fs << "sweep_speed_mm_s" << spec.sweep_speed_mm_s;
    fs << "sweep_leg_length_mm" << plan.sweep_length_mm;
    // camera clock = robot clock + robot_clock_offset_ns (the truth); sequence.yaml says
    // recorded_robot_clock_offset_ns (0 for a recording whose offset is unknown).
    fs << "robot_clock_offset_ns" << std::to_string(spec.robot_clock_offset_ns);
    fs << "recorded_robot_clock_offset_ns" << std::to_string(info.robot_clock_offset_ns);
    fs << "robot_error"
       << "{";
    fs << "jitter_mm" << (noisy ? spec.robot_jitter_mm : 0.0);
    fs << "jitter_deg" << (noisy ? spec.robot_jitter_deg : 0.0);
    fs << "drift_mm" << (noisy ? spec.robot_drift_mm : 0.0);
    fs << "drift_deg" << (noisy ? spec.robot_drift_deg : 0.0);
    fs << "}";
    fs << "frames"
       << "[";
    for (int i = 0; i < n; ++i) {
      fs << "{"
         << "frame" << i << "t_ns" << std::to_string(plan.frame_t_ns[i]);
      fs << "T_base_end" << toMat(frame_true[i]) << "}";
    }
    fs << "]";
    fs << "robot_samples"
       << "[";
    for (std::size_t k = 0; k < robot_true.size(); ++k) {
      fs << "{"
         << "t_ns" << std::to_string(plan.robot_t_ns[k]);
      fs << "T_base_end" << toMat(robot_true[k]) << "}";
    }
    fs << "]";
    fs.release();
  }
  std::filesystem::rename(tmp, truth, ec);
  if (ec) throw InputError(truth.string(), 0, "", "cannot rename the truth file: " + ec.message());
  writer.finish();

  std::vector<double> sorted = render_ms;
  std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
  summary.valid = true;
  summary.frames = n;
  summary.robot_samples = static_cast<int>(plan.robot_t_ns.size());
  summary.median_render_ms = sorted[n / 2];
  return summary;
}

}  // namespace lscan::sim
