#include "apps/experiment/pose_report.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "apps/cli_common.hpp"
#include "apps/experiment/paper_figures.hpp"
#include "apps/report/plot.hpp"
#include "calib/pose.hpp"

namespace lscan::experiment {
namespace {

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

std::string jsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

std::string jsonVector(const Eigen::Vector3d& v, double scale = 1.0) {
  return "[" + jsonNumber(v.x() * scale) + ", " + jsonNumber(v.y() * scale) + ", " +
         jsonNumber(v.z() * scale) + "]";
}

std::string jsonMatrix(const Eigen::Isometry3d& T) {
  std::string s = "[";
  const Eigen::Matrix4d M = T.matrix();
  for (int i = 0; i < 16; ++i) s += (i ? ", " : "") + jsonNumber(M(i / 4, i % 4));
  return s + "]";
}

}  // namespace

void printPoseExperiment(const PoseExperimentResult& r, std::ostream& out) {
  out << "positions (platform turned " << r.positions.size() << " times):\n";
  for (const PositionMeasurement& p : r.positions) {
    out << "  " << p.position << ": platform " << fmt("%6.1f", radToDeg(p.platform_angle_rad))
        << " deg, " << p.frames << " frames, " << p.cloud_points << " points, "
        << p.measurement.points_used << " above the platform";
    if (p.registered) {
      const PoseDifference d = poseDifference(p.T_base_object, p.T_base_object_true);
      const registration::IcpResult& icp = p.measurement.icp;
      out << "; fitness " << fmt("%.3f", icp.fitness) << ", RMSE "
          << fmt("%.3f", icp.inlier_rmse_mm) << " mm, absolute error "
          << fmt("%.3f", d.translation_mm) << " mm / " << fmt("%.4f", radToDeg(d.rotation_rad))
          << " deg";
    } else {
      out << "; NOT REGISTERED: " << p.reason;
    }
    out << " (scan " << fmt("%.2f", p.scan_seconds) << " s, registration "
        << fmt("%.2f", p.registration_seconds) << " s)\n";
  }
  out << "relative transforms (consecutive positions), errors against truth:\n";
  for (const RelativeTrial& t : r.trials) {
    const registration::RelativePoseError& e = t.error;
    out << "  " << t.position_a << "->" << t.position_b << ": Trans X/Y/Z/E "
        << fmt("%+.4f", e.translation_mm.x()) << " " << fmt("%+.4f", e.translation_mm.y()) << " "
        << fmt("%+.4f", e.translation_mm.z()) << " " << fmt("%.4f", e.translation_norm_mm)
        << " mm, Rot X/Y/Z " << fmt("%+.5f", radToDeg(e.rotation_zyx_rad.x())) << " "
        << fmt("%+.5f", radToDeg(e.rotation_zyx_rad.y())) << " "
        << fmt("%+.5f", radToDeg(e.rotation_zyx_rad.z())) << " deg\n";
  }
  const registration::RelativePoseErrorSummary& s = r.summary;
  out << "Table III (mean |translation error|, mm; " << s.trials << " of " << r.trials_requested
      << " trials)\n";
  out << "             Trans-X   Trans-Y   Trans-Z   Trans-E\n";
  out << "  paper   " << fmt("%10.3f", paper::kTransXMm) << fmt("%10.3f", paper::kTransYMm)
      << fmt("%10.3f", paper::kTransZMm) << fmt("%10.3f", paper::kTransEMm) << "\n";
  out << "  lscan   " << fmt("%10.4f", s.mean_abs_translation_mm.x())
      << fmt("%10.4f", s.mean_abs_translation_mm.y())
      << fmt("%10.4f", s.mean_abs_translation_mm.z())
      << fmt("%10.4f", s.mean_translation_norm_mm) << "   (max Trans-E "
      << fmt("%.4f", s.max_translation_norm_mm) << ")\n";
  out << "  truth        0         0         0         0\n";
  out << "Table IV (mean |rotation error|, Z-Y-X Euler, deg)\n";
  out << "               Rot-X     Rot-Y     Rot-Z\n";
  out << "  paper   " << fmt("%10.3f", paper::kRotXDeg) << fmt("%10.3f", paper::kRotYDeg)
      << fmt("%10.3f", paper::kRotZDeg) << "\n";
  out << "  lscan   " << fmt("%10.5f", radToDeg(s.mean_abs_rotation_zyx_rad.x()))
      << fmt("%10.5f", radToDeg(s.mean_abs_rotation_zyx_rad.y()))
      << fmt("%10.5f", radToDeg(s.mean_abs_rotation_zyx_rad.z())) << "   (max angle "
      << fmt("%.5f", radToDeg(s.max_rotation_angle_rad)) << ")\n";
  out << "  truth        0         0         0\n";
  out << "absolute T_base_object error (registered positions): mean "
      << fmt("%.4f", r.mean_absolute_translation_mm) << " mm / "
      << fmt("%.5f", radToDeg(r.mean_absolute_rotation_rad)) << " deg, max "
      << fmt("%.4f", r.max_absolute_translation_mm) << " mm / "
      << fmt("%.5f", radToDeg(r.max_absolute_rotation_rad)) << " deg\n";
  if (!r.complete) out << "INCOMPLETE: " << r.reason << "\n";
  out << "time: " << fmt("%.2f", r.seconds) << " s\n";
}

std::string poseExperimentJson(const PoseExperimentResult& r) {
  std::ostringstream j;
  j << "{\"complete\": " << (r.complete ? "true" : "false") << ", \"reason\": \""
    << apps::jsonEscape(r.reason) << "\", \"seconds\": " << jsonNumber(r.seconds)
    << ", \"trials_requested\": " << r.trials_requested << ", \"positions\": [";
  for (std::size_t i = 0; i < r.positions.size(); ++i) {
    const PositionMeasurement& p = r.positions[i];
    const registration::IcpResult& icp = p.measurement.icp;
    j << (i ? ", " : "") << "{\"position\": " << p.position
      << ", \"platform_angle_deg\": " << jsonNumber(radToDeg(p.platform_angle_rad))
      << ", \"registered\": " << (p.registered ? "true" : "false") << ", \"reason\": \""
      << apps::jsonEscape(p.reason) << "\", \"frames\": " << p.frames
      << ", \"cloud_points\": " << p.cloud_points
      << ", \"object_points\": " << p.measurement.points_used
      << ", \"fitness\": " << jsonNumber(icp.fitness)
      << ", \"inlier_rmse_mm\": " << jsonNumber(icp.inlier_rmse_mm)
      << ", \"icp_iterations\": " << icp.iterations
      << ", \"T_base_object_true\": " << jsonMatrix(p.T_base_object_true);
    if (p.registered) {
      const PoseDifference d = poseDifference(p.T_base_object, p.T_base_object_true);
      j << ", \"T_base_object\": " << jsonMatrix(p.T_base_object)
        << ", \"absolute_translation_error_mm\": " << jsonNumber(d.translation_mm)
        << ", \"absolute_rotation_error_deg\": " << jsonNumber(radToDeg(d.rotation_rad));
    }
    j << ", \"scan_seconds\": " << jsonNumber(p.scan_seconds)
      << ", \"registration_seconds\": " << jsonNumber(p.registration_seconds) << ", \"cloud\": \""
      << apps::jsonEscape(p.cloud_file.string()) << "\"}";
  }
  j << "], \"trials\": [";
  for (std::size_t i = 0; i < r.trials.size(); ++i) {
    const RelativeTrial& t = r.trials[i];
    j << (i ? ", " : "") << "{\"a\": " << t.position_a << ", \"b\": " << t.position_b
      << ", \"trans_mm\": " << jsonVector(t.error.translation_mm)
      << ", \"trans_e_mm\": " << jsonNumber(t.error.translation_norm_mm)
      << ", \"rot_zyx_deg\": " << jsonVector(t.error.rotation_zyx_rad, radToDeg(1.0))
      << ", \"rotation_angle_deg\": " << jsonNumber(radToDeg(t.error.rotation_angle_rad)) << "}";
  }
  const registration::RelativePoseErrorSummary& s = r.summary;
  j << "], \"table_iii\": {\"paper_mm\": [" << paper::kTransXMm << ", " << paper::kTransYMm << ", "
    << paper::kTransZMm << ", " << paper::kTransEMm
    << "], \"lscan_mean_abs_mm\": " << jsonVector(s.mean_abs_translation_mm)
    << ", \"lscan_mean_trans_e_mm\": " << jsonNumber(s.mean_translation_norm_mm)
    << ", \"lscan_max_trans_e_mm\": " << jsonNumber(s.max_translation_norm_mm)
    << "}, \"table_iv\": {\"paper_deg\": [" << paper::kRotXDeg << ", " << paper::kRotYDeg << ", "
    << paper::kRotZDeg
    << "], \"lscan_mean_abs_deg\": " << jsonVector(s.mean_abs_rotation_zyx_rad, radToDeg(1.0))
    << ", \"lscan_max_angle_deg\": " << jsonNumber(radToDeg(s.max_rotation_angle_rad))
    << "}, \"trials\": " << s.trials
    << ", \"absolute\": {\"mean_translation_mm\": " << jsonNumber(r.mean_absolute_translation_mm)
    << ", \"max_translation_mm\": " << jsonNumber(r.max_absolute_translation_mm)
    << ", \"mean_rotation_deg\": " << jsonNumber(radToDeg(r.mean_absolute_rotation_rad))
    << ", \"max_rotation_deg\": " << jsonNumber(radToDeg(r.max_absolute_rotation_rad)) << "}}";
  return j.str();
}

std::vector<std::filesystem::path> writePoseHistograms(const PoseExperimentResult& r,
                                                       const std::filesystem::path& directory) {
  report::ValueSeries tx{"Trans-X", {}}, ty{"Trans-Y", {}}, tz{"Trans-Z", {}}, te{"Trans-E", {}};
  report::ValueSeries rx{"Rot-X", {}}, ry{"Rot-Y", {}}, rz{"Rot-Z", {}};
  for (const RelativeTrial& t : r.trials) {
    tx.values.push_back(std::abs(t.error.translation_mm.x()));
    ty.values.push_back(std::abs(t.error.translation_mm.y()));
    tz.values.push_back(std::abs(t.error.translation_mm.z()));
    te.values.push_back(t.error.translation_norm_mm);
    rx.values.push_back(std::abs(radToDeg(t.error.rotation_zyx_rad.x())));
    ry.values.push_back(std::abs(radToDeg(t.error.rotation_zyx_rad.y())));
    rz.values.push_back(std::abs(radToDeg(t.error.rotation_zyx_rad.z())));
  }
  const std::string n = std::to_string(r.trials.size());
  report::HistogramOptions bins;
  bins.bins = 10;
  bins.range_min = 0.0;
  const std::filesystem::path translation = directory / "pose_translation_errors.png";
  report::PlotSpec spec;
  char title[200];
  std::snprintf(title, sizeof title,
                "Translation error of the relative pose (Fig. 13), %s trials; paper means "
                "X/Y/Z/E %.3f/%.3f/%.3f/%.3f mm",
                n.c_str(), paper::kTransXMm, paper::kTransYMm, paper::kTransZMm, paper::kTransEMm);
  spec.title = title;
  spec.x_label = "|error| [mm]";
  spec.y_label = "trials";
  report::writeHistogram(translation.string(), spec, {tx, ty, tz, te}, bins);
  const std::filesystem::path rotation = directory / "pose_rotation_errors.png";
  std::snprintf(title, sizeof title,
                "Rotation error of the relative pose, Z-Y-X Euler (Fig. 14), %s trials; paper "
                "means X/Y/Z %.3f/%.3f/%.3f deg",
                n.c_str(), paper::kRotXDeg, paper::kRotYDeg, paper::kRotZDeg);
  spec.title = title;
  spec.x_label = "|error| [deg]";
  report::writeHistogram(rotation.string(), spec, {rx, ry, rz}, bins);
  return {translation, rotation};
}

}  // namespace lscan::experiment
