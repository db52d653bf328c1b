#include "calib/detail/opencv_yaml.hpp"

#include <algorithm>
#include <charconv>
#include <exception>
#include <opencv2/core.hpp>
#include <system_error>

#include "calib/detail/file_io.hpp"
#include "calib/input_error.hpp"

namespace lscan::calib::detail {
namespace {

struct ParseError {
  int line = 0;
  std::string what;
};

/// OpenCV 4.6 reports YAML parse errors as "(LINE): reason" in cv::Exception::func (err and func
/// are swapped); take the line and reason from whichever field holds them. `added_lines` is the
/// number of lines prepended to the text before parsing.
ParseError parseErrorOf(const cv::Exception& e, int added_lines) {
  for (const std::string& s : {e.func, e.err}) {
    if (s.size() < 4 || s[0] != '(') continue;
    const std::size_t close = s.find("): ");
    if (close == std::string::npos) continue;
    int line = 0;
    const auto res = std::from_chars(s.data() + 1, s.data() + close, line);
    if (res.ec != std::errc() || res.ptr != s.data() + close) continue;
    return {std::max(0, line - added_lines), s.substr(close + 3)};
  }
  return {0, e.err};
}

bool isBlankOrComment(std::string_view rest) {
  const std::size_t at = rest.find_first_not_of(" \t\r");
  return at == std::string_view::npos || rest[at] == '#';
}

}  // namespace

void checkOpenCvYamlText(std::string_view text, const std::string& file) {
  int line = 1;
  bool expect_root = true;  // the next content line opens a document
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    const std::string_view l = text.substr(pos, end - pos);
    if (l.find('\0') != std::string_view::npos) {
      throw InputError(file, line, "", "a NUL byte: not a YAML text file");
    }
    const bool marker = l.substr(0, 3) == "---" || l.substr(0, 3) == "...";
    if (marker) {
      if (!isBlankOrComment(l.substr(3))) {
        throw InputError(file, line, "",
                         "the document marker '" + std::string(l.substr(0, 3)) +
                             "' must stand alone on its line");
      }
      expect_root = true;
    } else if (!isBlankOrComment(l) && l[0] != '%' && expect_root) {
      const char c = l[0];
      if (c == ' ' || c == '\t' || c == '{' || c == '[' || c == '-') {
        throw InputError(file, line, "", "expected a map of keys, each at the start of a line");
      }
      expect_root = false;
    }
    ++line;
    pos = end + 1;
  }
}

OpenCvYaml openOpenCvYaml(const std::filesystem::path& path) {
  const std::string file = path.string();
  OpenCvYaml out;
  out.text = readWholeFile(path);
  checkOpenCvYamlText(out.text, file);
  const bool has_directive = out.text.rfind("%YAML", 0) == 0;
  const std::string storage_text = has_directive ? out.text : "%YAML:1.0\n" + out.text;
  try {
    out.storage.open(storage_text,
                     cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    const ParseError p = parseErrorOf(e, has_directive ? 0 : 1);
    throw InputError(file, p.line, "", "not a valid OpenCV YAML file: " + p.what);
  } catch (const std::exception& e) {
    // OpenCV's YAML parser lets standard exceptions escape on some malformed input
    // (std::length_error from a node name it misreads).
    throw InputError(file, 0, "", std::string("not a valid OpenCV YAML file: ") + e.what());
  }
  if (!out.storage.isOpened()) throw InputError(file, 0, "", "not a valid OpenCV YAML file");
  return out;
}

int lineOfTopLevelKey(std::string_view text, std::string_view key) {
  if (key.empty()) return 0;
  int line = 1;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    const std::string_view l = text.substr(pos, end - pos);
    if (l.size() > key.size() && l.substr(0, key.size()) == key &&
        (l[key.size()] == ':' || l[key.size()] == ' ')) {
      return line;
    }
    ++line;
    pos = end + 1;
  }
  return 0;
}

}  // namespace lscan::calib::detail
