#include "apps/experiment/cloud_render.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string_view>
#include <vector>

#include "apps/report/html.hpp"
#include "calib/input_error.hpp"

namespace lscan::experiment {
namespace {

/// An orthographic view: image axes (right, down) and the viewing direction (into the screen).
struct View {
  const char* name;
  Eigen::Vector3d right, down, forward;
};

constexpr int kHeaderPx = 28;

}  // namespace

void writeRegisteredCloudImage(const std::filesystem::path& path,
                               const registration::TriangleMesh& mesh,
                               std::span<const Eigen::Vector3d> points_object_mm,
                               std::span<const double> distances_mm,
                               const CloudRenderOptions& options) {
  if (distances_mm.size() != points_object_mm.size()) {
    throw InputError(path.string(), 0, "", "points and distances differ in size");
  }
  const View views[2] = {
      {"top (looking down -z)", Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitY(),
       -Eigen::Vector3d::UnitZ()},
      {"front (looking along +y)", Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitZ(),
       Eigen::Vector3d::UnitY()},
  };
  const int panel = std::max(64, options.panel_px);
  cv::Mat image(panel + kHeaderPx, 2 * panel, CV_8UC3, cv::Scalar(255, 255, 255));
  const registration::BoundingBox box = registration::boundingBox(mesh);
  const Eigen::Vector3d centre = 0.5 * (box.min_mm + box.max_mm);
  const double scale = 0.85 * panel / std::max(box.diagonal_mm(), 1e-9);  // px per mm
  const Eigen::Vector3d light = Eigen::Vector3d(0.3, -0.4, 1.0).normalized();

  for (int k = 0; k < 2; ++k) {
    const View& v = views[k];
    const cv::Point2d origin(k * panel + panel / 2.0, kHeaderPx + panel / 2.0);
    auto toPixel = [&](const Eigen::Vector3d& p) {
      const Eigen::Vector3d q = p - centre;
      return cv::Point2d(origin.x + scale * q.dot(v.right), origin.y + scale * q.dot(v.down));
    };
    // Model: front faces, far to near (painter's algorithm), grey shaded.
    std::vector<int> order(mesh.faces.size());
    std::iota(order.begin(), order.end(), 0);
    std::vector<double> depth(mesh.faces.size());
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
      const auto& idx = mesh.faces[f];
      depth[f] = (mesh.vertices_mm[idx[0]] + mesh.vertices_mm[idx[1]] + mesh.vertices_mm[idx[2]])
                     .dot(v.forward) / 3.0;
    }
    std::sort(order.begin(), order.end(), [&](int a, int b) { return depth[a] > depth[b]; });
    for (const int f : order) {
      const Eigen::Vector3d n = registration::faceNormal(mesh, f);
      if (n.dot(v.forward) >= 0.0) continue;  // back face
      const auto& idx = mesh.faces[f];
      cv::Point poly[3];
      for (int c = 0; c < 3; ++c) {
        const cv::Point2d p = toPixel(mesh.vertices_mm[idx[c]]);
        poly[c] = cv::Point(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
      }
      const double shade = 150.0 + 80.0 * std::max(0.0, n.dot(light));
      cv::fillConvexPoly(image, poly, 3, cv::Scalar(shade, shade, shade), cv::LINE_AA);
    }
    // Scan points, subsampled to at most ~20000 per panel, nearest last.
    const std::size_t step = std::max<std::size_t>(1, points_object_mm.size() / 20000);
    std::vector<std::size_t> points;
    for (std::size_t i = 0; i < points_object_mm.size(); i += step) points.push_back(i);
    std::sort(points.begin(), points.end(), [&](std::size_t a, std::size_t b) {
      return points_object_mm[a].dot(v.forward) > points_object_mm[b].dot(v.forward);
    });
    for (const std::size_t i : points) {
      const double d = distances_mm[i];
      const double t =
          std::isfinite(d) ? std::clamp(d / std::max(options.max_distance_mm, 1e-9), 0.0, 1.0)
                           : 1.0;
      const cv::Scalar colour(0, 200.0 * (1.0 - t), 60.0 + 195.0 * t);  // BGR: green -> red
      const cv::Point2d p = toPixel(points_object_mm[i]);
      cv::circle(image, cv::Point(static_cast<int>(std::lround(p.x)),
                                  static_cast<int>(std::lround(p.y))),
                 options.point_radius_px, colour, cv::FILLED);
    }
    cv::putText(image, v.name, cv::Point(k * panel + 8, kHeaderPx + 18), cv::FONT_HERSHEY_SIMPLEX,
                0.45, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
  }
  cv::line(image, cv::Point(panel, kHeaderPx), cv::Point(panel, panel + kHeaderPx),
           cv::Scalar(200, 200, 200));
  cv::putText(image, options.title, cv::Point(8, 19), cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  std::vector<uchar> png;
  if (!cv::imencode(".png", image, png)) {
    throw InputError(path.string(), 0, "", "PNG encoding failed");
  }
  report::writeReportFile(
      path.string(), std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

}  // namespace lscan::experiment
