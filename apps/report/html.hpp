#pragma once
/// A tiny builder for one self-contained report page (index.html): headings, paragraphs,
/// preformatted text, tables from rows of strings and images by relative path. Every text is
/// HTML-escaped; nothing is interpreted as markup.

#include <string>
#include <string_view>
#include <vector>

namespace lscan::report {

/// Escapes & < > " ' for HTML text and attribute values.
std::string htmlEscape(std::string_view text);

class HtmlPage {
 public:
  /// `title` becomes <title> and the top <h1>.
  explicit HtmlPage(std::string title);

  /// <h2> (level 2) .. <h4>; levels outside 2..4 are clamped.
  void heading(const std::string& text, int level = 2);
  void paragraph(const std::string& text);
  /// <pre> block, e.g. a command line or a YAML excerpt.
  void preformatted(const std::string& text);
  /// A bulleted list.
  void list(const std::vector<std::string>& items);
  /// A table: `header` may be empty; rows may be ragged (short rows are padded).
  void table(const std::vector<std::string>& header,
             const std::vector<std::vector<std::string>>& rows);
  /// An <img> by path relative to the page, with alt text and an optional caption.
  void image(const std::string& relative_path, const std::string& alt,
             const std::string& caption = "");

  /// The complete document.
  std::string str() const;
  /// Writes str() atomically (temporary file beside `path`, then rename); throws
  /// lscan::InputError naming `path` when it cannot.
  void write(const std::string& path) const;

 private:
  std::string title_;
  std::string body_;
};

/// Writes `bytes` (text or binary) to `path` atomically: a temporary file in the same directory,
/// fsync, then rename. Throws lscan::InputError naming `path` on failure; nothing is left behind.
void writeReportFile(const std::string& path, std::string_view bytes);

}  // namespace lscan::report
