#include "calib/input_error.hpp"

namespace lscan {
namespace {
std::string composeMessage(const std::string& file, int line, const std::string& field,
                           const std::string& what) {
  std::string msg;
  msg.reserve(file.size() + field.size() + what.size() + 16);
  msg.append(file);
  if (line > 0) msg.append(":").append(std::to_string(line));
  msg.append(": ");
  if (!field.empty()) msg.append(field).append(": ");
  msg.append(what);
  return msg;
}
}  // namespace

InputError::InputError(std::string file, int line, std::string field, const std::string& what)
    : std::runtime_error(composeMessage(file, line, field, what)),
      file_(std::move(file)),
      line_(line),
      field_(std::move(field)),
      reason_(what) {}

}  // namespace lscan
