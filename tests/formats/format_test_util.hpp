#pragma once
/// Helpers for the format tests: a fresh temporary directory per test, writing text files, and
/// catching the InputError a malformed input must raise.

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "calib/input_error.hpp"

namespace lscan::test {

/// A fresh directory under the system temp directory, removed (with its contents) at scope exit.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name =
        "lscan_formats_" + std::to_string(::getpid()) + "_" + std::to_string(counter.fetch_add(1));
    if (info != nullptr) name += std::string("_") + info->name();
    for (char& c : name) {
      if (c == '/') c = '_';
    }
    path_ = std::filesystem::temp_directory_path() / name;
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::filesystem::path& p) const { return path_ / p; }

 private:
  std::filesystem::path path_;
};

inline void writeText(const std::filesystem::path& path, std::string_view text) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary);
  out << text;
}

inline std::string readText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// Runs f, which must throw InputError; returns it (an empty error after a test failure).
template <class F>
InputError expectInputError(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "expected an lscan::InputError";
  return InputError("", -1, "", "(no error thrown)");
}

/// Checks an InputError's file (suffix), line, field and that what() carries them all.
inline void expectNames(const InputError& e, std::string_view file_suffix, int line,
                        std::string_view field) {
  const std::string what = e.what();
  EXPECT_TRUE(e.file().ends_with(file_suffix)) << "file: " << e.file() << "\n" << what;
  EXPECT_EQ(e.line(), line) << what;
  EXPECT_EQ(e.field(), field) << what;
  EXPECT_NE(what.find(std::string(file_suffix)), std::string::npos) << what;
  if (line > 0) {
    // Built by appending: GCC 12 misreads `":" + std::to_string(line)` (-Warray-bounds).
    std::string needle = ":";
    needle += std::to_string(line);
    needle += ':';
    EXPECT_NE(what.find(needle), std::string::npos) << what;
  }
  if (!field.empty()) {
    EXPECT_NE(what.find(std::string(field)), std::string::npos) << what;
  }
}

/// Whether any file in `dir` has a name containing ".tmp-" (a left-over atomic-write temporary).
inline bool hasTemporaryFiles(const std::filesystem::path& dir) {
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().filename().string().find(".tmp-") != std::string::npos) return true;
  }
  return false;
}

}  // namespace lscan::test
