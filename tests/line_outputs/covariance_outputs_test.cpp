// The pose's covariance through `lscan run`'s outputs: on the twin, each registered part's 6x6
// covariance and per-axis 1-sigma are in its JSON line, in the part log (the sigma columns and
// the covariance text) and in the part message a real mosquitto subscriber receives; they are
// the same numbers in all three, the matrix is symmetric with a positive diagonal, and the sigmas
// are the square roots of that diagonal. Two twin seeds (different part placements), the sensor
// model with stated 1-sigma (so all three parts of the covariance are in).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include "apps/line/part_log.hpp"
#include "apps/line/part_message.hpp"
#include "calib/sensor_model_io.hpp"
#include "outputs_support.hpp"
#include "sim/scenario.hpp"

namespace lscan {
namespace {

namespace fs = std::filesystem;
using apps::PartLog;
using apps::PartRecord;
using test::Subscriber;

/// The twin's true sensor model with the 1-sigma a joint refinement states (the calibration part
/// of the covariance propagates them).
void writeTwinModelWithSigmas(const fs::path& path) {
  const sim::Scenario s = sim::defaultScenario();
  calib::SensorModel model;
  model.camera = s.camera.model;
  model.laser_plane = s.laser.plane;
  model.T_end_cam = s.T_end_cam;
  calib::CalibrationInfo info;
  info.date_utc = "2026-12-18T08:00:00Z";
  info.sigmas = {{"T_end_cam_rx_rad", 2e-4}, {"T_end_cam_ry_rad", 2e-4}, {"T_end_cam_rz_rad", 3e-4},
                 {"T_end_cam_tx_mm", 0.05},  {"T_end_cam_ty_mm", 0.05},  {"T_end_cam_tz_mm", 0.08},
                 {"plane_normal_rad", 1e-4}, {"plane_distance_mm", 0.03}};
  calib::writeSensorModel(path, model, info);
}

/// The numbers of the JSON array after `"key": [` (first occurrence from `from`).
std::vector<double> jsonArray(const std::string& json, const std::string& key,
                              std::size_t from = 0) {
  std::vector<double> out;
  const std::string k = "\"" + key + "\": [";
  const std::size_t at = json.find(k, from);
  if (at == std::string::npos) return out;
  const char* p = json.c_str() + at + k.size();
  while (*p != ']' && *p != '\0') {
    char* end = nullptr;
    const double v = std::strtod(p, &end);
    if (end == p) return {};
    out.push_back(v);
    p = end;
    while (*p == ',' || *p == ' ') ++p;
  }
  return out;
}

/// tx_mm ... rz_deg of the object after `"sigma": {` (first occurrence); empty when absent.
std::vector<double> jsonSigma(const std::string& json) {
  const std::size_t at = json.find("\"sigma\": {");
  if (at == std::string::npos) return {};
  const std::string object = json.substr(at, json.find('}', at) - at);
  std::vector<double> out;
  for (const char* name : {"tx_mm", "ty_mm", "tz_mm", "rx_deg", "ry_deg", "rz_deg"})
    out.push_back(test::jsonNumber(object, name));
  return out;
}

/// |a - b| within `rel` of their size (the JSON line prints 10 significant digits).
void expectClose(double a, double b, double rel, const std::string& what) {
  EXPECT_LE(std::abs(a - b), rel * std::max(std::abs(a), std::abs(b))) << what << ": " << a
                                                                        << " vs " << b;
}

void runAndCompare(int seed) {
  SCOPED_TRACE("twin seed " + std::to_string(seed));
  const fs::path dir = test::freshTempDir("covariance");
  test::Broker broker(dir);
  const std::string cell = "cell-c" + std::to_string(seed);
  Subscriber sub(broker.port(), "lscan/" + cell + "/part", "cov-watch", true);
  ASSERT_TRUE(sub.waitSubscribed(1, 10));
  writeTwinModelWithSigmas(dir / "calib.yaml");
  const fs::path line = test::writeLine(
      dir, "  seed: " + std::to_string(seed) + "\n  parts: 3\n  exchange_s: 0.2\n",
      "  database: results.db\n  cell_id: " + cell + "\n  mqtt:\n    enabled: true\n    port: " +
          std::to_string(broker.port()) + "\n");
  ASSERT_EQ(test::runLscan({"run", "--config", line.string(), "--as-fast-as-possible", "-q",
                            "--out", (dir / "parts.jsonl").string()},
                           dir),
            0)
      << test::readText(dir / "stderr.txt");
  const std::vector<std::string> lines = test::textLines(dir / "parts.jsonl");
  std::vector<PartRecord> logged;
  {
    const PartLog log(dir / "results.db", PartLog::Access::kReadOnly);
    logged = log.parts({});
  }
  ASSERT_EQ(lines.size(), 3u);
  ASSERT_EQ(logged.size(), 3u);
  ASSERT_TRUE(sub.waitFor([](const auto& m) { return m.size() >= 3; }, 20));
  const std::vector<Subscriber::Message> got = sub.messages();
  ASSERT_EQ(got.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    SCOPED_TRACE("part " + std::to_string(k));
    const PartRecord& r = logged[k];
    const std::string& json = lines[k];
    const std::string& message = got[k].payload;
    ASSERT_EQ(test::jsonString(json, "status"), "ok") << json;
    ASSERT_TRUE(r.has_covariance) << json;
    EXPECT_EQ(r.report_json, json);
    // The message is the part log's record (the same bytes as lscan results --json).
    EXPECT_EQ(message, apps::partMessageJson(r));
    // The matrix: symmetric, positive diagonal, the sigmas its square roots (rad -> deg).
    const std::array<double, 36>& C = r.covariance;
    for (int i = 0; i < 6; ++i) {
      EXPECT_GT(C[static_cast<std::size_t>(7 * i)], 0.0);
      for (int j = 0; j < i; ++j) {
        EXPECT_EQ(C[static_cast<std::size_t>(6 * i + j)], C[static_cast<std::size_t>(6 * j + i)])
            << i << "," << j;
      }
    }
    for (std::size_t a = 0; a < 6; ++a) {
      EXPECT_GT(r.sigma[a], 0.0) << a;
      const double unit = a < 3 ? 1.0 : 180.0 / std::numbers::pi;
      expectClose(r.sigma[a], std::sqrt(C[7 * a]) * unit, 1e-12, "sigma from the diagonal");
    }
    // The JSON line: the same matrix and sigmas (to its 10 digits), all three parts included.
    const std::vector<double> json_C = jsonArray(json, "covariance");
    ASSERT_EQ(json_C.size(), 36u) << json;
    for (std::size_t i = 0; i < 36; ++i)
      expectClose(json_C[i], C[i], 1e-9, "JSON line covariance " + std::to_string(i));
    const std::vector<double> json_sigma = jsonSigma(json);
    ASSERT_EQ(json_sigma.size(), 6u);
    for (std::size_t a = 0; a < 6; ++a)
      expectClose(json_sigma[a], r.sigma[a], 1e-9, "JSON line sigma " + std::to_string(a));
    EXPECT_NE(json.find("\"calibration_included\": true"), std::string::npos) << json;
    // The MQTT message: its sigma the log's doubles exactly, its report's matrix the JSON line's.
    const std::vector<double> mqtt_sigma = jsonSigma(message);
    ASSERT_EQ(mqtt_sigma.size(), 6u) << message;
    for (std::size_t a = 0; a < 6; ++a) EXPECT_EQ(mqtt_sigma[a], r.sigma[a]) << a;
    EXPECT_EQ(jsonArray(message, "covariance", message.find("\"report\": ")), json_C);
  }
  std::printf("[ covariance ] seed %d: part 1 sigma tx %.4f ty %.4f tz %.4f mm, rx %.4f ry %.4f "
              "rz %.4f deg\n",
              seed, logged[0].sigma[0], logged[0].sigma[1], logged[0].sigma[2],
              logged[0].sigma[3], logged[0].sigma[4], logged[0].sigma[5]);
  std::fflush(stdout);  // before the next run forks its processes
  fs::remove_all(dir);
}

TEST(CovarianceOutputs, TheSameCovarianceInThePartJsonThePartLogAndMqtt) {
  runAndCompare(3);
  runAndCompare(21);
}

}  // namespace
}  // namespace lscan
