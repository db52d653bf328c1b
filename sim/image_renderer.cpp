#include "sim/image_renderer.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "calib/camera_model.hpp"
#include "sim/random.hpp"

namespace lscan::sim {
namespace {

/// Sum of sample(ray) over n x n sub-pixel positions of pixel (u, v), each ray (x, y, 1)
/// interpolated bilinearly between the pixel's corner rays cornerRay(u, v) .. cornerRay(u+1, v+1).
template <typename CornerRay, typename Sample>
double sumOverSubpixels(const CornerRay& cornerRay, int u, int v, int n, const Sample& sample) {
  const Eigen::Vector2d r00 = cornerRay(u, v), r10 = cornerRay(u + 1, v), r01 = cornerRay(u, v + 1),
                        r11 = cornerRay(u + 1, v + 1);
  double sum = 0.0;
  for (int b = 0; b < n; ++b) {
    const double fb = (b + 0.5) / n;
    const Eigen::Vector2d left = r00 + (r01 - r00) * fb, right = r10 + (r11 - r10) * fb;
    for (int a = 0; a < n; ++a) {
      const Eigen::Vector2d xy = left + (right - left) * ((a + 0.5) / n);
      sum += sample(Eigen::Vector3d(xy.x(), xy.y(), 1.0));
    }
  }
  return sum;
}

constexpr std::int32_t kKeyNothing = -2;
constexpr std::int32_t kKeyPlatform = -1;
constexpr std::int32_t kKeyMargin = 0;  // board squares are 1 + cell index
constexpr double kStripeHalfWidthSigmas = 5.0;
constexpr double kReferenceDistanceMm = 250.0;

/// A rectangle in a plane of the camera frame: p = origin + x e1 + y e2, x0 <= x <= x1, ...
struct PlanarPatch {
  bool present = false;
  Eigen::Vector3d origin, e1, e2, normal;  // normal = e1 x e2
  double d = 0.0;                          // normal . p = d on the plane
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0;

  /// Ray parameter t of p = t r (r any ray through the camera centre); nullopt when parallel.
  std::optional<double> intersect(const Eigen::Vector3d& r) const {
    const double den = normal.dot(r);
    if (std::abs(den) < 1e-12) return std::nullopt;
    return d / den;
  }
  Eigen::Vector2d local(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d q = p - origin;
    return {e1.dot(q), e2.dot(q)};
  }
  bool inside(const Eigen::Vector2d& xy) const {
    return xy.x() >= x0 && xy.x() <= x1 && xy.y() >= y0 && xy.y() <= y1;
  }
};

PlanarPatch makePatch(const Eigen::Isometry3d& T_cam_local, double x0, double x1, double y0,
                      double y1) {
  PlanarPatch p;
  p.present = true;
  p.origin = T_cam_local.translation();
  p.e1 = T_cam_local.linear().col(0);
  p.e2 = T_cam_local.linear().col(1);
  p.normal = T_cam_local.linear().col(2);
  p.d = p.normal.dot(p.origin);
  p.x0 = x0;
  p.x1 = x1;
  p.y0 = y0;
  p.y1 = y1;
  return p;
}

struct Hit {
  std::int32_t key = kKeyNothing;
  double reflectance = 0.0;
  double t = std::numeric_limits<double>::infinity();
  int surface = -1;  // 0 board, 1 platform
};

/// The scene of one view, ready for ray queries.
class SceneGeometry {
 public:
  SceneGeometry(const Scenario& s, const SceneView& view) : board_spec_(s.board) {
    const BoardSpec& b = s.board;
    if (view.board_present) {
      const double sq = b.square_mm;
      board_ =
          makePatch(view.T_cam_target, -sq - b.margin_mm, (b.square_cols - 1) * sq + b.margin_mm,
                    -sq - b.margin_mm, (b.square_rows - 1) * sq + b.margin_mm);
    }
    if (view.platform_present) {
      const double h = s.platform.half_size_mm;
      platform_ = makePatch(view.T_cam_platform, -h, h, -h, h);
    }
    platform_reflectance_ = s.platform.reflectance;
  }

  const PlanarPatch& board() const { return board_; }
  const PlanarPatch& platform() const { return platform_; }

  /// Board reflectance and key at target coordinates inside the board patch.
  void boardTexture(const Eigen::Vector2d& xy, Hit& hit) const {
    const BoardSpec& b = board_spec_;
    const double sq = b.square_mm;
    const double fx = std::floor(xy.x() / sq) + 1.0, fy = std::floor(xy.y() / sq) + 1.0;
    if (fx >= 0 && fx < b.square_cols && fy >= 0 && fy < b.square_rows) {
      const int i = static_cast<int>(fx), j = static_cast<int>(fy);
      hit.key = 1 + i + j * b.square_cols;
      hit.reflectance = ((i + j) % 2 == 0) ? b.black_reflectance : b.white_reflectance;
    } else {
      hit.key = kKeyMargin;
      hit.reflectance = b.white_reflectance;
    }
  }

  /// Nearest surface along ray r = (x, y, 1).
  Hit hit(const Eigen::Vector3d& r) const {
    Hit h;
    if (board_.present) {
      const auto t = board_.intersect(r);
      if (t && *t > 0) {
        const Eigen::Vector2d xy = board_.local(*t * r);
        if (board_.inside(xy)) {
          h.t = *t;
          h.surface = 0;
          boardTexture(xy, h);
        }
      }
    }
    if (platform_.present) {
      const auto t = platform_.intersect(r);
      if (t && *t > 0 && *t < h.t) {
        if (platform_.inside(platform_.local(*t * r))) {
          h.t = *t;
          h.surface = 1;
          h.key = kKeyPlatform;
          h.reflectance = platform_reflectance_;
        }
      }
    }
    return h;
  }

  /// Whether the straight segment from a to b (exclusive of its ends) crosses a patch other than
  /// `surface`.
  bool blocked(const Eigen::Vector3d& a, const Eigen::Vector3d& b, int surface) const {
    const auto crosses = [&](const PlanarPatch& p) {
      if (!p.present) return false;
      const Eigen::Vector3d ab = b - a;
      const double den = p.normal.dot(ab);
      if (std::abs(den) < 1e-12) return false;
      const double lambda = (p.d - p.normal.dot(a)) / den;
      if (lambda <= 1e-9 || lambda >= 1.0 - 1e-9) return false;
      return p.inside(p.local(a + lambda * ab));
    };
    return (surface != 0 && crosses(board_)) || (surface != 1 && crosses(platform_));
  }

  const PlanarPatch& patch(int surface) const { return surface == 0 ? board_ : platform_; }

 private:
  BoardSpec board_spec_;
  PlanarPatch board_;
  PlanarPatch platform_;
  double platform_reflectance_ = 0.0;
};

/// Clips the line a x + b y = c to a rectangle; the segment's ends, or nullopt.
std::optional<std::pair<Eigen::Vector2d, Eigen::Vector2d>> clipLine(double a, double b, double c,
                                                                    const PlanarPatch& p) {
  const double len = std::hypot(a, b);
  if (len < 1e-12) return std::nullopt;
  const Eigen::Vector2d n(a / len, b / len);
  const Eigen::Vector2d q0 = n * (c / len);  // closest point to the origin
  const Eigen::Vector2d dir(-n.y(), n.x());
  double lo = -std::numeric_limits<double>::infinity(), hi = -lo;
  const auto slab = [&](double q, double d, double mn, double mx) {
    if (std::abs(d) < 1e-15) return q >= mn && q <= mx;
    double t0 = (mn - q) / d, t1 = (mx - q) / d;
    if (t0 > t1) std::swap(t0, t1);
    lo = std::max(lo, t0);
    hi = std::min(hi, t1);
    return lo <= hi;
  };
  if (!slab(q0.x(), dir.x(), p.x0, p.x1) || !slab(q0.y(), dir.y(), p.y0, p.y1)) {
    return std::nullopt;
  }
  return std::make_pair(Eigen::Vector2d(q0 + lo * dir), Eigen::Vector2d(q0 + hi * dir));
}

/// Depth range (camera z, mm) of the visible part of the laser plane's intersection with the
/// scene's patches; nullopt when the stripe is nowhere in the image.
std::optional<std::pair<double, double>> stripeDepthRange(const Scenario& s,
                                                          const SceneGeometry& g) {
  const calib::LaserPlane& L = s.laser.plane;
  const calib::CameraModel& cam = s.camera.model;
  double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
  for (int surface = 0; surface < 2; ++surface) {
    const PlanarPatch& p = g.patch(surface);
    if (!p.present) continue;
    // n_L . (o + x e1 + y e2) = d_L
    const auto seg = clipLine(L.normal_cam.dot(p.e1), L.normal_cam.dot(p.e2),
                              L.distance_mm - L.normal_cam.dot(p.origin), p);
    if (!seg) continue;
    constexpr int kSamples = 512;
    for (int k = 0; k <= kSamples; ++k) {
      const Eigen::Vector2d xy = seg->first + (seg->second - seg->first) * (double(k) / kSamples);
      const Eigen::Vector3d pc = p.origin + xy.x() * p.e1 + xy.y() * p.e2;
      const auto uv = calib::project(cam, pc);
      if (!uv) continue;
      constexpr double kMargin = 20.0;
      if (uv->x() < -kMargin || uv->y() < -kMargin || uv->x() > cam.width - 1 + kMargin ||
          uv->y() > cam.height - 1 + kMargin) {
        continue;
      }
      zmin = std::min(zmin, pc.z());
      zmax = std::max(zmax, pc.z());
    }
  }
  if (!(zmin <= zmax)) return std::nullopt;
  return std::make_pair(zmin, zmax);
}

}  // namespace

ImageRenderer::ImageRenderer(const Scenario& scenario)
    : scenario_(scenario),
      width_(scenario.camera.model.width),
      height_(scenario.camera.model.height),
      corner_xy_(2 * static_cast<std::size_t>(width_ + 1) * (height_ + 1)) {
  const calib::CameraModel& cam = scenario_.camera.model;
  tbb::parallel_for(tbb::blocked_range<int>(0, height_ + 1), [&](const tbb::blocked_range<int>& r) {
    for (int j = r.begin(); j != r.end(); ++j) {
      for (int i = 0; i <= width_; ++i) {
        const Eigen::Vector2d xd = calib::normalizedFromPixel(cam, {i - 0.5, j - 0.5});
        const auto xy = calib::undistortNormalized(cam, xd);
        const std::size_t k = 2 * (static_cast<std::size_t>(j) * (width_ + 1) + i);
        corner_xy_[k] = xy ? xy->x() : std::numeric_limits<double>::quiet_NaN();
        corner_xy_[k + 1] = xy ? xy->y() : std::numeric_limits<double>::quiet_NaN();
      }
    }
  });
}

GrayImage ImageRenderer::render(const SceneView& scene, ImageKind kind, std::uint64_t seed,
                                RenderStats* stats) const {
  RenderBuffers buffers;
  GrayImage out;
  renderInto(scene, kind, seed, buffers, out, stats);
  return out;
}

void ImageRenderer::renderInto(const SceneView& scene, ImageKind kind, std::uint64_t seed,
                               RenderBuffers& buf, GrayImage& out, RenderStats* stats) const {
  const Scenario& s = scenario_;
  const ImagingSpec& im = s.imaging;
  const int W = width_, H = height_, W1 = width_ + 1;
  const std::size_t npix = static_cast<std::size_t>(W) * H;
  RenderStats st;
  Rng rng(seed);

  // Uneven illumination: 1 + A f(u, v), f in [-1, 1], separable: a random gradient plus vignetting.
  buf.illum_u.resize(W);
  buf.illum_v.resize(H);
  {
    const double phi = rng.uniform() * 6.283185307179586;
    const double gx = std::cos(phi) * 0.6 / std::sqrt(2.0),
                 gy = std::sin(phi) * 0.6 / std::sqrt(2.0);
    const double A = im.illumination_variation;
    for (int u = 0; u < W; ++u) {
      const double x = 2.0 * u / (W - 1) - 1.0;
      buf.illum_u[u] = static_cast<float>(A * (gx * x - 0.4 * x * x));
    }
    for (int v = 0; v < H; ++v) {
      const double y = 2.0 * v / (H - 1) - 1.0;
      buf.illum_v[v] = static_cast<float>(A * (gy * y - 0.4 * y * y + 0.4));
    }
  }
  const auto illum = [&](int u, int v) { return 1.0f + buf.illum_u[u] + buf.illum_v[v]; };

  const SceneGeometry geo(s, scene);
  buf.radiance.assign(npix, 0.0f);

  // 1. The scene under ambient light (clear view or calibration laser view).
  if (kind != ImageKind::kLaserScan) {
    const double scale = (kind == ImageKind::kClear ? 1.0 : im.laser_image_ambient) *
                         s.camera.clear_white_dn / s.board.white_reflectance;
    buf.corner_keys.resize(static_cast<std::size_t>(W1) * (H + 1));
    buf.corner_reflectance.resize(buf.corner_keys.size());
    for (int j = 0; j <= H; ++j) {
      for (int i = 0; i <= W; ++i) {
        const Eigen::Vector2d xy = cornerRay(i, j);
        const Hit h = geo.hit({xy.x(), xy.y(), 1.0});
        const std::size_t k = static_cast<std::size_t>(j) * W1 + i;
        buf.corner_keys[k] = h.key;
        buf.corner_reflectance[k] = static_cast<float>(h.reflectance);
      }
    }
    const int n = im.supersampling;
    for (int v = 0; v < H; ++v) {
      float* row = buf.radiance.data() + static_cast<std::size_t>(v) * W;
      for (int u = 0; u < W; ++u) {
        const std::size_t k00 = static_cast<std::size_t>(v) * W1 + u;
        const std::int32_t key = buf.corner_keys[k00];
        double rho;
        if (key == buf.corner_keys[k00 + 1] && key == buf.corner_keys[k00 + W1] &&
            key == buf.corner_keys[k00 + W1 + 1]) {
          rho = buf.corner_reflectance[k00];
        } else {
          ++st.supersampled_pixels;
          const double sum = sumOverSubpixels(
              [this](int i, int j) { return cornerRay(i, j); }, u, v, n,
              [&](const Eigen::Vector3d& ray) { return geo.hit(ray).reflectance; });
          rho = sum / (n * n);
        }
        row[u] = static_cast<float>(scale * rho * illum(u, v));
      }
    }
  } else {
    for (int v = 0; v < H; ++v) {
      float* row = buf.radiance.data() + static_cast<std::size_t>(v) * W;
      for (int u = 0; u < W; ++u) row[u] = static_cast<float>(im.scan_ambient_dn * illum(u, v));
    }
  }

  // 2. The laser stripe, only in the band of rows where the laser plane can meet the scene.
  if (kind != ImageKind::kClear) {
    const LaserSpec& L = s.laser;
    const Eigen::Vector3d nL = L.plane.normal_cam;
    const double dL = L.plane.distance_mm, sigma = L.thickness_sigma_mm;
    const auto range = stripeDepthRange(s, geo);
    buf.band_lo.assign(W, 0);
    buf.band_hi.assign(W, -1);
    if (range) {
      const double s_max = kStripeHalfWidthSigmas * sigma;
      // A pixel is in the band when its ray meets the laser plane at a depth within the range,
      // widened by the sheet's half width along the ray.
      const auto inBand = [&](int u, int v) {
        const Eigen::Vector2d xy = 0.25 * (cornerRay(u, v) + cornerRay(u + 1, v) +
                                           cornerRay(u, v + 1) + cornerRay(u + 1, v + 1));
        const double nr = nL.x() * xy.x() + nL.y() * xy.y() + nL.z();
        if (nr <= 1e-9) return false;
        const double tL = dL / nr, widen = s_max / nr + 1e-3 * tL;
        return tL >= range->first - widen && tL <= range->second + widen;
      };
      // Coarse scan every kStep rows (the band is at least ~10 rows wide: the sheet's half width
      // widens it), then exact ends row by row.
      constexpr int kMarginRows = 2;
      constexpr int kStep = 4;
      for (int u = 0; u < W; ++u) {
        int lo = H, hi = -1;
        for (int v = 0; v < H; v = (v + kStep < H || v == H - 1) ? v + kStep : H - 1) {
          if (inBand(u, v)) {
            lo = std::min(lo, v);
            hi = v;
          }
        }
        if (hi < 0) continue;
        while (lo > 0 && inBand(u, lo - 1)) --lo;
        while (hi < H - 1 && inBand(u, hi + 1)) ++hi;
        buf.band_lo[u] = std::max(0, lo - kMarginRows);
        buf.band_hi[u] = std::min(H - 1, hi + kMarginRows);
      }
      const bool speckle = !im.noise_free && L.speckle_contrast > 0;
      const double peak = L.peak_white_dn_at_250mm / s.board.white_reflectance;
      const double inv2s2 = 1.0 / (2.0 * sigma * sigma);
      constexpr int kSub = 2;  // 2 x 2 samples per pixel
      st.band_first_row = H;
      for (int u = 0; u < W; ++u) {
        if (buf.band_hi[u] < buf.band_lo[u]) continue;
        st.band_first_row = std::min(st.band_first_row, buf.band_lo[u]);
        st.band_last_row = std::max(st.band_last_row, buf.band_hi[u]);
        for (int v = buf.band_lo[u]; v <= buf.band_hi[u]; ++v) {
          const double sum =
              sumOverSubpixels([this](int i, int j) { return cornerRay(i, j); }, u, v, kSub,
                               [&](const Eigen::Vector3d& ray) {
                                 ++st.band_samples;
                                 const Hit h = geo.hit(ray);
                                 if (h.surface < 0) return 0.0;
                                 const Eigen::Vector3d p = h.t * ray;
                                 const double sd = nL.dot(p) - dL;
                                 if (std::abs(sd) > s_max) return 0.0;
                                 Eigen::Vector3d N = geo.patch(h.surface).normal;
                                 if (N.dot(p) > 0) N = -N;  // the face the camera sees
                                 const Eigen::Vector3d to_laser = L.origin_cam_mm - p;
                                 const double dist = to_laser.norm();
                                 const double cos_inc = N.dot(to_laser) / dist;
                                 if (cos_inc <= 0) return 0.0;  // lit from behind
                                 if (geo.blocked(p, L.origin_cam_mm, h.surface))
                                   return 0.0;  // shadow
                                 return peak * h.reflectance * cos_inc *
                                        (kReferenceDistanceMm / dist) * std::exp(-sd * sd * inv2s2);
                               });
          if (sum <= 0) continue;
          double value = sum / (kSub * kSub);
          if (speckle) value *= std::max(0.0, 1.0 + L.speckle_contrast * rng.normal());
          buf.radiance[static_cast<std::size_t>(v) * W + u] += static_cast<float>(value);
        }
      }
    }
  }

  // 3. Optical blur: the whole image, or for scan frames only the stripe's rows (the rest is a
  // smooth background that the blur leaves as it is).
  int blur_first = 0, blur_last = H - 1;
  if (kind == ImageKind::kLaserScan) {
    blur_first = std::max(0, st.band_first_row - 4);
    blur_last = std::min(H - 1, st.band_last_row + 4);
  }
  if (im.blur_sigma_px > 0 && blur_last >= blur_first) {
    buf.blurred.resize(npix);
    const cv::Mat src(H, W, CV_32F, buf.radiance.data());
    cv::Mat dst(H, W, CV_32F, buf.blurred.data());
    const cv::Range rows(blur_first, blur_last + 1);
    cv::GaussianBlur(src.rowRange(rows), dst.rowRange(rows), cv::Size(0, 0), im.blur_sigma_px,
                     im.blur_sigma_px, cv::BORDER_REFLECT);
    std::copy(buf.blurred.begin() + static_cast<std::ptrdiff_t>(blur_first) * W,
              buf.blurred.begin() + static_cast<std::ptrdiff_t>(blur_last + 1) * W,
              buf.radiance.begin() + static_cast<std::ptrdiff_t>(blur_first) * W);
  }

  // 4. Sensor: shot noise (variance signal / electrons_per_dn), read noise, 8-bit quantisation.
  if (out.width != W || out.height != H) out = GrayImage(W, H);
  const float inv_e = static_cast<float>(1.0 / im.electrons_per_dn);
  const float read2 = static_cast<float>(im.read_noise_dn * im.read_noise_dn);
  for (std::size_t k = 0; k < npix; ++k) {
    float x = buf.radiance[k];
    if (!im.noise_free) x += std::sqrt(std::max(0.0f, x) * inv_e + read2) * rng.fastNormal();
    out.pixels[k] = static_cast<std::uint8_t>(std::clamp(std::nearbyint(x), 0.0f, 255.0f));
  }
  if (stats) *stats = st;
}

}  // namespace lscan::sim
