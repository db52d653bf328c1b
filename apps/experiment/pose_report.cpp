#include "apps/experiment/pose_report.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "apps/cli_common.hpp"
#include "apps/experiment/paper_figures.hpp"
#include "apps/pose_uncertainty.hpp"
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

constexpr const char* kAxisNames[6] = {"tx", "ty", "tz", "rx", "ry", "rz"};
// The bar: the true pose within the stated 2-sigma in 90-98 % of cases per axis.
constexpr double kBarLow = 0.90, kBarHigh = 0.98;

/// mm for translations, deg for rotations.
double edgeValue(int axis, double v) { return axis < 3 ? v : radToDeg(v); }

}  // namespace

void printCoverageTable(const CoverageTable& t, std::ostream& out) {
  out << "coverage of the stated 2-sigma over " << t.cases
      << " registered scans (bar: 90-98 % per axis)\n";
  out << "  axis   inside   share   rms(err/sigma)   median sigma\n";
  for (int a = 0; a < 6; ++a) {
    const auto k = static_cast<std::size_t>(a);
    const bool ok = t.share[k] >= kBarLow && t.share[k] <= kBarHigh;
    out << "  " << kAxisNames[a] << "   " << fmt("%6.0f", static_cast<double>(t.inside[k])) << "   "
        << fmt("%5.1f %%", 100.0 * t.share[k]) << "   " << fmt("%10.2f", t.rms_z[k]) << "       "
        << fmt(a < 3 ? "%9.4f mm" : "%9.5f deg", edgeValue(a, t.median_sigma[k]))
        << (t.cases > 0 ? (ok ? "" : (t.share[k] < kBarLow ? "  (below the bar)" : "  (above the bar)")) : "")
        << "\n";
  }
  out << "  all 6 axes within 2 sigma: " << t.inside_all << " of " << t.cases << "\n";
}

std::string coverageTableJson(const CoverageTable& t) {
  std::ostringstream j;
  j << "{\"cases\": " << t.cases << ", \"axes\": [";
  for (int a = 0; a < 6; ++a) {
    const auto k = static_cast<std::size_t>(a);
    j << (a ? ", " : "") << "{\"axis\": \"" << kAxisNames[a] << "\", \"inside\": " << t.inside[k]
      << ", \"share\": " << jsonNumber(t.share[k]) << ", \"rms_z\": " << jsonNumber(t.rms_z[k])
      << ", \"median_sigma_" << (a < 3 ? "mm" : "deg")
      << "\": " << jsonNumber(edgeValue(a, t.median_sigma[k])) << "}";
  }
  j << "], \"inside_all\": " << t.inside_all << ", \"bar\": [" << kBarLow << ", " << kBarHigh
    << "]}";
  return j.str();
}

void printCoverageBench(const CoverageBenchResult& r, std::ostream& out) {
  out << "coverage bench: " << r.cases.size() << " scans, robot drift "
      << fmt("%.4f", r.robot_noise.drift_translation_sigma_mm) << " mm / "
      << fmt("%.5f", radToDeg(r.robot_noise.drift_rotation_sigma_rad)) << " deg per axis (period "
      << fmt("%.2f", r.robot_noise.drift_period_s) << " s), jitter "
      << fmt("%.4f", r.robot_noise.jitter_translation_sigma_mm) << " mm / "
      << fmt("%.5f", radToDeg(r.robot_noise.jitter_rotation_sigma_rad)) << " deg\n";
  for (const CoverageCase& c : r.cases) {
    const PositionMeasurement& p = c.measurement;
    out << "  " << fmt("%3.0f", static_cast<double>(p.position)) << " " << sim::partKindName(c.part)
        << " " << fmt("%6.1f", radToDeg(p.platform_angle_rad)) << " deg";
    if (!p.registered) {
      out << ": NOT REGISTERED: " << p.reason << "\n";
      continue;
    }
    const registration::Vector6d e = registration::poseErrorVector(p.T_base_object, p.T_base_object_true);
    const registration::Vector6d& s = p.covariance.sigma;
    out << ": error/sigma";
    for (int a = 0; a < 6; ++a) out << " " << fmt("%+5.2f", s(a) > 0 ? e(a) / s(a) : 0.0);
    out << "  sigma " << fmt("%.4f", s(0)) << " " << fmt("%.4f", s(1)) << " " << fmt("%.4f", s(2))
        << " mm " << fmt("%.4f", radToDeg(s(3))) << " " << fmt("%.4f", radToDeg(s(4))) << " "
        << fmt("%.4f", radToDeg(s(5))) << " deg, N_eff " << fmt("%.0f", p.covariance.effective_points)
        << "\n";
  }
  printCoverageTable(r.table, out);
  for (const auto& [part, table] : r.per_part) {
    out << sim::partKindName(part) << ": ";
    printCoverageTable(table, out);
  }
  if (r.not_registered > 0) out << "not registered: " << r.not_registered << " scans\n";
  out << "time: " << fmt("%.1f", r.seconds) << " s\n";
}

std::string coverageBenchJson(const CoverageBenchResult& r) {
  std::ostringstream j;
  j << "{\"scans\": " << r.cases.size() << ", \"not_registered\": " << r.not_registered
    << ", \"robot_noise\": {\"drift_translation_sigma_mm\": "
    << jsonNumber(r.robot_noise.drift_translation_sigma_mm) << ", \"drift_rotation_sigma_deg\": "
    << jsonNumber(radToDeg(r.robot_noise.drift_rotation_sigma_rad))
    << ", \"drift_period_s\": " << jsonNumber(r.robot_noise.drift_period_s)
    << ", \"jitter_translation_sigma_mm\": " << jsonNumber(r.robot_noise.jitter_translation_sigma_mm)
    << ", \"jitter_rotation_sigma_deg\": "
    << jsonNumber(radToDeg(r.robot_noise.jitter_rotation_sigma_rad)) << "}, \"coverage_2sigma\": " << coverageTableJson(r.table) << ", \"per_part\": {";
  for (std::size_t i = 0; i < r.per_part.size(); ++i) {
    j << (i ? ", " : "") << "\"" << sim::partKindName(r.per_part[i].first)
      << "\": " << coverageTableJson(r.per_part[i].second);
  }
  j << "}, \"cases\": [";
  for (std::size_t i = 0; i < r.cases.size(); ++i) {
    const PositionMeasurement& p = r.cases[i].measurement;
    j << (i ? ", " : "") << "{\"part\": \"" << sim::partKindName(r.cases[i].part)
      << "\", \"platform_angle_deg\": " << jsonNumber(radToDeg(p.platform_angle_rad))
      << ", \"registered\": " << (p.registered ? "true" : "false");
    if (p.registered) {
      const registration::Vector6d e =
          registration::poseErrorVector(p.T_base_object, p.T_base_object_true);
      j << ", \"error\": [" << jsonNumber(e(0)) << ", " << jsonNumber(e(1)) << ", "
        << jsonNumber(e(2)) << ", " << jsonNumber(radToDeg(e(3))) << ", "
        << jsonNumber(radToDeg(e(4))) << ", " << jsonNumber(radToDeg(e(5))) << "], "
        << apps::covarianceJsonMembers(p.covariance);
    } else {
      j << ", \"reason\": \"" << apps::jsonEscape(p.reason) << "\"";
    }
    j << "}";
  }
  j << "], \"seconds\": " << jsonNumber(r.seconds) << "}";
  return j.str();
}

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
      if (p.covariance.valid) {
        const registration::Vector6d& s = p.covariance.sigma;
        out << ", 1-sigma " << fmt("%.4f", s(0)) << " " << fmt("%.4f", s(1)) << " "
            << fmt("%.4f", s(2)) << " mm " << fmt("%.4f", radToDeg(s(3))) << " "
            << fmt("%.4f", radToDeg(s(4))) << " " << fmt("%.4f", radToDeg(s(5))) << " deg";
        for (const std::string& w : p.covariance.warnings) out << " [" << w << "]";
      }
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
  printCoverageTable(r.coverage, out);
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
      if (p.covariance.valid) j << ", " << apps::covarianceJsonMembers(p.covariance);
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
    << ", \"max_rotation_deg\": " << jsonNumber(radToDeg(r.max_absolute_rotation_rad))
    << "}, \"coverage_2sigma\": " << coverageTableJson(r.coverage) << "}";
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
