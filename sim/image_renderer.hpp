#pragma once
/// Renders the twin's camera images: the scene (board, platform) seen through the full camera
/// model, the laser stripe where the laser plane meets it, optical blur and sensor noise.
///
/// Board texture: the rays of every pixel corner are undistorted once (a table built in the
/// constructor) and mapped onto the scene's planes (a homography per plane). The image is done in
/// blocks of 8 x 8 pixels: a block whose region lies on one key (one square, the margin, the
/// platform, nothing) takes its reflectance; in the others each pixel whose corners do not all
/// fall on one key is supersampled n x n (ImagingSpec::supersampling).
/// Laser stripe: a Gaussian sheet (sim/laser_sheet.hpp) lighting each surface point by its
/// irradiance times reflectance times the cosine of incidence; shadowed where the emitter cannot
/// see the point; evaluated 2 x 2 per pixel only in the band of rows the stripe can occupy.
/// Same inputs and seed, same pixels.

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "calib/image.hpp"
#include "sim/scenario.hpp"

namespace lscan::sim {

/// Everything in one view, in the camera frame (mm).
struct SceneView {
  bool board_present = true;
  Eigen::Isometry3d T_cam_target = Eigen::Isometry3d::Identity();
  bool platform_present = true;
  /// The platform's top surface: origin at its centre, z normal pointing up (toward the camera).
  Eigen::Isometry3d T_cam_platform = Eigen::Isometry3d::Identity();
};

enum class ImageKind {
  kClear,             ///< laser off, filter out: the board image of a calibration view
  kLaserCalibration,  ///< laser on, filter out: the scene under ambient light plus the stripe
  kLaserScan,         ///< laser on, filter and dimmer in: the stripe on a faint, even background
};

/// What one render did (for tests and the timing report).
struct RenderStats {
  int band_first_row = 0;  ///< rows the stripe could occupy (empty when first > last)
  int band_last_row = -1;
  long band_samples = 0;  ///< stripe samples evaluated
  long supersampled_pixels = 0;
};

/// Scratch memory reused across renders (no per-frame allocation after the first).
struct RenderBuffers {
  std::vector<float> radiance;
  std::vector<float> blurred;
  std::vector<std::int32_t> corner_keys;  ///< one block's corner keys
  std::vector<int> band_lo, band_hi;
  std::vector<float> corner_sd;  ///< two corner columns: distance to the laser plane
  std::vector<std::int8_t> corner_surface;
  std::vector<int> corner_column;
  std::vector<float> illum_u, illum_v;
};

class ImageRenderer {
 public:
  /// Builds the undistorted pixel-corner ray table (about 0.3 s for 1280 x 1024; uses TBB).
  explicit ImageRenderer(const Scenario& scenario);

  const Scenario& scenario() const { return scenario_; }

  /// Renders one image; `seed` drives the illumination gradient, speckle and sensor noise.
  GrayImage render(const SceneView& scene, ImageKind kind, std::uint64_t seed,
                   RenderStats* stats = nullptr) const;
  /// The same into caller-owned memory (`out` is resized once).
  void renderInto(const SceneView& scene, ImageKind kind, std::uint64_t seed,
                  RenderBuffers& buffers, GrayImage& out, RenderStats* stats = nullptr) const;

  /// Undistorted normalised coordinates of pixel corner (i - 0.5, j - 0.5), 0 <= i <= width,
  /// 0 <= j <= height.
  Eigen::Vector2d cornerRay(int i, int j) const {
    const std::size_t k = 2 * (static_cast<std::size_t>(j) * (width_ + 1) + i);
    return {corner_xy_[k], corner_xy_[k + 1]};
  }

 private:
  Scenario scenario_;
  int width_;
  int height_;
  std::vector<double> corner_xy_;
};

}  // namespace lscan::sim
