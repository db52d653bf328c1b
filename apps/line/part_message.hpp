#pragma once
/// A logged part as one JSON message: what `lscan results --json` prints and what the MQTT
/// publisher sends on lscan/<cell_id>/part, byte for byte the same (docs/formats.md, "MQTT").
/// And the record the line logs for a finished part.

#include <string>

#include "apps/line/line_runner.hpp"
#include "apps/line/part_log.hpp"

namespace lscan::apps {

/// The `schema` field of a part message.
inline constexpr const char* kPartMessageSchema = "lscan.part/1";

/// What the line adds to every part it logs.
struct PartContext {
  std::string cell_id;
  std::int64_t run = 0;
  std::string calibration_id, calibration_checksum, config_checksum, lscan_version;
};

/// The record of a finished part (its JSON line, the pose's columns and the context).
PartRecord partRecordOf(const PartReport& report, const PartContext& context,
                        std::int64_t logged_unix_ns);

/// The part's stable key "<cell_id>/<run>/<part>": unique in a database and across cells with
/// distinct ids; consumers de-duplicate by it (delivery is at least once).
std::string partKey(const PartRecord& record);

/// One JSON object on one line: schema, key, seq, cell_id, run, part, logged_unix_ns, the
/// context's fields, cloud_path (null when not kept), sigma (the pose's per-axis 1-sigma as the
/// log holds them, null without a covariance) and report (the part's JSON line as is).
std::string partMessageJson(const PartRecord& record);

/// 64-bit FNV-1a of a file's bytes, as 16 hex digits; "" when it cannot be read.
std::string fileChecksum(const std::filesystem::path& path);

}  // namespace lscan::apps
