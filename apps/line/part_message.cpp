#include "apps/line/part_message.hpp"

#include <cstdio>
#include <fstream>

#include "apps/cli_common.hpp"
#include "apps/pose_uncertainty.hpp"
#include "calib/pose.hpp"

namespace lscan::apps {
namespace {

std::string quoted(const std::string& s) { return "\"" + jsonEscape(s) + "\""; }

}  // namespace

PartRecord partRecordOf(const PartReport& report, const PartContext& context,
                        std::int64_t logged_unix_ns) {
  PartRecord r;
  r.cell_id = context.cell_id;
  r.run = context.run;
  r.part = report.part;
  r.logged_unix_ns = logged_unix_ns;
  r.status = report.pose.registered ? "ok" : "not_registered";
  r.reason = report.pose.reason;
  r.registration = report.registration;
  r.t_first_ns = report.t_first_ns;
  r.t_last_ns = report.t_last_ns;
  r.frames = report.frames;
  r.points = report.points;
  r.has_pose = report.pose.registered;
  if (r.has_pose) {
    const Eigen::Vector3d t = report.pose.T_base_object.translation();
    const Eigen::Vector3d e = eulerZyxFromRotation(report.pose.T_base_object.linear());
    for (int i = 0; i < 3; ++i) {
      r.translation_mm[static_cast<std::size_t>(i)] = t[i];
      r.euler_zyx_deg[static_cast<std::size_t>(i)] = radToDeg(e[i]);
    }
  }
  r.fitness = report.pose.icp.fitness;
  r.rmse_mm = report.pose.icp.inlier_rmse_mm;
  r.latency_ms = report.latency_ms;
  r.report_json = partReportJson(report);
  r.calibration_id = context.calibration_id;
  r.calibration_checksum = context.calibration_checksum;
  r.config_checksum = context.config_checksum;
  r.lscan_version = context.lscan_version;
  r.cloud_path = report.cloud_path;
  r.has_covariance = r.has_pose && report.covariance && report.covariance->valid;
  if (r.has_covariance) {
    const Eigen::Matrix<double, 6, 1> sigma = edgeSigmas(*report.covariance);
    for (int i = 0; i < 36; ++i)
      r.covariance[static_cast<std::size_t>(i)] = report.covariance->covariance(i / 6, i % 6);
    for (int i = 0; i < 6; ++i) r.sigma[static_cast<std::size_t>(i)] = sigma(i);
  }
  return r;
}

std::string partKey(const PartRecord& r) {
  return r.cell_id + "/" + std::to_string(r.run) + "/" + std::to_string(r.part);
}

std::string partMessageJson(const PartRecord& r) {
  std::string s = std::string("{\"schema\": \"") + kPartMessageSchema + "\"";
  s += ", \"key\": " + quoted(partKey(r));
  s += ", \"seq\": " + std::to_string(r.seq);
  s += ", \"cell_id\": " + quoted(r.cell_id);
  s += ", \"run\": " + std::to_string(r.run);
  s += ", \"part\": " + std::to_string(r.part);
  s += ", \"logged_unix_ns\": " + std::to_string(r.logged_unix_ns);
  s += ", \"calibration_id\": " + quoted(r.calibration_id);
  s += ", \"calibration_checksum\": " + quoted(r.calibration_checksum);
  s += ", \"config_checksum\": " + quoted(r.config_checksum);
  s += ", \"lscan_version\": " + quoted(r.lscan_version);
  s += ", \"cloud_path\": " + (r.cloud_path.empty() ? std::string("null") : quoted(r.cloud_path));
  s += ", \"sigma\": ";
  if (r.has_covariance) {
    static const char* kNames[6] = {"tx_mm", "ty_mm", "tz_mm", "rx_deg", "ry_deg", "rz_deg"};
    char buf[32];
    for (std::size_t i = 0; i < 6; ++i) {
      std::snprintf(buf, sizeof buf, "%.17g", r.sigma[i]);
      s += std::string(i ? ", \"" : "{\"") + kNames[i] + "\": " + buf;
    }
    s += "}";
  } else {
    s += "null";
  }
  s += ", \"report\": " + r.report_json + "}";
  return s;
}

std::string fileChecksum(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "";
  std::uint64_t h = 14695981039346656037ULL;
  char buf[65536];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    for (std::streamsize i = 0; i < in.gcount(); ++i) {
      h ^= static_cast<unsigned char>(buf[i]);
      h *= 1099511628211ULL;
    }
  }
  char out[17];
  std::snprintf(out, sizeof out, "%016llx", static_cast<unsigned long long>(h));
  return out;
}

}  // namespace lscan::apps
