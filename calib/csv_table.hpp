#pragma once
/// A small CSV reader for lscan's tables (captures.csv, frames.csv, robot.csv; docs/formats.md,
/// "CSV files"): a header line, then rows of fields, each row tied to its 1-based line number so
/// that every error names file, line and column.
///
/// Rules: fields are separated by commas, no quoting (a field cannot contain a comma); spaces and
/// tabs around a field are trimmed; CRLF line ends and a leading UTF-8 byte-order mark are
/// tolerated; blank lines are skipped; every row has exactly as many fields as the header.

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "calib/input_error.hpp"

namespace lscan::calib {

class CsvTable {
 public:
  /// Reads and splits the whole file. Throws InputError when the file is missing, has no header,
  /// or a row has the wrong number of fields.
  static CsvTable read(const std::filesystem::path& path);

  /// The file name used in errors (the path as given).
  const std::string& file() const { return file_; }
  const std::vector<std::string>& header() const { return header_; }
  int headerLine() const { return header_line_; }
  int columnCount() const { return static_cast<int>(header_.size()); }
  std::size_t rowCount() const { return row_lines_.size(); }
  /// 1-based line number of a row in the file.
  int line(std::size_t row) const { return row_lines_[row]; }

  /// Throws InputError (header line, first differing column) unless the header is `columns`.
  void requireHeader(std::span<const std::string> columns) const;
  /// Index of the column named `name`; throws InputError naming the header line when absent.
  int column(std::string_view name) const;

  /// The trimmed text of a field. Precondition: row < rowCount(), 0 <= column < columnCount().
  std::string_view field(std::size_t row, int column) const;
  bool isEmpty(std::size_t row, int column) const { return field(row, column).empty(); }
  /// A finite double ("1.5", "-2e-3", "+4"); throws InputError naming file, line and column
  /// when empty, not a number, or NaN/inf.
  double number(std::size_t row, int column) const;
  /// A decimal integer in int64 range; throws InputError like number().
  std::int64_t integer(std::size_t row, int column) const;

  /// The error to throw for a field: file, the row's line, "column NAME", `what`.
  InputError error(std::size_t row, int column, const std::string& what) const;

 private:
  struct Span {
    std::size_t begin;
    std::size_t size;
  };
  std::string file_;
  std::string text_;
  std::vector<std::string> header_;
  int header_line_ = 0;
  std::vector<int> row_lines_;
  std::vector<Span> fields_;  ///< rowCount() * columnCount(), row-major
};

}  // namespace lscan::calib
