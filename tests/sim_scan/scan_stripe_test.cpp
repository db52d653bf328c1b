// The scan renderer's stripe against hand-built scenes of known geometry (camera frame = base
// frame): a plate between the emitter and the platform casts a shadow the camera sees (dark), and
// the stripe's width across a column follows the surface's tilt as the geometry predicts
// (computed here by intersecting the camera's pixel rays with the surface, not by the renderer).
#include <gtest/gtest.h>

#include <cmath>
#include <optional>

#include "calib/camera_model.hpp"
#include "sim/laser_sheet.hpp"
#include "sim/scan_generator.hpp"

namespace lscan::sim {
namespace {

Scenario stripeOnly() {
  Scenario s = defaultScenario();
  s.imaging.noise_free = true;
  s.imaging.scan_ambient_dn = 0.0;
  return s;
}

/// A quad (two triangles) with its front face (counter-clockwise, outward normal) toward the
/// camera at the origin.
void addQuadFacingCamera(Mesh& m, const Eigen::Vector3d& centre, const Eigen::Vector3d& half_a,
                         const Eigen::Vector3d& half_b, SurfaceMaterial material) {
  Eigen::Vector3d a = half_a;
  if (half_a.cross(half_b).dot(centre) > 0) a = -a;  // outward normal must point at the camera
  const int k = static_cast<int>(m.vertices_mm.size());
  m.vertices_mm.push_back(centre - a - half_b);
  m.vertices_mm.push_back(centre + a - half_b);
  m.vertices_mm.push_back(centre + a + half_b);
  m.vertices_mm.push_back(centre - a + half_b);
  m.faces.push_back({k, k + 1, k + 2});
  m.faces.push_back({k, k + 2, k + 3});
  m.materials.push_back(material);
  m.materials.push_back(material);
}

/// The platform facing the camera at depth z (its z axis toward the camera).
Eigen::Isometry3d platformAt(double z_mm) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  T.translation() = Eigen::Vector3d(0, 0, z_mm);
  return T;
}

/// Camera y of the laser plane at depth z and x = 0.
double sheetY(const Scenario& s, double z) {
  const auto& L = s.laser.plane;
  return (L.distance_mm - L.normal_cam.z() * z) / L.normal_cam.y();
}

long columnSum(const GrayImage& im, int u, int v0, int v1) {
  long sum = 0;
  for (int v = std::max(0, v0); v <= std::min(im.height - 1, v1); ++v) {
    sum += im.pixels[static_cast<std::size_t>(v) * im.width + u];
  }
  return sum;
}

TEST(ScanStripe, APlateBetweenEmitterAndPlatformShadowsWhatTheCameraSees) {
  // Emitter at camera y = -31.8 mm, the sheet reaching y = 30.9 mm on the platform 330 mm away. A
  // plate at z = 300 mm spanning y = 18..27 mm (x < 0) stops the sheet (at y = 25.2 mm there)
  // before it reaches the platform, while the camera's ray to the platform's stripe passes the
  // plate at y = 28.1 mm: the stripe there is in view but unlit.
  const Scenario s = stripeOnly();
  const double z_platform = 330.0, z_plate = 300.0;
  const double y_platform = sheetY(s, z_platform), y_plate = sheetY(s, z_plate);
  const double y_ray_at_plate = y_platform * z_plate / z_platform;
  ASSERT_GT(y_plate, 18.0);
  ASSERT_LT(y_plate, 27.0);
  ASSERT_GT(y_ray_at_plate, 27.5);  // the camera sees past the plate's edge
  Mesh plate;
  addQuadFacingCamera(plate, {-100.0, 22.5, z_plate}, {100.0, 0.0, 0.0}, {0.0, 4.5, 0.0},
                      SurfaceMaterial::kHousing);
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  const ScanRenderer with(s, s.scan, plate, I, platformAt(z_platform));
  const ScanRenderer without(s, s.scan, Mesh{}, I, platformAt(z_platform));
  GrayImage a, b;
  std::vector<StripeSample> drawn;
  with.render(I, 1, a, &drawn);
  without.render(I, 1, b);

  const calib::CameraModel& cam = s.camera.model;
  const int u_shadow = 300, u_lit = 1000;  // x < 0 and x > 0 on the platform
  for (int u : {u_shadow, u_lit}) {
    const double x = (u - cam.cx) / cam.fx * z_platform;
    const auto uv = calib::project(cam, {x, y_platform, z_platform});
    ASSERT_TRUE(uv);
    const int v = static_cast<int>(std::lround(uv->y()));
    EXPECT_GT(columnSum(b, u, v - 6, v + 6), 100) << "u " << u;  // lit without the plate
    if (u == u_shadow) {
      EXPECT_EQ(columnSum(a, u, v - 6, v + 6), 0) << "shadowed platform stripe is drawn";
    } else {
      EXPECT_EQ(columnSum(a, u, v - 6, v + 6), columnSum(b, u, v - 6, v + 6));
    }
  }
  // No platform sample is drawn where the plate shadows it; the plate's own stripe is.
  int on_plate = 0;
  for (const StripeSample& d : drawn) {
    if (d.material == SurfaceMaterial::kPlatform) {
      EXPECT_GT(d.p_cam_mm.x(), -1e-6) << "at u " << d.u;
    } else {
      ++on_plate;
      EXPECT_NEAR(d.p_cam_mm.z(), z_plate, 1e-6);
    }
  }
  EXPECT_GT(on_plate, 300);
}

/// The stripe's spread (standard deviation, px) along column u: brightness-weighted second
/// moment about the centre, within +-window rows of the peak.
double columnSpread(const GrayImage& im, int u, int window) {
  int best = 0;
  for (int v = 1; v < im.height; ++v) {
    if (im.pixels[v * im.width + u] > im.pixels[best * im.width + u]) best = v;
  }
  double sw = 0, swv = 0, swvv = 0;
  for (int v = std::max(0, best - window); v <= std::min(im.height - 1, best + window); ++v) {
    const double w = im.pixels[v * im.width + u];
    sw += w;
    swv += w * v;
    swvv += w * v * v;
  }
  const double mean = swv / sw;
  return std::sqrt(swvv / sw - mean * mean);
}

/// The expected spread along column u of the stripe on the plane N . p = d: the signed distance
/// to the laser plane of the surface point seen by the ray of pixel (u, v), differentiated in v,
/// gives sigma_px = sigma_sheet / |d s / d v|.
std::optional<double> expectedSpread(const Scenario& s, const Eigen::Vector3d& N, double d,
                                     double u, double v) {
  const auto& L = s.laser.plane;
  const auto sAt = [&](double vv) -> std::optional<std::pair<double, double>> {
    const auto ray = calib::unprojectRay(s.camera.model, {u, vv});
    if (!ray) return std::nullopt;
    const Eigen::Vector3d p = *ray * (d / N.dot(*ray));
    return std::make_pair(L.normal_cam.dot(p) - L.distance_mm, (p - s.laser.origin_cam_mm).norm());
  };
  const auto lo = sAt(v - 0.5), hi = sAt(v + 0.5), mid = sAt(v);
  if (!lo || !hi || !mid) return std::nullopt;
  return sheetSigmaMm(s.laser, mid->second) / std::abs(hi->first - lo->first);
}

TEST(ScanStripe, WidthAcrossAColumnFollowsTheSurfaceTilt) {
  // A facet on the laser plane at 300 mm, turned about the camera x axis by -50, 0 and +50 deg;
  // no blur so that the width is the footprint of the sheet alone.
  Scenario s = stripeOnly();
  s.imaging.blur_sigma_px = 0.0;
  s.laser.thickness_sigma_mm = 0.3;  // ~2.5 px: well resolved by 8-bit samples
  s.scan.housing_reflectance = 0.5;
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  const double z = 300.0;
  const Eigen::Vector3d centre(0.0, sheetY(s, z), z);
  double spreads[3];
  const double tilts_deg[3] = {-50.0, 0.0, 50.0};
  for (int k = 0; k < 3; ++k) {
    const double a = tilts_deg[k] * 3.141592653589793 / 180.0;
    const Eigen::Vector3d along_y(0.0, std::cos(a), std::sin(a));  // in-surface, across x
    Mesh facet;
    addQuadFacingCamera(facet, centre, {60.0, 0.0, 0.0}, 15.0 * along_y, SurfaceMaterial::kHousing);
    const Eigen::Vector3d N = Eigen::Vector3d::UnitX().cross(along_y).normalized();
    const ScanRenderer r(s, s.scan, facet, I, platformAt(-500.0));  // platform behind the camera
    GrayImage im;
    std::vector<StripeSample> drawn;
    r.render(I, 1, im, &drawn);
    ASSERT_GT(drawn.size(), 500u);
    double sum_ratio = 0.0;
    int n = 0;
    for (const StripeSample& d : drawn) {
      const int u = static_cast<int>(std::lround(d.u));
      if (!d.per_column || u % 50 != 0) continue;
      const auto expected = expectedSpread(s, N, N.dot(centre), u, d.v);
      ASSERT_TRUE(expected);
      // Pixels integrate the profile over their height: variance + 1/12 px^2.
      const double measured = columnSpread(im, u, static_cast<int>(5.0 * *expected) + 2);
      const double predicted = std::sqrt(*expected * *expected + 1.0 / 12.0);
      EXPECT_NEAR(measured / predicted, 1.0, 0.03) << "tilt " << tilts_deg[k] << " u " << u;
      sum_ratio += measured;
      ++n;
    }
    ASSERT_GT(n, 10);
    spreads[k] = sum_ratio / n;
  }
  // The tilts change the width by more than twice the 3 % tolerance: a width that ignored the
  // tilt would fail above.
  EXPECT_GT(std::abs(spreads[0] / spreads[1] - 1.0), 0.07);
  EXPECT_GT(std::abs(spreads[2] / spreads[1] - 1.0), 0.07);
}

}  // namespace
}  // namespace lscan::sim
