#pragma once
/// One key of a configuration file as the readers and `lscan config show` see it: its full name,
/// its value as written in YAML, and what is allowed. Lists of entries describe a whole file.

#include <string>
#include <vector>

namespace lscan::apps {

struct ConfigEntry {
  enum class Kind { kInteger, kReal, kFlag, kChoice };
  std::string section;  ///< top-level map ("profile_filter")
  std::string key;      ///< key inside it ("max_deviation_px")
  Kind kind = Kind::kReal;
  std::string value;  ///< as YAML text: shortest exact decimal, true/false, or a choice's name
  double min = 0.0;   ///< kInteger, kReal: allowed range
  double max = 0.0;
  bool min_exclusive = false;        ///< the range is (min, max] instead of [min, max]
  std::vector<std::string> choices;  ///< kChoice: the allowed names

  std::string name() const { return section + "." + key; }
  /// "an integer in [0, 255]", "a number in (0, 1e+06]", "true or false", "one of: a, b".
  std::string allowed() const;
};

/// Entries as YAML ("section:\n  key: value\n"), readable back by the config readers.
std::string configEntriesYaml(const std::vector<ConfigEntry>& entries);
/// Entries as one JSON object {"section": {"key": value}} (choices as strings).
std::string configEntriesJson(const std::vector<ConfigEntry>& entries);

}  // namespace lscan::apps
