// `lscan config show [--pipeline FILE] [--registration FILE] [--json]`: the effective
// configuration (a file read over the built-in defaults, or the defaults alone), as YAML that the
// readers accept back, or as one JSON object.
#include <CLI/CLI.hpp>

#include <iostream>
#include <memory>
#include <string>

#include "apps/cli_common.hpp"
#include "apps/config/pipeline_config.hpp"
#include "apps/config/registration_config.hpp"

namespace lscan::apps {
namespace {

struct ConfigShowOptions {
  std::string pipeline;
  std::string registration;
  bool json = false;
};

void runConfigShow(const ConfigShowOptions& o) {
  // Read both before printing anything: an error leaves no partial output.
  const PipelineConfig pipeline =
      o.pipeline.empty() ? PipelineConfig{} : readPipelineConfig(o.pipeline);
  const RegistrationConfig registration =
      o.registration.empty() ? RegistrationConfig{} : readRegistrationConfig(o.registration);
  const std::string pipeline_source = o.pipeline.empty() ? "built-in defaults" : o.pipeline;
  const std::string registration_source =
      o.registration.empty() ? "built-in defaults" : o.registration;
  if (o.json) {
    std::cout << "{\"pipeline_source\": \"" << jsonEscape(pipeline_source)
              << "\", \"registration_source\": \"" << jsonEscape(registration_source)
              << "\", \"pipeline\": " << pipelineConfigJson(pipeline)
              << ", \"registration\": " << registrationConfigJson(registration) << "}\n";
    return;
  }
  std::cout << "# pipeline configuration (" << pipeline_source << ")\n"
            << "# pipeline.yaml\n"
            << pipelineConfigYaml(pipeline) << "\n"
            << "# registration configuration (" << registration_source << ")\n"
            << "# registration.yaml\n"
            << registrationConfigYaml(registration);
}

}  // namespace

void registerConfigCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "config",
      "Configuration files (config/pipeline.yaml, config/registration.yaml; docs/formats.md, "
      "\"Configuration files\").");
  cmd->require_subcommand(1);
  auto opts = std::make_shared<ConfigShowOptions>();
  CLI::App* show = cmd->add_subcommand(
      "show",
      "Print the effective configuration: each given file read over the built-in defaults (every "
      "key optional; an unknown key, a wrong type or a value out of range is an error naming the "
      "file, line, key and allowed range), or the defaults alone. The YAML printed reads back "
      "as the same configuration.");
  show->add_option("--pipeline", opts->pipeline, "pipeline.yaml to read (frame pipeline, filters)");
  show->add_option("--registration", opts->registration,
                   "registration.yaml to read (ICP, global alignment)");
  show->add_flag("--json", opts->json, "print one JSON object");
  show->callback([opts]() { runConfigShow(*opts); });
}

}  // namespace lscan::apps
