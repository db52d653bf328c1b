#include "apps/report/html.hpp"

#include <algorithm>
#include <filesystem>

#include "calib/detail/file_io.hpp"
#include "calib/input_error.hpp"

namespace lscan::report {

std::string htmlEscape(std::string_view text) {
  std::string out;
  out.reserve(text.size() + text.size() / 8);
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

HtmlPage::HtmlPage(std::string title) : title_(std::move(title)) {
  body_ += "<h1>" + htmlEscape(title_) + "</h1>\n";
}

void HtmlPage::heading(const std::string& text, int level) {
  const std::string tag = "h" + std::to_string(std::clamp(level, 2, 4));
  body_ += "<" + tag + ">" + htmlEscape(text) + "</" + tag + ">\n";
}

void HtmlPage::paragraph(const std::string& text) { body_ += "<p>" + htmlEscape(text) + "</p>\n"; }

void HtmlPage::preformatted(const std::string& text) {
  body_ += "<pre>" + htmlEscape(text) + "</pre>\n";
}

void HtmlPage::list(const std::vector<std::string>& items) {
  body_ += "<ul>\n";
  for (const std::string& item : items) body_ += "<li>" + htmlEscape(item) + "</li>\n";
  body_ += "</ul>\n";
}

void HtmlPage::table(const std::vector<std::string>& header,
                     const std::vector<std::vector<std::string>>& rows) {
  std::size_t cols = header.size();
  for (const auto& row : rows) cols = std::max(cols, row.size());
  body_ += "<table>\n";
  if (!header.empty()) {
    body_ += "<tr>";
    for (std::size_t c = 0; c < cols; ++c) {
      body_ += "<th>" + (c < header.size() ? htmlEscape(header[c]) : std::string()) + "</th>";
    }
    body_ += "</tr>\n";
  }
  for (const auto& row : rows) {
    body_ += "<tr>";
    for (std::size_t c = 0; c < cols; ++c) {
      body_ += "<td>" + (c < row.size() ? htmlEscape(row[c]) : std::string()) + "</td>";
    }
    body_ += "</tr>\n";
  }
  body_ += "</table>\n";
}

void HtmlPage::image(const std::string& relative_path, const std::string& alt,
                     const std::string& caption) {
  body_ += "<figure><img src=\"" + htmlEscape(relative_path) + "\" alt=\"" + htmlEscape(alt) +
           "\">";
  if (!caption.empty()) body_ += "<figcaption>" + htmlEscape(caption) + "</figcaption>";
  body_ += "</figure>\n";
}

std::string HtmlPage::str() const {
  return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" +
         htmlEscape(title_) +
         "</title>\n<style>\n"
         "body{font-family:sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;color:#222}\n"
         "table{border-collapse:collapse;margin:1em 0}\n"
         "td,th{border:1px solid #bbb;padding:3px 8px;text-align:left;font-size:90%}\n"
         "th{background:#eee}\nimg{max-width:100%}\nfigure{margin:1em 0}\n"
         "pre{background:#f6f6f6;padding:0.5em;overflow-x:auto}\n"
         "</style>\n</head>\n<body>\n" +
         body_ + "</body>\n</html>\n";
}

void HtmlPage::write(const std::string& path) const { writeReportFile(path, str()); }

void writeReportFile(const std::string& path, std::string_view bytes) {
  std::error_code ec;
  const std::filesystem::path target(path);
  const std::filesystem::path dir = target.has_parent_path() ? target.parent_path() : ".";
  if (!std::filesystem::is_directory(dir, ec)) {
    throw InputError(path, 0, "", "cannot write: directory " + dir.string() + " does not exist");
  }
  calib::detail::writeFileAtomically(target, bytes);
}

}  // namespace lscan::report
