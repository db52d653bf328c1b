// The CSV reader: line numbers, header checks, CRLF/BOM/blank lines, and errors naming
// file:line:column.
#include "calib/csv_table.hpp"

#include <gtest/gtest.h>

#include "format_test_util.hpp"

namespace lscan::calib {
namespace {

using test::expectInputError;
using test::expectNames;
using test::TempDir;
using test::writeText;

TEST(CsvTable, ReadsFieldsWithLineNumbers) {
  TempDir dir;
  writeText(dir / "t.csv", "a,b,c\n1, 2.5 ,x\n\n-3,+4e2,\n");
  const CsvTable t = CsvTable::read(dir / "t.csv");
  ASSERT_EQ(t.header(), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(t.headerLine(), 1);
  ASSERT_EQ(t.rowCount(), 2u);
  EXPECT_EQ(t.line(0), 2);
  EXPECT_EQ(t.line(1), 4);  // the blank line 3 is skipped but counted
  EXPECT_EQ(t.integer(0, 0), 1);
  EXPECT_EQ(t.number(0, 1), 2.5);
  EXPECT_EQ(t.field(0, 2), "x");
  EXPECT_EQ(t.integer(1, 0), -3);
  EXPECT_EQ(t.number(1, 1), 400.0);
  EXPECT_TRUE(t.isEmpty(1, 2));
  EXPECT_EQ(t.column("b"), 1);
}

TEST(CsvTable, ToleratesCrLfAndByteOrderMark) {
  TempDir dir;
  writeText(dir / "t.csv", "\xEF\xBB\xBFt_ns,v\r\n10,1.5\r\n20,\r\n");
  const CsvTable t = CsvTable::read(dir / "t.csv");
  EXPECT_EQ(t.header(), (std::vector<std::string>{"t_ns", "v"}));
  ASSERT_EQ(t.rowCount(), 2u);
  EXPECT_EQ(t.integer(1, 0), 20);
  EXPECT_TRUE(t.isEmpty(1, 1));
  EXPECT_EQ(t.number(0, 1), 1.5);
}

TEST(CsvTable, WrongFieldCountNamesTheLine) {
  TempDir dir;
  writeText(dir / "t.csv", "a,b\n1,2\n3\n");
  expectNames(expectInputError([&] { CsvTable::read(dir / "t.csv"); }), "t.csv", 3, "");
}

TEST(CsvTable, BadNumbersNameLineAndColumn) {
  TempDir dir;
  writeText(dir / "t.csv", "a,b\n1,nan\n2,inf\n3,1.5x\n4,\n5,1e999\n1.5,0\n+-3,0\n");
  const CsvTable t = CsvTable::read(dir / "t.csv");
  for (std::size_t row = 0; row < 5; ++row) {
    const InputError e = expectInputError([&] { t.number(row, 1); });
    expectNames(e, "t.csv", static_cast<int>(row) + 2, "column b");
  }
  expectNames(expectInputError([&] { t.integer(5, 0); }), "t.csv", 7, "column a");
  expectNames(expectInputError([&] { t.integer(6, 0); }), "t.csv", 8, "column a");
}

TEST(CsvTable, HeaderMismatchNamesTheColumn) {
  TempDir dir;
  writeText(dir / "t.csv", "frame,t\n0,1\n");
  const CsvTable t = CsvTable::read(dir / "t.csv");
  const std::vector<std::string> expected{"frame", "t_ns"};
  const InputError e = expectInputError([&] { t.requireHeader(expected); });
  expectNames(e, "t.csv", 1, "header column 2");
  EXPECT_NE(std::string(e.what()).find("frame,t_ns"), std::string::npos);
  expectNames(expectInputError([&] { t.column("t_ns"); }), "t.csv", 1, "header");
}

TEST(CsvTable, MissingAndEmptyFilesAreErrors) {
  TempDir dir;
  expectNames(expectInputError([&] { CsvTable::read(dir / "none.csv"); }), "none.csv", 0, "");
  writeText(dir / "empty.csv", "\n\n");
  expectNames(expectInputError([&] { CsvTable::read(dir / "empty.csv"); }), "empty.csv", 0,
              "header");
}

}  // namespace
}  // namespace lscan::calib
