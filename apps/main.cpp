// lscan: the command-line front end. Errors from the I/O edge (lscan::InputError) and any other
// exception end here as one line on stderr and exit code 1; CLI usage errors exit with 2; a
// command's own result codes (CLI::RuntimeError, e.g. 3 from lscan pose) pass through.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <iostream>

#include "apps/cli_common.hpp"
#include "calib/input_error.hpp"
#include "lscan/version.hpp"

namespace lscan::apps {
void registerDevicesCommand(CLI::App& app);  // lscan devices (apps/cmd_devices.cpp)
void registerRecordCommand(CLI::App& app);   // lscan record (apps/cmd_record.cpp)
void registerTimingCommand(CLI::App& app);   // lscan timing (apps/cmd_timing.cpp)
}  // namespace lscan::apps

int main(int argc, char** argv) {
  CLI::App app{
      "lscan: line-structured-light eye-in-hand scanning.\n"
      "Calibrates camera, laser plane and hand-eye from one dataset, turns laser frames into\n"
      "point clouds in the robot base frame, and measures object poses against a CAD model.\n"
      "Millimetres and radians inside; see docs/conventions.md and docs/formats.md."};
  app.set_version_flag("--version", std::string("lscan ") + lscan::kVersion);
  app.require_subcommand(1);
  lscan::apps::registerInfoCommand(app);
  lscan::apps::registerPosesCommand(app);
  lscan::apps::registerSimulateCommand(app);
  lscan::apps::registerCalibrateCommand(app);
  lscan::apps::registerScanCommand(app);
  lscan::apps::registerCompareCommand(app);
  lscan::apps::registerVerifyCommand(app);
  lscan::apps::registerExperimentCommand(app);
  lscan::apps::registerConfigCommand(app);
  lscan::apps::registerPoseCommand(app);
  lscan::apps::registerRunCommand(app);
  lscan::apps::registerBenchCommand(app);
  lscan::apps::registerDevicesCommand(app);
  lscan::apps::registerResultsCommand(app);
  lscan::apps::registerRecordCommand(app);
  lscan::apps::registerTimingCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // a command's own result code (e.g. lscan pose: 3, not registered)
  } catch (const CLI::ParseError& e) {
    // --help and --version print and give 0; every usage error (CLI11's own codes are 100+)
    // gives 2, after CLI11's message.
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const lscan::InputError& e) {
    std::cerr << "lscan: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "lscan: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
