#include "apps/cli_common.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace lscan::apps {

std::string jsonEscape(const std::string& s) {
  std::string out;
  out.reserve(s.size() + 2);
  for (const char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out;
}

std::string formatFixed(double v, int decimals) {
  char buf[352];  // DBL_MAX in %f is 309 digits, plus the decimals asked for (clamped)
  std::snprintf(buf, sizeof buf, "%.*f", decimals < 0 ? 0 : (decimals > 30 ? 30 : decimals), v);
  return buf;
}

std::string formatSignificant(double v, int digits) {
  std::ostringstream s;
  s << std::setprecision(digits) << v;
  return s.str();
}

void KeyValueSummary::add(const std::string& key, const std::string& text) {
  items_.push_back({key, "\"" + jsonEscape(text) + "\"", text});
}

void KeyValueSummary::addReal(const std::string& key, double value) {
  const std::string text = formatSignificant(value, 10);
  items_.push_back({key, std::isfinite(value) ? text : "null", text});
}

void KeyValueSummary::print(bool json) const {
  if (json) {
    std::cout << "{";
    for (std::size_t i = 0; i < items_.size(); ++i) {
      std::cout << (i ? ", " : "") << "\"" << jsonEscape(items_[i].key) << "\": " << items_[i].json;
    }
    std::cout << "}\n";
    return;
  }
  for (const Item& item : items_) std::cout << item.key << ": " << item.text << "\n";
}

ProgressBar::ProgressBar(std::string label, long total, bool quiet)
    : label_(std::move(label)),
      total_(total > 0 ? total : 1),
      quiet_(quiet),
      tty_(isatty(STDERR_FILENO) != 0) {}

void ProgressBar::update(long done) {
  if (quiet_) return;
  const int permille = static_cast<int>(1000 * std::min(done, total_) / total_);
  if (tty_) {
    if (permille == last_permille_) return;
    constexpr int kWidth = 30;
    const int filled = permille * kWidth / 1000;
    std::fprintf(stderr, "\r%s [%.*s%*s] %3d%% (%ld/%ld)", label_.c_str(), filled,
                 "##############################", kWidth - filled, "", permille / 10, done,
                 total_);
    std::fflush(stderr);
  } else {
    // Not a terminal (a log, CI): a line at the start, every quarter, and the end.
    if (last_permille_ >= 0 && permille / 250 == last_permille_ / 250 && permille < 1000) return;
    if (permille == last_permille_) return;
    std::fprintf(stderr, "%s: %d%% (%ld/%ld)\n", label_.c_str(), permille / 10, done, total_);
  }
  last_permille_ = permille;
}

void ProgressBar::finish() {
  if (quiet_) return;
  update(total_);
  if (tty_) std::fprintf(stderr, "\n");
}

}  // namespace lscan::apps
