// The report page builder: every text is escaped, tables keep their shape, the page is written
// atomically and a bad path throws InputError naming it.

#include "apps/report/html.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "calib/input_error.hpp"

namespace lscan::report {
namespace {

namespace fs = std::filesystem;

int countOf(const std::string& haystack, const std::string& needle) {
  int n = 0;
  for (std::size_t at = haystack.find(needle); at != std::string::npos;
       at = haystack.find(needle, at + needle.size())) {
    ++n;
  }
  return n;
}

TEST(HtmlEscape, EscapesTheFiveSpecialCharacters) {
  EXPECT_EQ(htmlEscape("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&#39;");
  EXPECT_EQ(htmlEscape("plain 1.5 mm"), "plain 1.5 mm");
  EXPECT_EQ(htmlEscape(""), "");
  EXPECT_EQ(htmlEscape("&amp;"), "&amp;amp;");  // not idempotent: text is text
}

TEST(HtmlPage, NoUserTextBecomesMarkup) {
  HtmlPage page("<script>alert(1)</script>");
  page.heading("x < y & z");
  page.paragraph("\"quoted\" <b>not bold</b>");
  page.list({"<li>", "ok"});
  page.table({"name", "<value>"}, {{"a", "1 < 2"}, {"b"}});
  page.image("plots/a\"b.png", "alt <text>", "caption & more");
  page.preformatted("lscan calibrate <dataset>");
  const std::string html = page.str();
  EXPECT_EQ(html.find("<script>"), std::string::npos);
  EXPECT_EQ(html.find("<b>"), std::string::npos);
  EXPECT_NE(html.find("&lt;script&gt;alert(1)&lt;/script&gt;"), std::string::npos);
  EXPECT_NE(html.find("src=\"plots/a&quot;b.png\""), std::string::npos);
  EXPECT_NE(html.find("alt=\"alt &lt;text&gt;\""), std::string::npos);
  // The ragged row is padded: 3 rows x 2 columns.
  EXPECT_EQ(countOf(html, "<tr>"), 3);
  EXPECT_EQ(countOf(html, "<td>"), 4);
  EXPECT_EQ(countOf(html, "<th>"), 2);
  EXPECT_EQ(countOf(html, "<li>"), 2);
  EXPECT_EQ(html.rfind("</html>\n"), html.size() - 8);
}

TEST(HtmlPage, WritesAtomicallyAndNamesABadPath) {
  const fs::path dir = fs::temp_directory_path() / "lscan_html_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  HtmlPage page("Report");
  page.paragraph("hello");
  const std::string out = (dir / "index.html").string();
  page.write(out);
  std::ifstream in(out);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), page.str());
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 1);
  const std::string bad = (dir / "missing" / "index.html").string();
  try {
    page.write(bad);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), bad);
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lscan::report
