#include "apps/config/config_entry.hpp"

#include "apps/config/config_fields.hpp"

namespace lscan::apps {

std::string ConfigEntry::allowed() const {
  using config_detail::formatReal;
  switch (kind) {
    case Kind::kInteger:
      return "an integer in [" + formatReal(min) + ", " + formatReal(max) + "]";
    case Kind::kReal:
      return std::string("a number in ") + (min_exclusive ? "(" : "[") + formatReal(min) + ", " +
             formatReal(max) + "]";
    case Kind::kFlag:
      return "true or false";
    case Kind::kChoice: {
      std::string list;
      for (const std::string& c : choices) list += (list.empty() ? "" : ", ") + c;
      return "one of: " + list;
    }
  }
  return "";
}

std::string configEntriesYaml(const std::vector<ConfigEntry>& entries) {
  std::string out;
  std::string section;
  for (const ConfigEntry& e : entries) {
    if (e.section != section) {
      section = e.section;
      out += section + ":\n";
    }
    out += "  " + e.key + ": " + e.value + "\n";
  }
  return out;
}

// Section names, keys and choice names are identifiers and values are numbers or identifiers:
// nothing to escape in the JSON text.
std::string configEntriesJson(const std::vector<ConfigEntry>& entries) {
  std::string out = "{";
  std::string section;
  for (const ConfigEntry& e : entries) {
    if (e.section != section) {
      out += section.empty() ? "" : "}, ";
      section = e.section;
      out += "\"" + section + "\": {";
    } else {
      out += ", ";
    }
    const bool quoted = e.kind == ConfigEntry::Kind::kChoice;
    out += "\"" + e.key + "\": " + (quoted ? "\"" + e.value + "\"" : e.value);
  }
  out += section.empty() ? "}" : "}}";
  return out;
}

}  // namespace lscan::apps
