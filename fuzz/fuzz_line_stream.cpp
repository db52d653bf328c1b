// The robot line stream (apps/line/line_stream.hpp): the first byte chooses the format (pose
// format, unit, scan id column), the rest is the stream, cut into lines as LineStreamClient does.
// Every line is parsed; a sample that comes back has a finite, rigid pose and a scan id >= 0, and
// formatRobotLine's line of it parses back to a sample.
#include <cmath>
#include <cstdlib>
#include <string_view>

#include "apps/line/line_stream.hpp"
#include "fuzz/fuzz_support.hpp"

namespace {

bool sane(const lscan::apps::DeviceRobotSample& s) {
  const Eigen::Matrix4d M = s.T_base_end.matrix();
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  const double rigid = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  return M.allFinite() && rigid < 1e-9 && s.scan_id >= 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  lscan::apps::LineStreamFormat format;
  format.pose_format = static_cast<lscan::PoseFormat>(data[0] % 4);
  format.unit = (data[0] & 4) != 0 ? lscan::LengthUnit::kMetre : lscan::LengthUnit::kMillimetre;
  format.scan_id = (data[0] & 8) == 0;
  std::string_view rest(reinterpret_cast<const char*>(data + 1), size - 1);
  while (!rest.empty()) {
    const std::size_t newline = rest.find('\n');
    const std::string_view line = rest.substr(0, newline);
    rest.remove_prefix(newline == std::string_view::npos ? rest.size() : newline + 1);
    lscan::apps::DeviceRobotSample sample;
    const lscan::apps::LineParseResult r = lscan::apps::parseRobotLine(line, format, sample);
    if (r.kind == lscan::apps::LineParse::kError && r.reason.empty()) std::abort();
    if (r.kind != lscan::apps::LineParse::kSample) continue;
    if (!sane(sample)) std::abort();  // a sample the parser should have refused
    lscan::apps::DeviceRobotSample again;
    const std::string written = lscan::apps::formatRobotLine(sample, format);
    if (lscan::apps::parseRobotLine(written, format, again).kind != lscan::apps::LineParse::kSample) {
      std::abort();  // lscan's own line of a sample it accepted does not read back
    }
  }
  return 0;
}
