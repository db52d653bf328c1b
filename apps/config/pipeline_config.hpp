#pragma once
/// config/pipeline.yaml -> the option structs of the frame pipeline (pipeline/). Every key is
/// optional; a missing key keeps the struct's default. Strict: an unknown key, a value of the wrong
/// type or out of its range is an InputError naming the file, line, key and allowed range.
///
/// Sections (docs/formats.md, "Configuration files"):
///   extractor:       pipeline::StripeExtractorOptions (axis, method, thresholds, SIMD level)
///   reflections:     its peak policy and candidate search (several peaks in a line)
///   profile_filter:  pipeline::ProfileFilterOptions
///   triangulation:   calib::TriangulationOptions (the ray/plane angle and the depth range gate)
///   pose:            pipeline::PoseInterpolationOptions (largest robot stream gap)
///   cloud_filter:    pipeline::CloudFilterOptions (per scan)
///   execution:       serial or TBB, threads, frames in flight
///   live_source:     pipeline::LiveSourceOptions (rate, buffer, block or drop the oldest)

#include <filesystem>
#include <string>
#include <vector>

#include "apps/config/config_entry.hpp"
#include "pipeline/cloud_filter.hpp"
#include "pipeline/frame_pipeline.hpp"

namespace lscan::apps {

struct PipelineConfig {
  pipeline::FramePipelineOptions frame;
  pipeline::CloudFilterOptions cloud_filter;
  pipeline::LiveSourceOptions live_source;
};

/// Reads a pipeline.yaml over the defaults. Throws InputError (file, line, key, reason).
PipelineConfig readPipelineConfig(const std::filesystem::path& path);

/// The same from YAML text; `file` names it in errors.
PipelineConfig parsePipelineConfig(const std::string& yaml_text, const std::string& file);

/// Every key with its value and allowed range, in file order.
std::vector<ConfigEntry> pipelineConfigEntries(const PipelineConfig& config);

/// The effective configuration as YAML that parsePipelineConfig reads back, every key present.
std::string pipelineConfigYaml(const PipelineConfig& config);

/// The same as one JSON object {"section": {"key": value, ...}, ...}.
std::string pipelineConfigJson(const PipelineConfig& config);

}  // namespace lscan::apps
