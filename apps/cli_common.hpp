#pragma once
/// What every subcommand shares: registration, JSON output helpers, progress on stderr.

#include <functional>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace lscan::apps {

/// A subcommand adds itself to the top-level app; it sets its own callback.
using CommandRegistrar = std::function<void(CLI::App& app)>;

void registerInfoCommand(CLI::App& app);
void registerPosesCommand(CLI::App& app);
void registerSimulateCommand(CLI::App& app);
void registerCalibrateCommand(CLI::App& app);
void registerScanCommand(CLI::App& app);
void registerCompareCommand(CLI::App& app);
void registerVerifyCommand(CLI::App& app);
void registerExperimentCommand(CLI::App& app);
void registerConfigCommand(CLI::App& app);
void registerPoseCommand(CLI::App& app);
void registerRunCommand(CLI::App& app);
void registerBenchCommand(CLI::App& app);

/// Escapes a string for a JSON string literal (without the quotes).
std::string jsonEscape(const std::string& s);

/// A progress bar on stderr, redrawn in place when stderr is a terminal, else printed at most
/// every 10 %. Silent when `quiet`.
class ProgressBar {
 public:
  ProgressBar(std::string label, long total, bool quiet = false);
  void update(long done);
  void finish();

 private:
  std::string label_;
  long total_;
  bool quiet_;
  bool tty_;
  int last_permille_ = -1;
};

}  // namespace lscan::apps
