#pragma once
/// Opening an OpenCV FileStorage YAML file from outside (a sensor model, pose.yaml, a twin's
/// truth.yaml) so that no byte sequence can hang or crash OpenCV's parser, and every failure is an
/// InputError naming the file and, where known, the line. Include ONLY from .cpp files (OpenCV).

#include <filesystem>
#include <opencv2/core/persistence.hpp>
#include <string>
#include <string_view>

#include "calib/input_error.hpp"

namespace lscan::calib::detail {

/// A parsed file and its text (for pointing errors at lines).
struct OpenCvYaml {
  std::string text;
  cv::FileStorage storage;
};

/// Throws InputError (file, line, "") for text that OpenCV 4.6's YAML parser cannot be trusted
/// with, all outside the subset that lscan and OpenCV write:
///   - a NUL byte (YAML forbids it; the parser stops reading there);
///   - a document marker (`---`, `...`) with anything but a comment after it on its line;
///   - a document whose first line is not a block-map key at column 0 (a flow collection `{`/`[`,
///     a sequence `-`, an indented line).
/// The last two are what made the parser loop forever: after a document's root collection it
/// skips three characters of whatever follows and then waits for a `---` that never comes.
void checkOpenCvYamlText(std::string_view text, const std::string& file);

/// Reads `path`, checks it (checkOpenCvYamlText), adds the `%YAML:1.0` directive when missing
/// (files written by hand or by other YAML tools lack it) and parses it. Throws InputError on a
/// missing or unreadable file, on text the check refuses and on any parser error (with the line
/// OpenCV reports, counted in the file as given).
OpenCvYaml openOpenCvYaml(const std::filesystem::path& path);

/// 1-based line of a top-level key ("key:" at column 0), 0 when not found. FileStorage keeps no
/// line numbers, so errors about a key point at the line where the key starts.
int lineOfTopLevelKey(std::string_view text, std::string_view key);

/// `read(yaml.storage.root())`, with an InputError about a top-level key (line 0, field = key)
/// pointed at the line where that key starts.
template <typename Read>
auto readWithKeyLines(const OpenCvYaml& yaml, Read read) {
  try {
    return read(yaml.storage.root());
  } catch (const InputError& e) {
    if (e.line() == 0 && !e.field().empty()) {
      const int line = lineOfTopLevelKey(yaml.text, e.field());
      if (line > 0) throw InputError(e.file(), line, e.field(), e.reason());
    }
    throw;
  }
}

}  // namespace lscan::calib::detail
