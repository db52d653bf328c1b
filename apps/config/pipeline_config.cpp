// config/pipeline.yaml: every key, its type and allowed range, in one visit function.
#include "apps/config/pipeline_config.hpp"

#include "apps/config/config_fields.hpp"

namespace lscan::apps {
namespace {

using config_detail::Choice;
using namespace lscan::pipeline;

constexpr std::array<Choice<ScanAxis>, 2> kAxes = {{
    {"per_column", ScanAxis::kPerColumn},
    {"per_row", ScanAxis::kPerRow},
}};
constexpr std::array<Choice<SubpixelMethod>, 2> kMethods = {{
    {"gray_centroid", SubpixelMethod::kGrayCentroid},
    {"steger", SubpixelMethod::kSteger},
}};
constexpr std::array<Choice<PeakPolicy>, 3> kPolicies = {{
    {"strongest", PeakPolicy::kStrongest},
    {"nearest_to_neighbours", PeakPolicy::kNearestToNeighbours},
    {"keep_all", PeakPolicy::kKeepAll},
}};
constexpr std::array<Choice<OutlierFilter>, 3> kOutlierFilters = {{
    {"none", OutlierFilter::kNone},
    {"statistical", OutlierFilter::kStatistical},
    {"radius", OutlierFilter::kRadius},
}};
constexpr std::array<Choice<Execution>, 2> kExecutions = {{
    {"serial", Execution::kSerial},
    {"tbb", Execution::kTbb},
}};
constexpr std::array<Choice<OverflowPolicy>, 2> kOverflows = {{
    {"block", OverflowPolicy::kBlock},
    {"drop_oldest", OverflowPolicy::kDropOldest},
}};

template <class V>
void visit(V& v, PipelineConfig& c) {
  // "auto" (first) is the widest level this CPU has: the extractor's default. Listing it first
  // makes `config show` print the level it resolved to.
  const std::array<Choice<SimdLevel>, 5> simd_levels = {{
      {"auto", detectSimdLevel()},
      {"scalar", SimdLevel::kScalar},
      {"sse2", SimdLevel::kSse2},
      {"avx2", SimdLevel::kAvx2},
      {"avx512", SimdLevel::kAvx512},
  }};
  StripeExtractorOptions& x = c.frame.extractor;
  v.section("extractor");
  v.choice("axis", x.axis, kAxes);
  v.choice("method", x.method, kMethods);
  v.integer("min_peak_intensity", x.min_peak_intensity, 1, 255);
  v.integer("saturation_level", x.saturation_level, 1, 255);
  v.integer("centroid_half_window_px", x.centroid_half_window_px, 1, 32);
  v.integer("centroid_threshold", x.centroid_threshold, 0, 254);
  v.real("steger_sigma_px", x.steger_sigma_px, 0.5, 6.0);
  v.integer("coarse_block_px", x.coarse_block_px, 1, 255);
  v.choice("simd", x.simd, simd_levels);

  v.section("reflections");
  v.choice("policy", x.policy, kPolicies);
  v.integer("max_candidates", x.max_candidates, 1, 16);
  v.integer("min_peak_separation_px", x.min_peak_separation_px, 1, 1000);
  v.integer("neighbour_radius", x.neighbour_radius, 1, 64);

  ProfileFilterOptions& f = c.frame.filter;
  v.section("profile_filter");
  v.integer("min_peak_intensity", f.min_peak_intensity, 0, 255);
  v.flag("reject_saturated", f.reject_saturated);
  v.real("min_width_px", f.min_width_px, 0.0, 1000.0);
  v.real("max_width_px", f.max_width_px, 0.0, 1000.0, true);
  v.integer("continuity_radius", f.continuity_radius, 0, 64);
  v.integer("min_continuity_neighbours", f.min_continuity_neighbours, 1, 128);
  v.real("max_deviation_px", f.max_deviation_px, 0.0, 1000.0, true);
  v.integer("min_segment_lines", f.min_segment_lines, 1, 1000);
  v.real("max_step_px", f.max_step_px, 0.0, 1000.0, true);
  v.integer("smoothing_radius", f.smoothing_radius, 0, 16);

  calib::TriangulationOptions& t = c.frame.triangulation;
  v.section("triangulation");
  v.degrees("min_ray_plane_angle_deg", t.min_ray_plane_angle_rad, 0.0, 89.0);
  v.real("min_depth_mm", t.min_depth_mm, 0.0, 1e6);
  v.real("max_depth_mm", t.max_depth_mm, 0.0, 1e6, true);

  v.section("pose");
  v.integer("max_gap_ns", c.frame.pose.max_gap_ns, 1, 10'000'000'000LL);

  CloudFilterOptions& k = c.cloud_filter;
  v.section("cloud_filter");
  v.choice("outlier", k.outlier, kOutlierFilters);
  v.integer("statistical_neighbours", k.statistical_neighbours, 1, 1000);
  v.real("statistical_std_ratio", k.statistical_std_ratio, 0.0, 100.0, true);
  v.real("radius_mm", k.radius_mm, 0.0, 1000.0, true);
  v.integer("radius_min_neighbours", k.radius_min_neighbours, 0, 10000);
  v.real("voxel_mm", k.voxel_mm, 0.0, 1000.0);

  v.section("execution");
  v.choice("mode", c.frame.execution, kExecutions);
  v.integer("threads", c.frame.threads, 0, 1024);
  v.integer("max_frames_in_flight", c.frame.max_frames_in_flight, 0, 4096);

  v.section("live_source");
  v.real("rate_hz", c.live_source.rate_hz, 0.0, 1e6);
  v.integer("buffer_frames", c.live_source.buffer_frames, 1, 4096);
  v.choice("overflow", c.live_source.overflow, kOverflows);
}

std::vector<ConfigEntry> entriesOf(PipelineConfig c) {
  config_detail::EntryWriter w;
  visit(w, c);
  return std::move(w.entries());
}

}  // namespace

std::vector<ConfigEntry> pipelineConfigEntries(const PipelineConfig& config) {
  return entriesOf(config);
}

PipelineConfig parsePipelineConfig(const std::string& yaml_text, const std::string& file) {
  const YAML::Node root = config_detail::loadYamlText(yaml_text, file);
  PipelineConfig c;
  config_detail::Reader r(root, file, entriesOf(c));
  visit(r, c);
  // Checks across keys.
  r.section("extractor");
  if (!simdLevelSupported(c.frame.extractor.simd)) {
    r.fail("simd", std::string("this CPU does not support ") +
                       std::string(toString(c.frame.extractor.simd)));
  }
  r.section("profile_filter");
  if (c.frame.filter.min_width_px > c.frame.filter.max_width_px) {
    r.fail("min_width_px", "must not exceed profile_filter.max_width_px (" +
                               config_detail::formatReal(c.frame.filter.max_width_px) + ")");
  }
  r.section("triangulation");
  if (c.frame.triangulation.min_depth_mm >= c.frame.triangulation.max_depth_mm) {
    r.fail("min_depth_mm", "must be less than triangulation.max_depth_mm (" +
                               config_detail::formatReal(c.frame.triangulation.max_depth_mm) +
                               ")");
  }
  return c;
}

PipelineConfig readPipelineConfig(const std::filesystem::path& path) {
  return parsePipelineConfig(config_detail::readTextFile(path), path.string());
}

std::string pipelineConfigYaml(const PipelineConfig& config) {
  return configEntriesYaml(entriesOf(config));
}

std::string pipelineConfigJson(const PipelineConfig& config) {
  return configEntriesJson(entriesOf(config));
}

}  // namespace lscan::apps
