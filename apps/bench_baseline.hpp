#pragma once
/// The naive OpenCV implementation of the frame pipeline that `lscan bench` measures lscan
/// against: what a first version with OpenCV would do, stage for stage, per frame:
///   cv::GaussianBlur of the whole frame (sigma = blur_sigma_px), cv::minMaxLoc on every column of
///   the blurred image, the gray centroid of the raw pixels in a window around that peak, an
///   intensity gate and a median continuity gate along the profile, cv::undistortPoints for the
///   frame's stripe pixels, then per point the ray-plane intersection (eq. 15) and the move to the
///   base frame (eq. 2). Per-column stripes (the default scan axis) only.
/// Each slot owns its buffers; different slots may process frames concurrently.

#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "calib/image.hpp"
#include "calib/sensor_model.hpp"

namespace lscan::apps {

struct NaiveBaselineOptions {
  double blur_sigma_px = 1.5;         ///< as lscan's Steger smoothing
  int min_peak_intensity = 40;        ///< on the blurred column maximum
  int centroid_half_window_px = 7;    ///< centroid over peak +- this
  int centroid_threshold = 20;        ///< weights I - threshold
  int continuity_radius = 10;         ///< neighbours each side for the median
  double max_deviation_px = 3.0;      ///< allowed distance from the median
};

class NaiveOpenCvPipeline {
 public:
  NaiveOpenCvPipeline(const calib::SensorModel& model, int slots,
                      const NaiveBaselineOptions& options = {});
  ~NaiveOpenCvPipeline();
  NaiveOpenCvPipeline(const NaiveOpenCvPipeline&) = delete;
  NaiveOpenCvPipeline& operator=(const NaiveOpenCvPipeline&) = delete;

  /// The base-frame points (mm) of one frame into slot `slot`'s buffer (replacing its contents).
  /// Precondition: the image has the camera's size; 0 <= slot < slots.
  void process(const ImageView& image, const Eigen::Isometry3d& T_base_end, int slot);
  /// The points of the last frame processed in `slot`.
  const std::vector<Eigen::Vector3d>& points(int slot) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lscan::apps
