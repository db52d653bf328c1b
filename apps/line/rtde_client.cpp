// RTDE protocol version 2, written from Universal Robots' "Real-Time Data Exchange (RTDE) Guide".
#include "apps/line/rtde_client.hpp"

#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>

#include "calib/robot_pose_format.hpp"

namespace lscan::apps {
namespace {

// Package types (RTDE guide, "Protocol").
constexpr std::uint8_t kRequestProtocolVersion = 'V';
constexpr std::uint8_t kGetUrControlVersion = 'v';
constexpr std::uint8_t kTextMessage = 'M';
constexpr std::uint8_t kDataPackage = 'U';
constexpr std::uint8_t kSetupOutputs = 'O';
constexpr std::uint8_t kStart = 'S';
constexpr std::uint8_t kPause = 'P';
constexpr std::uint16_t kProtocolVersion = 2;
constexpr std::size_t kHeaderBytes = 3;

std::uint16_t readU16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}
std::uint32_t readU32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}
std::uint64_t readU64(const std::uint8_t* p) {
  return (std::uint64_t{readU32(p)} << 32) | readU32(p + 4);
}
double readDouble(const std::uint8_t* p) { return std::bit_cast<double>(readU64(p)); }

void appendU16(std::vector<std::uint8_t>& out, std::uint16_t v) {
  out.push_back(static_cast<std::uint8_t>(v >> 8));
  out.push_back(static_cast<std::uint8_t>(v));
}
void appendDouble(std::vector<std::uint8_t>& out, double x) {
  const auto v = std::bit_cast<std::uint64_t>(x);
  for (int shift = 56; shift >= 0; shift -= 8) out.push_back(static_cast<std::uint8_t>(v >> shift));
}

std::string scanVariable(const RtdeOptions& o) {
  return o.scan_signal == RtdeScanSignal::kDigitalOutputBit
             ? "actual_digital_output_bits"
             : "output_int_register_" + std::to_string(o.scan_index);
}

}  // namespace

std::vector<std::string> rtdeOutputVariables(const RtdeOptions& options) {
  std::vector<std::string> names{"timestamp", "actual_TCP_pose", scanVariable(options)};
  names.insert(names.end(), options.variables.begin(), options.variables.end());
  return names;
}

std::size_t rtdeTypeBytes(const std::string& type) {
  if (type == "BOOL" || type == "UINT8") return 1;
  if (type == "UINT32" || type == "INT32") return 4;
  if (type == "UINT64" || type == "DOUBLE") return 8;
  if (type == "VECTOR3D") return 24;
  if (type == "VECTOR6D") return 48;
  if (type == "VECTOR6INT32" || type == "VECTOR6UINT32") return 24;
  return 0;
}

RtdeClient::RtdeClient(const RtdeOptions& options)
    : options_(options), buffer_(1 << 16) {
  payload_.reserve(1 << 16);
}

std::string RtdeClient::describe() const {
  return "rtde " + options_.host + ":" + std::to_string(options_.port);
}

void RtdeClient::send(std::uint8_t type, const std::vector<std::uint8_t>& payload) {
  std::vector<std::uint8_t> package;
  package.reserve(kHeaderBytes + payload.size());
  appendU16(package, static_cast<std::uint16_t>(kHeaderBytes + payload.size()));
  package.push_back(type);
  package.insert(package.end(), payload.begin(), payload.end());
  connection_.writeAll(package);
}

bool RtdeClient::fill(int timeout_ms) {
  if (buffered_ == buffer_.size()) throw ProtocolError("a package larger than 64 KiB");
  const ReadResult r = connection_.readSome(
      std::span<std::uint8_t>(buffer_).subspan(buffered_), timeout_ms);
  if (r.closed) throw NetError(describe() + ": closed by the controller");
  buffered_ += r.bytes;
  return r.bytes > 0;
}

std::size_t rtdePackageSize(std::span<const std::uint8_t> bytes) {
  if (bytes.size() < kHeaderBytes) return 0;
  const std::size_t size = readU16(bytes.data());
  if (size < kHeaderBytes) {
    throw ProtocolError("a package of size " + std::to_string(size) + " (below its header)");
  }
  return bytes.size() < size ? 0 : size;
}

std::optional<std::string> rtdeTextMessage(std::span<const std::uint8_t> p) {
  if (p.empty()) return std::nullopt;
  const std::size_t n = p[0];
  if (1 + n > p.size()) return std::nullopt;
  std::string message(p.begin() + 1, p.begin() + 1 + static_cast<long>(n));
  if (1 + n < p.size()) {
    const std::size_t m = p[1 + n];
    if (2 + n + m <= p.size()) {
      const std::string source(p.begin() + 2 + static_cast<long>(n),
                               p.begin() + 2 + static_cast<long>(n + m));
      if (!source.empty()) return source + ": " + message;
    }
  }
  return message;
}

bool RtdeClient::takePackage(std::uint8_t& type, std::vector<std::uint8_t>& payload) {
  const std::size_t size =
      rtdePackageSize(std::span<const std::uint8_t>(buffer_.data(), buffered_));
  if (size == 0) return false;
  type = buffer_[2];
  payload.assign(buffer_.begin() + kHeaderBytes, buffer_.begin() + static_cast<long>(size));
  std::memmove(buffer_.data(), buffer_.data() + size, buffered_ - size);
  buffered_ -= size;
  return true;
}

void RtdeClient::textMessage(const std::vector<std::uint8_t>& p) {
  std::optional<std::string> message = rtdeTextMessage(p);
  if (message && messages_.size() < 100) messages_.push_back(std::move(*message));
}

std::vector<std::uint8_t> RtdeClient::await(std::uint8_t type, int timeout_ms) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  std::uint8_t got = 0;
  std::vector<std::uint8_t> payload;
  for (;;) {
    while (takePackage(got, payload)) {
      if (got == type) return payload;
      if (got == kTextMessage) {
        textMessage(payload);
        continue;
      }
      if (got == kDataPackage) continue;  // a stream still running from before
      throw ProtocolError(std::string("expected a '") + static_cast<char>(type) +
                          "' package, got '" + static_cast<char>(got) + "'");
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) {
      throw ProtocolError(std::string("no answer to the '") + static_cast<char>(type) +
                          "' request in " + std::to_string(timeout_ms) + " ms");
    }
    fill(static_cast<int>(left));
  }
}

void RtdeClient::open(int timeout_ms) {
  close();
  connection_ = TcpConnection::connect(options_.host, options_.port, timeout_ms);
  std::vector<std::uint8_t> version;
  appendU16(version, kProtocolVersion);
  send(kRequestProtocolVersion, version);
  std::vector<std::uint8_t> reply = await(kRequestProtocolVersion, timeout_ms);
  if (reply.size() != 1 || reply[0] != 1) {
    throw ProtocolError("the controller does not accept RTDE protocol version 2");
  }
  send(kGetUrControlVersion, {});
  reply = await(kGetUrControlVersion, timeout_ms);
  if (reply.size() >= 16) {
    controller_version_ = std::to_string(readU32(&reply[0])) + "." +
                          std::to_string(readU32(&reply[4])) + "." +
                          std::to_string(readU32(&reply[8])) + "." +
                          std::to_string(readU32(&reply[12]));
  }
  // Setup outputs (v2): double output frequency, then the comma-separated variable names.
  const std::vector<std::string> names = rtdeOutputVariables(options_);
  std::vector<std::uint8_t> setup;
  appendDouble(setup, options_.output_frequency_hz);
  std::string list;
  for (const std::string& n : names) list += (list.empty() ? "" : ",") + n;
  setup.insert(setup.end(), list.begin(), list.end());
  send(kSetupOutputs, setup);
  reply = await(kSetupOutputs, timeout_ms);
  if (reply.empty()) throw ProtocolError("an empty answer to the output setup");
  recipe_id_ = reply[0];
  const std::string types(reply.begin() + 1, reply.end());
  const std::string scan_type =
      options_.scan_signal == RtdeScanSignal::kDigitalOutputBit ? "UINT64" : "INT32";
  const std::array<std::string, 3> expected{"DOUBLE", "VECTOR6D", scan_type};
  std::size_t variables_bytes = 0;
  std::size_t at = 0;
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::size_t comma = types.find(',', at);
    const std::string t = types.substr(at, comma == std::string::npos ? std::string::npos
                                                                       : comma - at);
    if (t == "NOT_FOUND") throw ProtocolError("the controller has no output '" + names[i] + "'");
    if (i < expected.size() && t != expected[i]) {
      throw ProtocolError("output '" + names[i] + "' is " + t + ", expected " + expected[i]);
    }
    if (i >= expected.size()) {
      const std::size_t bytes = rtdeTypeBytes(t);
      if (bytes == 0) {
        throw ProtocolError("output '" + names[i] + "' has the type '" + t +
                            "', which is not an RTDE type");
      }
      variables_bytes += bytes;
    }
    if (comma == std::string::npos && i + 1 < names.size()) {
      throw ProtocolError("the output setup answered " + std::to_string(i + 1) + " types for " +
                          std::to_string(names.size()) + " variables");
    }
    at = comma + 1;
  }
  if (recipe_id_ == 0) throw ProtocolError("the controller refused the output setup");
  options_.variables_bytes = variables_bytes;
  send(kStart, {});
  reply = await(kStart, timeout_ms);
  if (reply.size() != 1 || reply[0] != 1) throw ProtocolError("the controller refused to start");
}

ProtocolRead rtdeDecodeData(std::span<const std::uint8_t> p, const RtdeOptions& options,
                            std::uint8_t recipe_id, RtdeScanEdges& edges, DeviceRobotSample& out) {
  const std::size_t scan_bytes =
      options.scan_signal == RtdeScanSignal::kDigitalOutputBit ? 8 : 4;
  const std::size_t expected = 1 + 8 + 48 + scan_bytes + options.variables_bytes;
  if (p.size() != expected) {
    return {ReadStatus::kMalformed, "a data package of " + std::to_string(p.size()) +
                                        " bytes (expected " + std::to_string(expected) + ")"};
  }
  if (p[0] != recipe_id) {
    return {ReadStatus::kMalformed, "a data package of recipe " + std::to_string(p[0]) +
                                        " (set up: " + std::to_string(recipe_id) + ")"};
  }
  const double t_s = readDouble(&p[1]);
  if (!std::isfinite(t_s) || t_s < 0.0 || t_s > 9.0e9) {
    return {ReadStatus::kMalformed, "timestamp " + std::to_string(t_s) + " s"};
  }
  std::array<double, 6> fields{};
  for (int i = 0; i < 6; ++i) fields[static_cast<std::size_t>(i)] = readDouble(&p[9 + 8 * i]);
  const PoseParseResult pose = poseFromFields(fields, PoseFormat::kAxisAngle, LengthUnit::kMetre);
  if (!pose.pose) return {ReadStatus::kMalformed, "actual_TCP_pose: " + pose.error.reason};
  out.t_robot_ns = std::llround(t_s * 1e9);
  out.T_base_end = *pose.pose * options.T_end_tcp.inverse();
  if (options.scan_signal == RtdeScanSignal::kDigitalOutputBit) {
    const bool high = ((readU64(&p[57]) >> options.scan_index) & 1U) != 0;
    if (high && !edges.bit_was_high) ++edges.count;
    edges.bit_was_high = high;
    out.scan_id = high ? edges.count : calib::kNoScan;
  } else {
    const auto id = static_cast<std::int32_t>(readU32(&p[57]));
    if (id < 0) return {ReadStatus::kMalformed, scanVariable(options) + " = " + std::to_string(id)};
    out.scan_id = id;
  }
  return {ReadStatus::kSample, {}};
}

ProtocolRead RtdeClient::read(DeviceRobotSample& out, int timeout_ms) {
  std::uint8_t type = 0;
  for (int attempt = 0; attempt < 2; ++attempt) {
    while (takePackage(type, payload_)) {
      if (type == kDataPackage) return rtdeDecodeData(payload_, options_, recipe_id_, edges_, out);
      if (type == kTextMessage) textMessage(payload_);
    }
    if (attempt == 0 && !fill(timeout_ms)) return {ReadStatus::kTimeout, {}};
  }
  return {ReadStatus::kTimeout, {}};
}

void RtdeClient::close() {
  if (connection_.isOpen()) {
    try {
      send(kPause, {});
    } catch (const std::exception&) {
      // The connection is gone already.
    }
  }
  connection_.close();
  buffered_ = 0;
}

std::vector<std::string> RtdeClient::takeMessages() {
  std::vector<std::string> m;
  m.swap(messages_);
  return m;
}

}  // namespace lscan::apps
