// `lscan results DB`: the parts in a part log (apps/line/part_log.hpp) as a table, JSON lines or
// CSV; --stats: pass rate, latency and pose spread per hour.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "apps/cli_common.hpp"
#include "apps/line/part_log.hpp"
#include "apps/line/part_message.hpp"
#include "calib/input_error.hpp"

namespace lscan::apps {
namespace {
namespace results_cmd {  // (the lscan target is a unity build: names of its own)

struct ResultsOptions {
  std::string database;
  std::string since;
  std::string status;
  long limit = -1;
  bool json = false;
  bool csv = false;
  bool stats = false;
  bool events = false;
};

/// UTC seconds of "YYYY-MM-DDTHH:MM[:SS][Z]"; false when it is not that.
bool parseUtc(const std::string& s, std::int64_t& unix_s) {
  std::tm t{};
  int sec = 0;
  char z = 0;
  const int n = std::sscanf(s.c_str(), "%4d-%2d-%2dT%2d:%2d:%2d%c", &t.tm_year, &t.tm_mon,
                            &t.tm_mday, &t.tm_hour, &t.tm_min, &sec, &z);
  if (n < 5) return false;
  if (n == 7 && z != 'Z') return false;
  t.tm_year -= 1900;
  t.tm_mon -= 1;
  t.tm_sec = n >= 6 ? sec : 0;
  unix_s = static_cast<std::int64_t>(timegm(&t));
  return true;
}

/// --since: an UTC time (2026-12-18T08:00:00Z) or an age before now (90s, 30m, 8h, 2d).
std::int64_t sinceUnixNs(const std::string& s) {
  std::int64_t unix_s = 0;
  if (parseUtc(s, unix_s)) {
    // Nanoseconds since 1970 in 64 bits reach into the year 2262.
    constexpr std::int64_t kMaxS = std::numeric_limits<std::int64_t>::max() / 1'000'000'000;
    return std::clamp<std::int64_t>(unix_s, -kMaxS, kMaxS) * 1'000'000'000;
  }
  char unit = 0;
  double amount = 0;
  char extra = 0;
  if (std::sscanf(s.c_str(), "%lf%c%c", &amount, &unit, &extra) == 2 && amount >= 0) {
    const double unit_s = unit == 's'   ? 1
                          : unit == 'm' ? 60
                          : unit == 'h' ? 3600
                          : unit == 'd' ? 86400
                                        : 0;
    if (unit_s > 0) return unixNowNs() - static_cast<std::int64_t>(amount * unit_s * 1e9);
  }
  throw CLI::ValidationError("--since", "'" + s +
                                            "' is neither an UTC time (2026-12-18T08:00:00Z) "
                                            "nor an age (90s, 30m, 8h, 2d)");
}

std::string utcText(std::int64_t unix_ns, bool hour_only = false) {
  const auto t = static_cast<std::time_t>(unix_ns / 1'000'000'000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, hour_only ? "%Y-%m-%dT%H:00Z" : "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string number(double v, int decimals) { return formatFixed(v, decimals); }

void printCsv(const std::vector<PartRecord>& parts) {
  std::printf(
      "seq,key,cell_id,run,part,logged_utc,status,reason,registration,frames,points,tx_mm,ty_mm,"
      "tz_mm,rx_deg,ry_deg,rz_deg,fitness,rmse_mm,latency_ms,calibration_id,"
      "calibration_checksum,config_checksum,lscan_version,cloud_path,sigma_tx_mm,sigma_ty_mm,"
      "sigma_tz_mm,sigma_rx_deg,sigma_ry_deg,sigma_rz_deg\n");
  for (const PartRecord& r : parts) {
    std::string row = std::to_string(r.seq) + "," + csvField(partKey(r)) + "," +
                      csvField(r.cell_id) + "," + std::to_string(r.run) + "," +
                      std::to_string(r.part) + "," + utcText(r.logged_unix_ns) + "," + r.status +
                      "," + csvField(r.reason) + "," + r.registration + "," +
                      std::to_string(r.frames) + "," + std::to_string(r.points);
    for (int i = 0; i < 3; ++i) {
      row += "," + (r.has_pose ? number(r.translation_mm[static_cast<std::size_t>(i)], 4) : "");
    }
    for (int i = 0; i < 3; ++i) {
      row += "," + (r.has_pose ? number(r.euler_zyx_deg[static_cast<std::size_t>(i)], 5) : "");
    }
    row += "," + number(r.fitness, 4) + "," + number(r.rmse_mm, 4) + "," + number(r.latency_ms, 2) +
           "," + csvField(r.calibration_id) + "," + r.calibration_checksum + "," +
           r.config_checksum + "," + csvField(r.lscan_version) + "," + csvField(r.cloud_path);
    for (std::size_t i = 0; i < 6; ++i) {
      row += ',';
      if (r.has_covariance) row += formatSignificant(r.sigma[i], 6);
    }
    std::printf("%s\n", row.c_str());
  }
}

void printTable(const std::vector<PartRecord>& parts) {
  std::printf("%6s  %-24s  %-20s  %-14s  %9s %9s %9s  %8s %8s %8s  %7s  %8s\n", "seq", "key",
              "logged (UTC)", "status", "tx_mm", "ty_mm", "tz_mm", "rx_deg", "ry_deg", "rz_deg",
              "fitness", "lat_ms");
  for (const PartRecord& r : parts) {
    std::printf("%6lld  %-24s  %-20s  %-14s", static_cast<long long>(r.seq), partKey(r).c_str(),
                utcText(r.logged_unix_ns).c_str(), r.status.c_str());
    if (r.has_pose) {
      std::printf("  %9.3f %9.3f %9.3f  %8.3f %8.3f %8.3f", r.translation_mm[0],
                  r.translation_mm[1], r.translation_mm[2], r.euler_zyx_deg[0], r.euler_zyx_deg[1],
                  r.euler_zyx_deg[2]);
    } else {
      std::printf("  %9s %9s %9s  %8s %8s %8s", "-", "-", "-", "-", "-", "-");
    }
    std::printf("  %7.4f  %8.2f\n", r.fitness, r.latency_ms);
  }
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
  return v[std::clamp<std::size_t>(rank, 1, v.size()) - 1];
}

/// Sample standard deviation (NaN below two values).
double spread(const std::vector<double>& v) {
  if (v.size() < 2) return std::nan("");
  double mean = 0;
  for (double x : v) mean += x;
  mean /= static_cast<double>(v.size());
  double ss = 0;
  for (double x : v) ss += (x - mean) * (x - mean);
  return std::sqrt(ss / static_cast<double>(v.size() - 1));
}

void printStats(const std::vector<PartRecord>& parts, bool json) {
  struct Hour {
    long parts = 0, ok = 0;
    std::vector<double> latency;
    std::array<std::vector<double>, 6> pose;  // tx, ty, tz, rx, ry, rz of the ok parts
  };
  std::map<std::int64_t, Hour> hours;
  for (const PartRecord& r : parts) {
    Hour& h = hours[r.logged_unix_ns / 3'600'000'000'000];
    ++h.parts;
    h.latency.push_back(r.latency_ms);
    if (r.status == "ok") {
      ++h.ok;
      for (std::size_t i = 0; i < 3; ++i) {
        h.pose[i].push_back(r.translation_mm[i]);
        h.pose[3 + i].push_back(r.euler_zyx_deg[i]);
      }
    }
  }
  if (!json) {
    std::printf("%-18s  %6s  %6s  %7s  %8s  %8s  %8s %8s %8s  %8s %8s %8s\n", "hour (UTC)", "parts",
                "ok", "pass_%", "lat_p50", "lat_p99", "sd_tx_mm", "sd_ty_mm", "sd_tz_mm",
                "sd_rx_dg", "sd_ry_dg", "sd_rz_dg");
  }
  for (const auto& [hour, h] : hours) {
    const std::int64_t unix_ns = hour * 3'600'000'000'000;
    const double pass = 100.0 * static_cast<double>(h.ok) / static_cast<double>(h.parts);
    std::array<double, 6> sd{};
    for (std::size_t i = 0; i < 6; ++i) sd[i] = spread(h.pose[i]);
    if (json) {
      KeyValueSummary s;
      s.add("hour_utc", utcText(unix_ns, true));
      s.add("parts", h.parts);
      s.add("parts_ok", h.ok);
      s.add("pass_rate", pass / 100.0);
      s.add("latency_p50_ms", percentile(h.latency, 0.5));
      s.add("latency_p99_ms", percentile(h.latency, 0.99));
      const char* names[6] = {"sd_tx_mm",  "sd_ty_mm",  "sd_tz_mm",
                              "sd_rx_deg", "sd_ry_deg", "sd_rz_deg"};
      for (std::size_t i = 0; i < 6; ++i) s.add(names[i], sd[i]);
      s.print(true);
    } else {
      std::printf("%-18s  %6ld  %6ld  %7.1f  %8.2f  %8.2f  %8.3f %8.3f %8.3f  %8.3f %8.3f %8.3f\n",
                  utcText(unix_ns, true).c_str(), h.parts, h.ok, pass, percentile(h.latency, 0.5),
                  percentile(h.latency, 0.99), sd[0], sd[1], sd[2], sd[3], sd[4], sd[5]);
    }
  }
}

void runResults(const ResultsOptions& o) {
  if (o.json && o.csv) throw CLI::ValidationError("--csv", "either --json or --csv");
  if (o.stats && o.csv) throw CLI::ValidationError("--csv", "--stats prints a table or --json");
  PartQuery q;
  if (!o.since.empty()) q.since_unix_ns = sinceUnixNs(o.since);
  q.status = o.status;
  const PartLog log(o.database, PartLog::Access::kReadOnly);
  if (o.events) {
    for (const LineEvent& e : log.events()) {
      if (e.unix_ns < q.since_unix_ns) continue;
      if (o.json) {
        std::printf(
            "{\"seq\": %lld, \"unix_ns\": %lld, \"run\": %lld, \"kind\": \"%s\", "
            "\"detail\": \"%s\"}\n",
            static_cast<long long>(e.seq), static_cast<long long>(e.unix_ns),
            static_cast<long long>(e.run), jsonEscape(e.kind).c_str(),
            jsonEscape(e.detail).c_str());
      } else {
        std::printf("%s  run %lld  %-18s  %s\n", utcText(e.unix_ns).c_str(),
                    static_cast<long long>(e.run), e.kind.c_str(), e.detail.c_str());
      }
    }
    return;
  }
  if (o.stats) {
    printStats(log.parts(q), o.json);
    return;
  }
  // The table shows the most recent parts (20 unless --limit); exports every matching part.
  const bool table = !o.json && !o.csv;
  q.limit = o.limit >= 0 ? o.limit : (table ? 20 : -1);
  q.newest_first = true;
  std::vector<PartRecord> parts = log.parts(q);
  std::reverse(parts.begin(), parts.end());  // oldest first
  if (o.json) {
    for (const PartRecord& r : parts) std::printf("%s\n", partMessageJson(r).c_str());
  } else if (o.csv) {
    printCsv(parts);
  } else {
    printTable(parts);
  }
}

}  // namespace results_cmd
}  // namespace

void registerResultsCommand(CLI::App& app) {
  using namespace results_cmd;
  auto opts = std::make_shared<ResultsOptions>();
  CLI::App* cmd = app.add_subcommand(
      "results",
      "Show the parts in a part log (the SQLite database lscan run writes: line.yaml's "
      "results.database, docs/formats.md \"The part log\"): the most recent 20 as a table, or "
      "every matching part as JSON lines (--json: the MQTT part message, byte for byte) or CSV "
      "(--csv). --stats: parts, pass rate, latency p50/p99 and the pose spread (sample standard "
      "deviation of the ok parts) per UTC hour. --events: the line's start, stop, calibration "
      "and fault events.\n"
      "Example: lscan results build/line/results.db --since 8h --status ok --csv > parts.csv");
  cmd->add_option("database", opts->database, "the part log (e.g. build/line/results.db)")
      ->required();
  cmd->add_option("--since", opts->since,
                  "only parts logged since an UTC time (2026-12-18T08:00:00Z) or for an age (90s, "
                  "30m, 8h, 2d)");
  cmd->add_option("--status", opts->status, "only parts with this status")
      ->check(CLI::IsMember({"ok", "not_registered"}));
  cmd->add_option("--limit", opts->limit,
                  "at most this many (the most recent); default 20 for the table, all otherwise")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--json", opts->json, "JSON lines (one part message per line)");
  cmd->add_flag("--csv", opts->csv, "CSV with a header line");
  cmd->add_flag("--stats", opts->stats, "per-hour pass rate, latency and pose spread");
  cmd->add_flag("--events", opts->events, "the line's events instead of parts");
  cmd->callback([opts]() { runResults(*opts); });
}

}  // namespace lscan::apps
