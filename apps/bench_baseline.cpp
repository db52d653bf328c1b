#include "apps/bench_baseline.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace lscan::apps {

struct NaiveOpenCvPipeline::Impl {
  struct Slot {
    cv::Mat blurred;
    std::vector<cv::Point2f> pixels;
    std::vector<cv::Point2f> normalized;
    std::vector<int> columns;
    std::vector<Eigen::Vector3d> points;
  };
  calib::SensorModel model;
  NaiveBaselineOptions options;
  cv::Mat K;
  cv::Mat distortion;
  std::vector<Slot> slots;
};

NaiveOpenCvPipeline::NaiveOpenCvPipeline(const calib::SensorModel& model, int slots,
                                         const NaiveBaselineOptions& options)
    : impl_(std::make_unique<Impl>()) {
  assert(slots >= 1);
  impl_->model = model;
  impl_->options = options;
  const Eigen::Matrix3d K = model.camera.K();
  impl_->K = (cv::Mat_<double>(3, 3) << K(0, 0), K(0, 1), K(0, 2), K(1, 0), K(1, 1), K(1, 2),
              K(2, 0), K(2, 1), K(2, 2));
  const int n = model.camera.distortionCount();
  impl_->distortion = cv::Mat(1, n, CV_64F);
  for (int i = 0; i < n; ++i) impl_->distortion.at<double>(0, i) = model.camera.distortion[i];
  impl_->slots.resize(static_cast<std::size_t>(slots));
}

NaiveOpenCvPipeline::~NaiveOpenCvPipeline() = default;

const std::vector<Eigen::Vector3d>& NaiveOpenCvPipeline::points(int slot) const {
  return impl_->slots[static_cast<std::size_t>(slot)].points;
}

void NaiveOpenCvPipeline::process(const ImageView& image, const Eigen::Isometry3d& T_base_end,
                                  int slot) {
  Impl& m = *impl_;
  Impl::Slot& s = m.slots[static_cast<std::size_t>(slot)];
  const NaiveBaselineOptions& o = m.options;
  const cv::Mat raw(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.data),
                    static_cast<std::size_t>(image.stride_bytes));
  cv::GaussianBlur(raw, s.blurred, cv::Size(0, 0), o.blur_sigma_px);

  // Per column: the blurred maximum, then the centroid of the raw pixels around it.
  std::vector<double> rows(static_cast<std::size_t>(image.width),
                           std::numeric_limits<double>::quiet_NaN());
  for (int u = 0; u < image.width; ++u) {
    double max_value = 0.0;
    cv::Point max_at;
    cv::minMaxLoc(s.blurred.col(u), nullptr, &max_value, nullptr, &max_at);
    if (max_value < o.min_peak_intensity) continue;
    double sum_w = 0.0, sum_wv = 0.0;
    for (int v = std::max(0, max_at.y - o.centroid_half_window_px);
         v <= std::min(image.height - 1, max_at.y + o.centroid_half_window_px); ++v) {
      const double w = std::max(0.0, double(raw.at<std::uint8_t>(v, u)) - o.centroid_threshold);
      sum_w += w;
      sum_wv += w * v;
    }
    if (sum_w > 0.0) rows[static_cast<std::size_t>(u)] = sum_wv / sum_w;
  }

  // Continuity: the median of the neighbours' rows.
  s.pixels.clear();
  s.columns.clear();
  std::vector<double> window;
  for (int u = 0; u < image.width; ++u) {
    const double v = rows[static_cast<std::size_t>(u)];
    if (std::isnan(v)) continue;
    window.clear();
    for (int j = std::max(0, u - o.continuity_radius);
         j <= std::min(image.width - 1, u + o.continuity_radius); ++j) {
      if (j != u && !std::isnan(rows[static_cast<std::size_t>(j)]))
        window.push_back(rows[static_cast<std::size_t>(j)]);
    }
    if (window.size() >= 2) {
      std::nth_element(window.begin(), window.begin() + window.size() / 2, window.end());
      if (std::abs(v - window[window.size() / 2]) > o.max_deviation_px) continue;
    }
    s.pixels.emplace_back(static_cast<float>(u), static_cast<float>(v));
    s.columns.push_back(u);
  }

  // Triangulation: undistortion by OpenCV, then the ray-plane intersection per point.
  s.points.clear();
  if (s.pixels.empty()) return;
  cv::undistortPoints(s.pixels, s.normalized, m.K, m.distortion);
  const Eigen::Isometry3d T_base_cam = T_base_end * m.model.T_end_cam;
  const Eigen::Vector3d& n = m.model.laser_plane.normal_cam;
  const double d = m.model.laser_plane.distance_mm;
  for (const cv::Point2f& xy : s.normalized) {
    const Eigen::Vector3d ray(xy.x, xy.y, 1.0);
    const double n_dot_r = n.dot(ray);
    if (std::abs(n_dot_r) < 1e-9) continue;
    const Eigen::Vector3d p_cam = ray * (d / n_dot_r);
    if (p_cam.z() <= 0.0) continue;
    s.points.push_back(T_base_cam * p_cam);
  }
}

}  // namespace lscan::apps
