#include "calib/csv_table.hpp"

#include <charconv>
#include <cmath>
#include <system_error>

#include "calib/detail/file_io.hpp"

namespace lscan::calib {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

std::string quote(std::string_view s) { return "'" + std::string(s) + "'"; }

}  // namespace

CsvTable CsvTable::read(const std::filesystem::path& path) {
  CsvTable table;
  table.file_ = path.string();
  table.text_ = detail::readWholeFile(path);
  const std::string& text = table.text_;
  std::size_t pos = 0;
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) pos = 3;  // UTF-8 byte-order mark
  int line_number = 0;
  std::vector<Span> row;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    ++line_number;
    const std::string_view line(text.data() + pos, end - pos);
    const std::size_t line_begin = pos;
    pos = end + 1;
    if (trim(line).empty()) continue;
    row.clear();
    std::size_t field_begin = 0;
    while (true) {
      std::size_t comma = line.find(',', field_begin);
      if (comma == std::string_view::npos) comma = line.size();
      std::string_view raw = line.substr(field_begin, comma - field_begin);
      const std::string_view f = trim(raw);
      const std::size_t offset =
          f.empty() ? line_begin + field_begin : static_cast<std::size_t>(f.data() - text.data());
      row.push_back({offset, f.size()});
      if (comma == line.size()) break;
      field_begin = comma + 1;
    }
    if (table.header_line_ == 0) {
      table.header_line_ = line_number;
      for (const Span& s : row) table.header_.emplace_back(text.substr(s.begin, s.size));
      continue;
    }
    if (row.size() != table.header_.size()) {
      throw InputError(table.file_, line_number, "",
                       "row has " + std::to_string(row.size()) + " fields, the header has " +
                           std::to_string(table.header_.size()));
    }
    table.row_lines_.push_back(line_number);
    table.fields_.insert(table.fields_.end(), row.begin(), row.end());
  }
  if (table.header_line_ == 0) {
    throw InputError(table.file_, 0, "header", "the file is empty (no header line)");
  }
  return table;
}

void CsvTable::requireHeader(std::span<const std::string> columns) const {
  std::string expected;
  for (const std::string& c : columns) expected += (expected.empty() ? "" : ",") + c;
  for (std::size_t i = 0; i < std::max(columns.size(), header_.size()); ++i) {
    const std::string found = i < header_.size() ? header_[i] : std::string("(none)");
    const std::string wanted = i < columns.size() ? columns[i] : std::string("(none)");
    if (found != wanted) {
      throw InputError(file_, header_line_, "header column " + std::to_string(i + 1),
                       "expected " + quote(wanted) + ", found " + quote(found) +
                           " (the header must be " + expected + ")");
    }
  }
}

int CsvTable::column(std::string_view name) const {
  for (std::size_t i = 0; i < header_.size(); ++i) {
    if (header_[i] == name) return static_cast<int>(i);
  }
  throw InputError(file_, header_line_, "header", "no column named " + quote(name));
}

std::string_view CsvTable::field(std::size_t row, int column) const {
  const Span& s = fields_[row * header_.size() + static_cast<std::size_t>(column)];
  return std::string_view(text_).substr(s.begin, s.size);
}

double CsvTable::number(std::size_t row, int column) const {
  std::string_view f = field(row, column);
  if (f.empty()) throw error(row, column, "empty field, a number is required");
  const std::string_view original = f;
  if (f.front() == '+' && f.size() > 1 && f[1] != '-') f.remove_prefix(1);
  double value = 0.0;
  const auto res = std::from_chars(f.data(), f.data() + f.size(), value);
  if (res.ec == std::errc::result_out_of_range) {
    throw error(row, column, quote(original) + " is out of the range of a double");
  }
  if (res.ec != std::errc() || res.ptr != f.data() + f.size()) {
    throw error(row, column, quote(original) + " is not a number");
  }
  if (!std::isfinite(value)) throw error(row, column, quote(original) + " is not finite");
  return value;
}

std::int64_t CsvTable::integer(std::size_t row, int column) const {
  std::string_view f = field(row, column);
  if (f.empty()) throw error(row, column, "empty field, an integer is required");
  const std::string_view original = f;
  if (f.front() == '+' && f.size() > 1 && f[1] != '-') f.remove_prefix(1);
  std::int64_t value = 0;
  const auto res = std::from_chars(f.data(), f.data() + f.size(), value);
  if (res.ec == std::errc::result_out_of_range) {
    throw error(row, column, quote(original) + " is out of the range of a 64-bit integer");
  }
  if (res.ec != std::errc() || res.ptr != f.data() + f.size()) {
    throw error(row, column, quote(original) + " is not an integer");
  }
  return value;
}

InputError CsvTable::error(std::size_t row, int column, const std::string& what) const {
  return InputError(file_, line(row), "column " + header_[static_cast<std::size_t>(column)], what);
}

}  // namespace lscan::calib
