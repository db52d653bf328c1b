// RTDE packages (apps/line/rtde_client.hpp) as the controller's bytes: the first byte chooses
// the scan signal (digital output bit or int register) and its index, the second the recipe id
// set up; the rest is the stream, cut into packages and decoded as RtdeClient::read does (data
// packages, text messages; others skipped). ProtocolError (a package size below its header)
// ends the stream, as it drops the connection. A sample that comes back has a finite, rigid
// pose, a time within the documented range and a scan id >= 0.
#include <cmath>
#include <cstdlib>
#include <span>

#include "apps/line/rtde_client.hpp"
#include "fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  lscan::apps::RtdeOptions options;
  const bool bit = (data[0] & 0x80) == 0;
  options.scan_signal =
      bit ? lscan::apps::RtdeScanSignal::kDigitalOutputBit : lscan::apps::RtdeScanSignal::kIntRegister;
  options.scan_index = bit ? (data[0] & 0x3f) : (data[0] & 0x7f) % 48;
  options.T_end_tcp.translation() = Eigen::Vector3d(0.0, 0.0, 150.0);
  const std::uint8_t recipe = data[1];
  std::span<const std::uint8_t> rest(data + 2, size - 2);
  lscan::apps::RtdeScanEdges edges;
  try {
    for (;;) {
      const std::size_t n = lscan::apps::rtdePackageSize(rest);
      if (n == 0) break;
      if (n < 3 || n > rest.size()) std::abort();
      const std::uint8_t type = rest[2];
      const std::span<const std::uint8_t> payload = rest.subspan(3, n - 3);
      rest = rest.subspan(n);
      if (type == 'M') {
        (void)lscan::apps::rtdeTextMessage(payload);
      } else if (type == 'U') {
        lscan::apps::DeviceRobotSample s;
        const lscan::apps::ProtocolRead r =
            lscan::apps::rtdeDecodeData(payload, options, recipe, edges, s);
        if (r.status == lscan::apps::ReadStatus::kMalformed && r.reason.empty()) std::abort();
        if (r.status != lscan::apps::ReadStatus::kSample) continue;
        const Eigen::Matrix4d M = s.T_base_end.matrix();
        const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
        const double rigid =
            (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
        if (!M.allFinite() || !(rigid < 1e-9) || s.scan_id < 0 || s.t_robot_ns < 0 ||
            s.t_robot_ns > 9'000'000'000'000'000'000LL) {
          std::abort();  // a sample the decoder should have refused
        }
      }
    }
  } catch (const lscan::apps::ProtocolError&) {
  }
  return 0;
}
