// config/line.yaml: strict keys (calib/detail/yaml_fields.hpp), ranges checked here.
#include "apps/line/line_config.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <sys/socket.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cctype>
#include <limits>
#include <span>
#include <sstream>
#include <string_view>

#include "calib/detail/yaml_fields.hpp"
#include "calib/input_error.hpp"
#include "calib/pose.hpp"

namespace lscan::apps {
namespace {

namespace yf = calib::detail;

constexpr std::array<std::string_view, 10> kTopKeys{
    "format_version", "calibration", "model", "registration", "twin",
    "line",           "camera",      "robot", "results",      "http"};
constexpr std::array<std::string_view, 6> kResultsKeys{
    "database", "database_max_mb", "database_sync", "cell_id", "mqtt", "modbus"};
constexpr std::array<std::string_view, 13> kMqttKeys{
    "enabled",         "host",         "port",          "qos", "keepalive_s",
    "client_id",       "username",     "password_file", "tls", "reconnect_min_s",
    "reconnect_max_s", "max_inflight", "tls_insecure"};
constexpr std::array<std::string_view, 3> kTlsKeys{"ca_file", "cert_file", "key_file"};
constexpr std::array<std::string_view, 4> kModbusKeys{"enabled", "host", "port", "unit_id"};
constexpr std::array<std::string_view, 7> kHttpKeys{
    "enabled", "bind", "port", "token", "live_rate_hz", "events_hz", "max_clients"};
constexpr std::array<std::string_view, 4> kCalibrationKeys{"mode", "file", "dataset", "limits"};
constexpr std::array<std::string_view, 4> kLimitKeys{
    "max_reprojection_rms_px", "max_plane_rms_mm", "max_hand_eye_sigma_mm",
    "max_hand_eye_sigma_deg"};
constexpr std::array<std::string_view, 8> kTwinKeys{
    "scenario",      "seed",          "noise_free", "parts", "exchange_s", "angle_min_deg",
    "angle_max_deg", "placement_offset_mm"};
constexpr std::array<std::string_view, 7> kLineKeys{"chunk_frames",
                                                    "buffer_frames",
                                                    "overflow",
                                                    "threads",
                                                    "stats_interval_s",
                                                    "early_registration_share",
                                                    "early_registration_first_sweep"};

bool validCellId(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  return std::all_of(s.begin(), s.end(), [](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) != 0 || ch == '_' || ch == '-' || ch == '.';
  });
}

/// A host name (RFC 1123 labels) or an IPv4 / IPv6 address that the resolver accepts.
bool validHost(const std::string& s) {
  if (s.empty() || s.size() > 253) return false;
  const bool allowed_chars = std::all_of(s.begin(), s.end(), [](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) != 0 || ch == '.' || ch == '-' || ch == ':';
  });
  if (!allowed_chars) return false;
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  const int rc = ::getaddrinfo(s.c_str(), nullptr, &hints, &found);
  if (found != nullptr) ::freeaddrinfo(found);
  return rc == 0;
}

bool validIpv4(const std::string& s) {
  in_addr a{};
  return ::inet_pton(AF_INET, s.c_str(), &a) == 1;
}

std::string text(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

/// The keys of one map section, each read at most once, in range.
class Section {
 public:
  Section(const YAML::Node& map, std::string file, std::string prefix,
          std::span<const std::string_view> allowed)
      : map_(map), file_(std::move(file)), prefix_(std::move(prefix)) {
    if (!map_.IsDefined() || map_.IsNull()) return;  // an absent or empty section: defaults
    if (!map_.IsMap()) {
      throw InputError(file_, yf::yamlLine(map_), prefix_.substr(0, prefix_.size() - 1),
                       "expected a map of keys");
    }
    yf::checkKeys(map_, allowed, file_, prefix_);
  }

  bool has(const char* key) const {
    return map_.IsDefined() && map_.IsMap() && map_[key].IsDefined();
  }
  /// The key's node, or an undefined one (a valid node without a value) when absent.
  YAML::Node node(const char* key) const {
    return has(key) ? map_[key] : YAML::Node(YAML::NodeType::Undefined);
  }

  void real(const char* key, double& value, double lo, double hi, bool lo_exclusive = false) {
    if (!has(key)) return;
    const YAML::Node n = node(key);
    const std::string allowed = std::string("a number in ") + (lo_exclusive ? "(" : "[") +
                                text(lo) + ", " + text(hi) + "]";
    const double x = yf::scalarAs<double>(n, name(key), file_, allowed.c_str());
    if (!(x <= hi) || !(lo_exclusive ? x > lo : x >= lo)) outOfRange(n, key, allowed);
    value = x;
  }
  template <class I>
  void integer(const char* key, I& value, long long lo, long long hi) {
    if (!has(key)) return;
    const YAML::Node n = node(key);
    const std::string allowed = "an integer in [" + std::to_string(lo) + ", " +
                                std::to_string(hi) + "]";
    const auto x = yf::scalarAs<long long>(n, name(key), file_, allowed.c_str());
    if (x < lo || x > hi) outOfRange(n, key, allowed);
    value = static_cast<I>(x);
  }
  void flag(const char* key, bool& value) {
    if (has(key)) value = yf::scalarAs<bool>(node(key), name(key), file_, "true or false");
  }
  /// A path relative to `base` (absolute paths as they are); empty text = no path.
  void path(const char* key, std::filesystem::path& value, const std::filesystem::path& base) {
    if (!has(key)) return;
    const auto s = yf::scalarAs<std::string>(node(key), name(key), file_, "a path");
    value = s.empty() ? std::filesystem::path() : base / s;
  }
  /// A string; `pattern_ok` says whether it is allowed (else the error names `allowed`).
  template <class Check>
  void word(const char* key, std::string& value, const char* allowed, Check pattern_ok) {
    if (!has(key)) return;
    const auto s = yf::scalarAs<std::string>(node(key), name(key), file_, allowed);
    if (!pattern_ok(s)) {
      throw InputError(file_, yf::yamlLine(node(key)), name(key), "'" + s + "' is not " + allowed);
    }
    value = s;
  }
  const std::string& file() const { return file_; }
  int lineOf(const char* key) const {
    return has(key) ? yf::yamlLine(node(key)) : yf::yamlLine(map_);
  }
  /// One of `names`; returns its index.
  template <std::size_t N>
  int choice(const char* key, const std::array<std::string_view, N>& names, int current) {
    if (!has(key)) return current;
    std::string allowed = "one of:";
    for (std::string_view c : names) allowed += " " + std::string(c);
    const auto s = yf::scalarAs<std::string>(node(key), name(key), file_, allowed.c_str());
    for (std::size_t i = 0; i < N; ++i) {
      if (s == names[i]) return static_cast<int>(i);
    }
    throw InputError(file_, yf::yamlLine(node(key)), name(key),
                     "unknown value '" + s + "' (allowed: " + allowed.substr(8) + ")");
  }
  /// A list of three numbers.
  void vector3(const char* key, Eigen::Vector3d& value) {
    if (!has(key)) return;
    const YAML::Node n = node(key);
    if (!n.IsSequence() || n.size() != 3) fail(key, "expected a list of three numbers");
    for (std::size_t i = 0; i < 3; ++i) {
      value[static_cast<Eigen::Index>(i)] = yf::scalarAs<double>(
          n[i], name(key) + "[" + std::to_string(i) + "]", file_, "a number");
      if (!std::isfinite(value[static_cast<Eigen::Index>(i)])) fail(key, "not a finite number");
    }
  }
  /// A string (empty allowed).
  void string(const char* key, std::string& value) {
    if (has(key)) value = yf::scalarAs<std::string>(node(key), name(key), file_, "a string");
  }
  [[noreturn]] void fail(const char* key, const std::string& what) const {
    throw InputError(file_, has(key) ? yf::yamlLine(node(key)) : yf::yamlLine(map_), name(key),
                     what);
  }

 private:
  std::string name(const char* key) const { return prefix_ + key; }
  [[noreturn]] void outOfRange(const YAML::Node& n, const char* key,
                               const std::string& allowed) const {
    throw InputError(file_, yf::yamlLine(n), name(key),
                     "out of range: " + n.Scalar() + " (allowed: " + allowed + ")");
  }

  YAML::Node map_;
  std::string file_;
  std::string prefix_;
};

constexpr std::array<std::string_view, 21> kCameraKeys{
    "type",         "id",           "pixel_format", "roi_x",         "roi_y",
    "width",        "height",       "exposure_us",  "gain",          "frame_rate_hz",
    "trigger",      "trigger_line", "buffers",      "timeout_ms",    "lost_after_ms",
    "packet_resend", "clock",       "clock_offset_ns", "latency_us", "stamp",
    "packet_socket"};
constexpr std::array<std::string_view, 18> kRobotKeys{
    "type",          "host",          "port",         "frequency_hz",  "scan_signal",
    "scan_index",    "tcp_offset_mm", "tcp_offset_rotvec_rad",         "pose_format",
    "pose_unit",     "scan_id",       "clock",        "clock_offset_ns", "stall_ms",
    "connect_timeout_ms", "backoff_max_ms", "queue_samples", "variables"};

void parseCamera(Section& cam, CameraConfig& c) {
  constexpr std::array<std::string_view, 2> kTypes{"twin", "genicam"};
  c.type = static_cast<CameraType>(cam.choice("type", kTypes, static_cast<int>(c.type)));
  GenicamOptions& g = c.genicam;
  cam.string("id", g.id);
  constexpr std::array<std::string_view, 6> kFormats{"Mono8",  "Mono10",       "Mono12",
                                                     "Mono16", "Mono10Packed", "Mono12Packed"};
  g.pixel_format = static_cast<MonoFormat>(
      cam.choice("pixel_format", kFormats, static_cast<int>(g.pixel_format)));
  cam.integer("roi_x", g.roi_x, 0, 65535);
  cam.integer("roi_y", g.roi_y, 0, 65535);
  cam.integer("width", g.width, 0, 65535);
  cam.integer("height", g.height, 0, 65535);
  if ((g.pixel_format == MonoFormat::kMono10Packed ||
       g.pixel_format == MonoFormat::kMono12Packed) && g.width % 2 != 0) {
    cam.fail("width", "must be even for a packed pixel format");
  }
  cam.real("exposure_us", g.exposure_us, 0.0, 1e7);
  if (cam.has("gain")) cam.real("gain", g.gain, 0.0, 1000.0);
  cam.real("frame_rate_hz", g.frame_rate_hz, 0.0, 100000.0);
  constexpr std::array<std::string_view, 3> kTriggers{"free_run", "software", "line"};
  g.trigger = static_cast<TriggerMode>(cam.choice("trigger", kTriggers, static_cast<int>(g.trigger)));
  cam.string("trigger_line", g.trigger_line);
  if (g.trigger == TriggerMode::kSoftware && g.frame_rate_hz <= 0.0) {
    cam.fail("frame_rate_hz", "trigger: software needs the rate lscan triggers at (> 0)");
  }
  cam.integer("buffers", g.buffers, 2, 1024);
  cam.integer("timeout_ms", g.timeout_ms, 1, 600000);
  cam.integer("lost_after_ms", g.lost_after_ms, 1, 600000);
  cam.flag("packet_resend", g.packet_resend);
  cam.flag("packet_socket", g.packet_socket);
  constexpr std::array<std::string_view, 3> kClocks{"fit", "offset", "realtime"};
  g.clock = static_cast<CameraClockMode>(cam.choice("clock", kClocks, static_cast<int>(g.clock)));
  cam.integer("clock_offset_ns", g.clock_offset_ns, std::numeric_limits<long long>::min() / 2,
              std::numeric_limits<long long>::max() / 2);
  cam.real("latency_us", g.latency_us, 0.0, 1e6);
  constexpr std::array<std::string_view, 3> kStamps{"exposure_start", "exposure_mid",
                                                    "exposure_end"};
  g.stamp = static_cast<StampPoint>(cam.choice("stamp", kStamps, static_cast<int>(g.stamp)));
}

void parseRobot(Section& rob, RobotConfig& r) {
  constexpr std::array<std::string_view, 4> kTypes{"twin", "rtde", "line_tcp", "line_udp"};
  r.type = static_cast<RobotType>(rob.choice("type", kTypes, static_cast<int>(r.type)));
  std::string host = "127.0.0.1";
  rob.string("host", host);
  if (host.empty()) rob.fail("host", "must not be empty");
  int port = r.type == RobotType::kRtde ? 30004 : 0;
  rob.integer("port", port, 1, 65535);
  if ((r.type == RobotType::kLineTcp || r.type == RobotType::kLineUdp) && !rob.has("port")) {
    rob.fail("port", "missing key: the line stream's port");
  }
  r.rtde.host = r.line.host = host;
  r.rtde.port = r.line.port = port;
  r.line.transport = r.type == RobotType::kLineUdp ? LineTransport::kUdp : LineTransport::kTcp;
  rob.real("frequency_hz", r.rtde.output_frequency_hz, 0.0, 500.0, true);
  constexpr std::array<std::string_view, 2> kSignals{"digital_output", "int_register"};
  r.rtde.scan_signal = static_cast<RtdeScanSignal>(
      rob.choice("scan_signal", kSignals, static_cast<int>(r.rtde.scan_signal)));
  rob.integer("scan_index", r.rtde.scan_index, 0,
              r.rtde.scan_signal == RtdeScanSignal::kDigitalOutputBit ? 63 : 47);
  Eigen::Vector3d t_mm = Eigen::Vector3d::Zero(), rotvec = Eigen::Vector3d::Zero();
  rob.vector3("tcp_offset_mm", t_mm);
  rob.vector3("tcp_offset_rotvec_rad", rotvec);
  r.rtde.T_end_tcp = isometryFromAxisAngle(t_mm, rotvec);
  if (rob.has("variables")) {
    // RTDE: further outputs to set up, each a variable name of UR's RTDE guide.
    const YAML::Node list = rob.node("variables");
    if (!list.IsSequence()) rob.fail("variables", "expected a list of RTDE output names");
    if (r.type != RobotType::kRtde) rob.fail("variables", "only for robot.type rtde");
    std::vector<std::string> taken = rtdeOutputVariables(r.rtde);
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string key = "robot.variables[" + std::to_string(i) + "]";
      const auto v = yf::scalarAs<std::string>(list[i], key, rob.file(), "an RTDE output name");
      const bool word = !v.empty() && std::all_of(v.begin(), v.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_';
      });
      if (!word) {
        throw InputError(rob.file(), yf::yamlLine(list[i]), key,
                         "'" + v + "' is not an RTDE output name (letters, digits, _)");
      }
      if (std::find(taken.begin(), taken.end(), v) != taken.end()) {
        throw InputError(rob.file(), yf::yamlLine(list[i]), key,
                         "'" + v + "' is set up already (timestamp, actual_TCP_pose, the scan "
                         "signal and each variable once)");
      }
      taken.push_back(v);
      r.rtde.variables.push_back(v);
    }
  }
  constexpr std::array<std::string_view, 4> kFormats{"axis_angle", "euler_zyx_deg",
                                                     "quaternion_wxyz", "matrix"};
  r.line.format.pose_format = static_cast<PoseFormat>(
      rob.choice("pose_format", kFormats, static_cast<int>(r.line.format.pose_format)));
  constexpr std::array<std::string_view, 2> kUnits{"mm", "m"};
  r.line.format.unit =
      static_cast<LengthUnit>(rob.choice("pose_unit", kUnits, static_cast<int>(r.line.format.unit)));
  rob.flag("scan_id", r.line.format.scan_id);
  if (!r.line.format.scan_id && r.type != RobotType::kRtde && r.type != RobotType::kTwin) {
    rob.fail("scan_id", "lscan run cuts frames into parts by the scan id column: it must be true");
  }
  constexpr std::array<std::string_view, 2> kClocks{"fit", "offset"};
  r.link.clock = static_cast<RobotClockMode>(rob.choice("clock", kClocks, static_cast<int>(r.link.clock)));
  rob.integer("clock_offset_ns", r.link.clock_offset_ns, std::numeric_limits<long long>::min() / 2,
              std::numeric_limits<long long>::max() / 2);
  rob.integer("stall_ms", r.link.stall_ms, 1, 600000);
  rob.integer("connect_timeout_ms", r.link.connect_timeout_ms, 1, 600000);
  rob.integer("backoff_max_ms", r.link.backoff_max_ms, 1, 600000);
  rob.integer("queue_samples", r.link.queue_samples, 16, 10'000'000);
}

LineConfig parseLineNode(const YAML::Node& root, const std::filesystem::path& file_path,
                         const std::filesystem::path& base) {
  const std::string file = file_path.string();
  if (!root.IsMap()) throw InputError(file, 1, "", "expected a map of keys");
  LineConfig c;
  c.file = file_path;
  Section top(root, file, "", kTopKeys);
  int version = 0;
  if (!top.has("format_version")) top.fail("format_version", "missing key (this lscan reads 1)");
  top.integer("format_version", version, 1, 1);
  top.path("model", c.model, base);
  if (c.model.empty()) top.fail("model", "missing key: the CAD model to register against");
  top.path("registration", c.registration, base);

  Section cal(top.node("calibration"), file, "calibration.", kCalibrationKeys);
  constexpr std::array<std::string_view, 2> kModes{"file", "on_site"};
  c.calibration.mode = static_cast<CalibrationMode>(
      cal.choice("mode", kModes, static_cast<int>(c.calibration.mode)));
  cal.path("file", c.calibration.file, base);
  cal.path("dataset", c.calibration.dataset, base);
  if (c.calibration.file.empty()) {
    cal.fail("file", c.calibration.mode == CalibrationMode::kFile
                         ? "missing key: the sensor model to read"
                         : "missing key: where the on-site calibration is written");
  }
  if (c.calibration.mode == CalibrationMode::kFile && !c.calibration.dataset.empty()) {
    cal.fail("dataset", "only with mode: on_site");
  }
  Section lim(cal.node("limits"), file, "calibration.limits.", kLimitKeys);
  CalibrationLimits& l = c.calibration.limits;
  lim.real("max_reprojection_rms_px", l.max_reprojection_rms_px, 0.0, 100.0, true);
  lim.real("max_plane_rms_mm", l.max_plane_rms_mm, 0.0, 100.0, true);
  lim.real("max_hand_eye_sigma_mm", l.max_hand_eye_sigma_mm, 0.0, 100.0, true);
  double sigma_deg = radToDeg(l.max_hand_eye_sigma_rad);
  lim.real("max_hand_eye_sigma_deg", sigma_deg, 0.0, 10.0, true);
  l.max_hand_eye_sigma_rad = degToRad(sigma_deg);

  Section twin(top.node("twin"), file, "twin.", kTwinKeys);
  TwinCellConfig& t = c.twin;
  twin.path("scenario", t.scenario, base);
  twin.integer("seed", t.seed, 0, std::numeric_limits<long long>::max());
  twin.flag("noise_free", t.noise_free);
  twin.integer("parts", t.cell.part_count, 0, 1'000'000'000);
  twin.real("exchange_s", t.cell.exchange_s, 0.0, 3600.0, true);
  double angle_min_deg = radToDeg(t.cell.angle_min_rad);
  double angle_max_deg = radToDeg(t.cell.angle_max_rad);
  twin.real("angle_min_deg", angle_min_deg, -360.0, 360.0);
  twin.real("angle_max_deg", angle_max_deg, -360.0, 360.0);
  if (angle_max_deg < angle_min_deg) {
    twin.fail("angle_max_deg", "must not be below angle_min_deg (" + text(angle_min_deg) + ")");
  }
  t.cell.angle_min_rad = degToRad(angle_min_deg);
  t.cell.angle_max_rad = degToRad(angle_max_deg);
  twin.real("placement_offset_mm", t.cell.placement_offset_mm, 0.0, 10.0);

  Section line(top.node("line"), file, "line.", kLineKeys);
  LineRunConfig& r = c.line;
  line.integer("chunk_frames", r.chunk_frames, 1, 256);
  line.integer("buffer_frames", r.buffer_frames, 1, 4096);
  constexpr std::array<std::string_view, 2> kOverflow{"block", "drop_oldest"};
  r.overflow = static_cast<pipeline::OverflowPolicy>(
      line.choice("overflow", kOverflow, static_cast<int>(r.overflow)));
  line.integer("threads", r.threads, 0, 256);
  line.real("stats_interval_s", r.stats_interval_s, 0.0, 86400.0, true);
  line.real("early_registration_share", r.early_registration_share, 0.0, 1.0);
  line.flag("early_registration_first_sweep", r.early_registration_first_sweep);

  Section cam(top.node("camera"), file, "camera.", kCameraKeys);
  parseCamera(cam, c.camera);
  Section rob(top.node("robot"), file, "robot.", kRobotKeys);
  parseRobot(rob, c.robot);
  // A device camera needs the robot's stream over the network, and the twin's camera the twin's
  // robot: the two streams of one cell.
  if ((c.camera.type == CameraType::kGenicam) != (c.robot.type != RobotType::kTwin)) {
    if (c.camera.type == CameraType::kGenicam) {
      cam.fail("type", "genicam needs a robot stream over the network (robot.type rtde, "
                       "line_tcp or line_udp)");
    }
    rob.fail("type", "a robot stream over the network needs camera.type genicam");
  }
  Section res(top.node("results"), file, "results.", kResultsKeys);
  ResultsConfig& out = c.results;
  res.path("database", out.database, base);
  if (res.has("database") && out.database.empty()) {
    res.fail("database", "must name a file (the part log is always written)");
  }
  res.real("database_max_mb", out.database_max_mb, 0.0, 1e9);
  constexpr std::array<std::string_view, 2> kSync{"full", "normal"};
  out.database_sync_full = res.choice("database_sync", kSync, 0) == 0;
  res.word("cell_id", out.cell_id, "a cell id (1 to 64 letters, digits, '_', '-', '.')",
           validCellId);
  Section mq(res.node("mqtt"), file, "results.mqtt.", kMqttKeys);
  MqttConfig& m = out.mqtt;
  m.line = res.lineOf("mqtt");
  mq.flag("enabled", m.enabled);
  mq.word("host", m.host, "a host name or IP address", validHost);
  mq.integer("port", m.port, 1, 65535);
  mq.integer("qos", m.qos, 0, 2);
  mq.integer("keepalive_s", m.keepalive_s, 5, 65535);
  mq.word("client_id", m.client_id, "a client id (up to 23 letters, digits, '_', '-')",
          [](const std::string& s) { return s.size() <= 23 && (s.empty() || validCellId(s)); });
  mq.word("username", m.username, "a user name (no control characters)", [](const std::string& s) {
    return std::none_of(s.begin(), s.end(),
                        [](char ch) { return static_cast<unsigned char>(ch) < 0x20; });
  });
  mq.path("password_file", m.password_file, base);
  if (!m.password_file.empty() && m.username.empty()) {
    mq.fail("password_file", "needs results.mqtt.username");
  }
  mq.flag("tls_insecure", m.tls_insecure);
  Section tls(mq.node("tls"), file, "results.mqtt.tls.", kTlsKeys);
  tls.path("ca_file", m.tls_ca_file, base);
  tls.path("cert_file", m.tls_cert_file, base);
  tls.path("key_file", m.tls_key_file, base);
  if (m.tls_cert_file.empty() != m.tls_key_file.empty()) {
    tls.fail(m.tls_cert_file.empty() ? "cert_file" : "key_file",
             "cert_file and key_file go together");
  }
  if (!m.tls_cert_file.empty() && m.tls_ca_file.empty()) tls.fail("ca_file", "TLS needs ca_file");
  mq.integer("reconnect_min_s", m.reconnect_min_s, 1, 3600);
  mq.integer("reconnect_max_s", m.reconnect_max_s, 1, 3600);
  if (m.reconnect_max_s < m.reconnect_min_s) {
    mq.fail("reconnect_max_s",
            "must not be below reconnect_min_s (" + std::to_string(m.reconnect_min_s) + ")");
  }
  mq.integer("max_inflight", m.max_inflight, 1, 65535);
  Section mb(res.node("modbus"), file, "results.modbus.", kModbusKeys);
  ModbusConfig& b = out.modbus;
  mb.flag("enabled", b.enabled);
  mb.word("host", b.host, "an IPv4 address to listen on", validIpv4);
  mb.integer("port", b.port, 1, 65535);
  b.port_line = mb.lineOf("port");
  mb.integer("unit_id", b.unit_id, 0, 255);
  Section http(top.node("http"), file, "http.", kHttpKeys);
  LineHttpConfig& h = c.http;
  http.flag("enabled", h.enabled);
  http.string("bind", h.bind);
  if (h.bind.empty()) http.fail("bind", "an address to listen on (127.0.0.1: this machine only)");
  http.integer("port", h.port, 0, 65535);
  http.string("token", h.token);
  http.real("live_rate_hz", h.live_rate_hz, 0.0, 60.0);
  http.real("events_hz", h.events_hz, 0.0, 60.0, true);
  http.integer("max_clients", h.max_clients, 1, 256);
  return c;
}

}  // namespace

LineConfig parseLineConfig(const std::string& yaml_text, const std::filesystem::path& file,
                           const std::filesystem::path& base_directory) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    throw InputError(file.string(), e.mark.line >= 0 ? e.mark.line + 1 : 0, "",
                     "YAML syntax error: " + e.msg);
  }
  return parseLineNode(root, file, base_directory);
}

LineConfig readLineConfig(const std::filesystem::path& path) {
  return parseLineNode(yf::loadYamlMap(path, ""), path, path.parent_path());
}

}  // namespace lscan::apps
