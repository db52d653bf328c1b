#pragma once
/// The one exception type for malformed input files (tier 3 of docs/conventions.md, "Errors").
/// Thrown at the I/O edge, caught in main, printed as one line: "FILE:LINE: FIELD: WHAT".

#include <stdexcept>
#include <string>

namespace lscan {

/// A file that cannot be read or does not follow its documented format.
/// `line` is 1-based, 0 when the problem is not tied to one line (a missing file, a size mismatch);
/// `field` names the key or column ("captures.csv column rx", "camera_matrix"), may be empty.
class InputError : public std::runtime_error {
 public:
  InputError(std::string file, int line, std::string field, const std::string& what);

  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& field() const { return field_; }
  /// The bare reason, without the file/line/field prefix that what() carries.
  const std::string& reason() const { return reason_; }

 private:
  std::string file_;
  int line_;
  std::string field_;
  std::string reason_;
};

}  // namespace lscan
