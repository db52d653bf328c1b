#pragma once
// Unique scratch locations under the system temp directory for tests that write files. Names
// carry the process id and a counter, so tests running in parallel (ctest -j) never share one.

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <string>

namespace lscan::test {

/// A unique path lscan_<stem>_<pid>_<n> under the temp directory with nothing at it yet: for
/// commands that create their output directory themselves.
inline std::filesystem::path freshTempPath(const std::string& stem) {
  static std::atomic<int> counter{0};
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() /
      ("lscan_" + stem + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  std::filesystem::remove_all(path);
  return path;
}

/// Like freshTempPath, with an empty directory created there.
inline std::filesystem::path freshTempDir(const std::string& stem) {
  const std::filesystem::path dir = freshTempPath(stem);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace lscan::test
