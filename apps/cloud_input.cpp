// PCL is the adapter for cloud files here (the edge); nothing below apps/ sees a PCL type.
#include "apps/cloud_input.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>
#include <system_error>

#include "calib/input_error.hpp"

namespace lscan::apps {

CloudInput readCloudInput(const std::filesystem::path& path, const CloudInputOptions& options) {
  const std::string file = path.string();
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext != ".pcd" && ext != ".ply") {
    throw InputError(file, 0, "", "unknown cloud format '" + ext + "' (use .pcd or .ply)");
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError(file, 0, "", "file not found");
  if (std::filesystem::file_size(path, ec) == 0) throw InputError(file, 0, "", "the file is empty");

  // PCL reports its own errors on stderr; the one line below says what went wrong instead.
  const pcl::console::VERBOSITY_LEVEL verbosity = pcl::console::getVerbosityLevel();
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int status = -1;
  if (ext == ".pcd") {
    pcl::PCDReader reader;
    int version = 0;
    status = reader.read(file, blob, origin, orientation, version);
  } else {
    pcl::PLYReader reader;
    int version = 0;
    status = reader.read(file, blob, origin, orientation, version);
  }
  pcl::console::setVerbosityLevel(verbosity);
  if (status < 0) {
    throw InputError(file, 0, "",
                     std::string("not a readable ") + (ext == ".pcd" ? "PCD" : "PLY") +
                         " file (bad header, truncated data or unsupported layout)");
  }
  for (const char* name : {"x", "y", "z"}) {
    const bool found = std::any_of(blob.fields.begin(), blob.fields.end(),
                                   [&](const pcl::PCLPointField& f) { return f.name == name; });
    if (!found) throw InputError(file, 0, name, "the cloud has no field '" + std::string(name) + "'");
  }
  pcl::PointCloud<pcl::PointXYZ> cloud;
  pcl::fromPCLPointCloud2(blob, cloud);

  CloudInput input;
  input.points_in_file = cloud.size();
  input.points_mm.reserve(cloud.size());
  for (const pcl::PointXYZ& p : cloud) {
    const Eigen::Vector3d q = p.getVector3fMap().cast<double>();
    if (q.allFinite()) {
      input.points_mm.push_back(q);
    } else {
      ++input.non_finite_dropped;
    }
  }
  if (input.points_in_file == 0) throw InputError(file, 0, "", "the cloud has no points");
  if (static_cast<double>(input.non_finite_dropped) >
      options.max_non_finite_share * static_cast<double>(input.points_in_file)) {
    throw InputError(file, 0, "",
                     std::to_string(input.non_finite_dropped) + " of " +
                         std::to_string(input.points_in_file) +
                         " points are NaN or infinite (more than " +
                         std::to_string(static_cast<int>(100 * options.max_non_finite_share)) +
                         " %)");
  }
  if (input.points_mm.size() < options.min_points) {
    throw InputError(file, 0, "",
                     "only " + std::to_string(input.points_mm.size()) +
                         " finite points (at least " + std::to_string(options.min_points) +
                         " needed)");
  }
  return input;
}

}  // namespace lscan::apps
