// CSV that a spreadsheet opens safely (issue 29, item 11): a cell a spreadsheet would run as a
// formula (a run name or tag such as "=HYPERLINK(...)") is written as text; numbers, negative
// deltas included, stay numbers.
#include <gtest/gtest.h>

#include <sstream>

#include "table.h"

namespace cdkf::client {
namespace {

TEST(TableCsvTest, FormulaCellsAreWrittenAsText) {
  EXPECT_EQ(NeutralizedCsvCell("=HYPERLINK(\"http://x\")"), "'=HYPERLINK(\"http://x\")");
  EXPECT_EQ(NeutralizedCsvCell("+cmd|' /C calc'!A0"), "'+cmd|' /C calc'!A0");
  EXPECT_EQ(NeutralizedCsvCell("-2+3"), "'-2+3");
  EXPECT_EQ(NeutralizedCsvCell("@SUM(A1)"), "'@SUM(A1)");
  EXPECT_EQ(NeutralizedCsvCell("\t=1"), "'\t=1");
  EXPECT_EQ(NeutralizedCsvCell("-1\t"), "'-1\t");
}

TEST(TableCsvTest, NumbersAndPlainTextStayAsTheyAre) {
  for (const char* cell : {"-1.5", "+7.36", "-3", "1e-3", "-", "=", "run 4", "", "92.02"}) {
    EXPECT_EQ(NeutralizedCsvCell(cell), cell);
  }
}

TEST(TableCsvTest, PrintCsvNeutralizesAndQuotes) {
  Table t({{"name", true}, {"delta"}});
  t.Add({"=1+2", "-0.25"});
  t.Add({"a,b", "+1"});
  std::ostringstream out;
  t.PrintCsv(out);
  EXPECT_EQ(out.str(), "name,delta\r\n'=1+2,-0.25\r\n\"a,b\",+1\r\n");
}

}  // namespace
}  // namespace cdkf::client
