// config/registration.yaml: every key, its type and allowed range, in one visit function.
#include "apps/config/registration_config.hpp"

#include "apps/config/config_fields.hpp"

namespace lscan::apps {
namespace {

using config_detail::Choice;
using registration::RobustKernel;

constexpr std::array<Choice<RobustKernel>, 3> kKernels = {{
    {"none", RobustKernel::kNone},
    {"huber", RobustKernel::kHuber},
    {"tukey", RobustKernel::kTukey},
}};
enum class PlaneSource { kAuto, kGiven };
constexpr std::array<Choice<PlaneSource>, 2> kPlaneSources = {{
    {"auto", PlaneSource::kAuto},
    {"given", PlaneSource::kGiven},
}};
constexpr std::array<Choice<SymmetrySource>, 2> kSymmetrySources = {{
    {"auto", SymmetrySource::kAuto},
    {"none", SymmetrySource::kNone},
}};
constexpr std::array<Choice<registration::Execution>, 2> kExecutions = {{
    {"serial", registration::Execution::kSerial},
    {"parallel", registration::Execution::kParallel},
}};

template <class V>
void visit(V& v, RegistrationConfig& c) {
  v.section("model");
  registration::RegistrationModelOptions& m = c.model;
  v.real("band_mm", m.band_mm, 0.0, 1000.0, true);
  v.real("fine_band_mm", m.fine_band_mm, 0.0, 1000.0, true);
  v.real("voxel_mm", m.voxel_mm, 0.0, 100.0);
  v.integer("neighbours", m.neighbours, 1, 64);
  v.integer("max_cells", m.max_cells, 1024, 1LL << 31);

  v.section("sampling");
  v.integer("point_count", c.sampling.point_count, 100, 50'000'000);
  v.integer("seed", c.sampling.seed, 0, 1LL << 53);

  v.section("icp");
  registration::IcpOptions& i = c.icp;
  v.integer("max_iterations", i.max_iterations, 1, 100000);
  v.real("max_correspondence_mm", i.max_correspondence_mm, 0.0, 1000.0, true);
  v.real("min_correspondence_mm", i.min_correspondence_mm, 0.0, 1000.0, true);
  v.choice("kernel", i.kernel, kKernels);
  v.real("kernel_scale_mm", i.kernel_scale_mm, 0.0, 1000.0, true);
  v.integer("coarse_point_count", i.coarse_point_count, 0, 100'000'000);
  v.real("translation_tolerance_mm", i.translation_tolerance_mm, 0.0, 10.0, true);
  v.degrees("rotation_tolerance_deg", i.rotation_tolerance_rad, 0.0, 10.0, true);
  v.real("inlier_distance_mm", i.inlier_distance_mm, 0.0, 1000.0, true);
  v.real("region_margin_mm", i.region_margin_mm, 0.0, 1000.0);
  v.real("min_fitness", i.min_fitness, 0.0, 1.0);
  v.real("min_condition_ratio", i.min_condition_ratio, 0.0, 1.0);
  v.real("min_weak_share", i.min_weak_share, 0.0, 1.0);
  v.real("max_inlier_rmse_mm", i.max_inlier_rmse_mm, 0.0, 1000.0, true);
  v.choice("execution", i.execution, kExecutions);

  v.section("global_alignment");
  registration::GlobalAlignmentOptions& g = c.global_alignment;
  v.real("voxel_mm", g.voxel_mm, 0.0, 1000.0);
  v.integer("angle_bins", g.angle_bins, 4, 360);
  v.integer("reference_stride", g.reference_stride, 1, 100000);
  v.real("normal_radius_mm", g.normal_radius_mm, 0.0, 1000.0);
  v.integer("hypotheses_refined", g.hypotheses_refined, 1, 10000);
  v.real("min_fitness_margin", g.min_fitness_margin, 0.0, 1.0);
  v.real("min_fitness", g.min_fitness, 0.0, 1.0);
  v.real("min_coverage", g.min_coverage, 0.0, 1.0);
  v.real("min_seen_share", g.min_seen_share, 0.0, 1.0);
  v.real("coverage_cell_mm", g.coverage_cell_mm, 0.0, 1000.0);

  v.section("support");
  SupportPlaneOptions& s = c.support;
  v.flag("enabled", s.enabled);
  PlaneSource source = s.plane_given ? PlaneSource::kGiven : PlaneSource::kAuto;
  v.choice("plane", source, kPlaneSources);
  s.plane_given = source == PlaneSource::kGiven;
  v.real("normal_x", s.plane_base(0), -1e6, 1e6);
  v.real("normal_y", s.plane_base(1), -1e6, 1e6);
  v.real("normal_z", s.plane_base(2), -1e6, 1e6);
  v.real("offset_mm", s.plane_base(3), -1e9, 1e9);
  v.real("inlier_mm", s.inlier_mm, 0.0, 1000.0, true);
  v.real("keep_above_mm", s.keep_above_mm, 0.0, 1000.0);
  v.real("min_share", s.min_share, 0.0, 1.0, true);
  v.real("min_margin_mm", s.min_margin_mm, 0.0, 1e6);
  v.integer("min_sides", s.min_sides, 0, 4);
  v.real("min_above_share", s.min_above_share, 0.0, 1.0);
  v.integer("max_planes", s.max_planes, 1, 20);
  v.integer("sample_points", s.sample_points, 100, 10'000'000);

  v.section("covariance");
  registration::RobotPoseNoise& n = c.robot_noise;
  v.real("robot_drift_mm", n.drift_translation_sigma_mm, 0.0, 100.0);
  v.degrees("robot_drift_deg", n.drift_rotation_sigma_rad, 0.0, 10.0);
  v.real("robot_drift_period_s", n.drift_period_s, 0.0, 1e6);
  v.real("robot_jitter_mm", n.jitter_translation_sigma_mm, 0.0, 100.0);
  v.degrees("robot_jitter_deg", n.jitter_rotation_sigma_rad, 0.0, 10.0);
  v.section("symmetry");
  v.choice("source", c.symmetry, kSymmetrySources);
}

std::vector<ConfigEntry> entriesOf(RegistrationConfig c) {
  config_detail::EntryWriter w;
  visit(w, c);
  return std::move(w.entries());
}

}  // namespace

std::vector<ConfigEntry> registrationConfigEntries(const RegistrationConfig& config) {
  return entriesOf(config);
}

RegistrationConfig parseRegistrationConfig(const std::string& yaml_text, const std::string& file) {
  const YAML::Node root = config_detail::loadYamlText(yaml_text, file);
  RegistrationConfig c;
  config_detail::Reader r(root, file, entriesOf(c));
  visit(r, c);
  // Checks across keys (registration/icp.hpp, registration/registration_model.hpp).
  r.section("icp");
  if (c.icp.min_correspondence_mm > c.icp.max_correspondence_mm) {
    r.fail("min_correspondence_mm", "must not exceed icp.max_correspondence_mm (" +
                                        config_detail::formatReal(c.icp.max_correspondence_mm) +
                                        ")");
  }
  if (c.icp.max_correspondence_mm > c.model.band_mm) {
    r.fail("max_correspondence_mm",
           "must not exceed model.band_mm (" + config_detail::formatReal(c.model.band_mm) + ")");
  }
  r.section("support");
  if (c.support.plane_given && !(c.support.plane_base.head<3>().norm() > 0.0)) {
    r.fail("normal_x", "plane: given needs a non-zero normal (normal_x, normal_y, normal_z)");
  }
  r.section("model");
  if (c.model.fine_band_mm > c.model.band_mm) {
    r.fail("fine_band_mm",
           "must not exceed model.band_mm (" + config_detail::formatReal(c.model.band_mm) + ")");
  }
  c.global_alignment.icp = c.icp;
  return c;
}

RegistrationConfig readRegistrationConfig(const std::filesystem::path& path) {
  return parseRegistrationConfig(config_detail::readTextFile(path), path.string());
}

std::string registrationConfigYaml(const RegistrationConfig& config) {
  return configEntriesYaml(entriesOf(config));
}

std::string registrationConfigJson(const RegistrationConfig& config) {
  return configEntriesJson(entriesOf(config));
}

}  // namespace lscan::apps
