// Tests of the line/field helpers in cdkf/dataset/text_fields.h.
#include "cdkf/dataset/text_fields.h"

#include <gtest/gtest.h>

#include <bit>
#include <charconv>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "test_env.h"

namespace cdkf::dataset {
namespace {

using ::cdkf::testing::TempDir;

std::vector<std::string> Strings(const std::vector<std::string_view>& v) {
  return std::vector<std::string>(v.begin(), v.end());
}

void WriteRaw(const std::string& path, const std::string& contents) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  ASSERT_TRUE(out) << path;
  out << contents;
}

// Asserts that `s` is an InvalidArgument naming the file:line, the field, its index and text.
void ExpectFieldError(const Status& s, const std::string& where, const std::string& field,
                      int index, const std::string& text) {
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), Status::Code::kInvalidArgument) << s.ToString();
  const std::string& m = s.message();
  EXPECT_NE(m.find(where), std::string::npos) << m;
  EXPECT_NE(m.find("'" + field + "'"), std::string::npos) << m;
  EXPECT_NE(m.find("(" + std::to_string(index) + ")"), std::string::npos) << m;
  EXPECT_NE(m.find(text), std::string::npos) << m;
}

// ---------------------------------------------------------------------------------------------
// LineRef

TEST(LineRefTest, WhereIsFileColonLine) {
  const LineRef where{"dir/file.txt", 42};
  EXPECT_EQ(where.Where(), "dir/file.txt:42");
}

// ---------------------------------------------------------------------------------------------
// Trim

TEST(TrimTest, StripsSurroundingWhitespaceAndCarriageReturn) {
  EXPECT_EQ(Trim("abc"), "abc");
  EXPECT_EQ(Trim("  abc  "), "abc");
  EXPECT_EQ(Trim("\tabc\t"), "abc");
  EXPECT_EQ(Trim("abc\r"), "abc");
  EXPECT_EQ(Trim("abc \r\n"), "abc");
  EXPECT_EQ(Trim(" a b "), "a b");  // inner blanks are kept
}

TEST(SplitComparisonTest, SplitsAtTheFirstRunOfOperatorCharacters) {
  const auto c = SplitComparison("  samota >= 80.5 ");
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->left, "samota");
  EXPECT_EQ(c->op, ">=");
  EXPECT_EQ(c->right, "80.5");
  const auto odd = SplitComparison("a=>!b=c");  // the run as written; the value keeps the rest
  ASSERT_TRUE(odd.has_value());
  EXPECT_EQ(odd->op, "=>!");
  EXPECT_EQ(odd->right, "b=c");
  const auto empty_sides = SplitComparison("==");
  ASSERT_TRUE(empty_sides.has_value());
  EXPECT_EQ(empty_sides->left, "");
  EXPECT_EQ(empty_sides->right, "");
  EXPECT_FALSE(SplitComparison("samota 80").has_value());
}

TEST(TrimTest, AllWhitespaceOrEmptyGivesEmpty) {
  EXPECT_EQ(Trim(""), "");
  EXPECT_EQ(Trim("   "), "");
  EXPECT_EQ(Trim("\r"), "");
  EXPECT_EQ(Trim(" \t\r\n"), "");
}

// ---------------------------------------------------------------------------------------------
// SplitFields

TEST(SplitFieldsTest, CommaSplitsEveryDelimiter) {
  EXPECT_EQ(Strings(SplitFields("a,b,c", ',')), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(Strings(SplitFields("0,2,0.5", ',')), (std::vector<std::string>{"0", "2", "0.5"}));
}

TEST(SplitFieldsTest, CommaKeepsEmptyFields) {
  EXPECT_EQ(Strings(SplitFields("a,,b", ',')), (std::vector<std::string>{"a", "", "b"}));
  EXPECT_EQ(Strings(SplitFields("a,b,", ',')), (std::vector<std::string>{"a", "b", ""}));
  EXPECT_EQ(Strings(SplitFields(",a", ',')), (std::vector<std::string>{"", "a"}));
  EXPECT_EQ(SplitFields("", ',').size(), 1u);
}

TEST(SplitFieldsTest, CommaFieldsAreTrimmed) {
  EXPECT_EQ(Strings(SplitFields(" a , b\t,c \r", ',')), (std::vector<std::string>{"a", "b", "c"}));
}

TEST(SplitFieldsTest, CommaSplitsTheRealDetectionLine) {
  const auto f = SplitFields(
      "0,2,0,0,0,0,0.552363,1.7276131,1.9572484,4.295991,-20.691526,-1.1836913,-0.09900831,"
      "0.048317425,0.000000",
      ',');
  ASSERT_EQ(f.size(), 15u);
  EXPECT_EQ(f[0], "0");
  EXPECT_EQ(f[1], "2");
  EXPECT_EQ(f[6], "0.552363");
  EXPECT_EQ(f[13], "0.048317425");
  EXPECT_EQ(f[14], "0.000000");
}

TEST(SplitFieldsTest, SpaceSplitsOnRunsOfBlanksAndTabs) {
  EXPECT_EQ(Strings(SplitFields("a b c", ' ')), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(Strings(SplitFields("a   b\t\tc", ' ')), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(Strings(SplitFields(" \ta \t b  ", ' ')), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(Strings(SplitFields("a\t b", ' ')), (std::vector<std::string>{"a", "b"}));
}

TEST(SplitFieldsTest, SpaceEmptyOrBlankLineGivesNoFields) {
  EXPECT_TRUE(SplitFields("", ' ').empty());
  EXPECT_TRUE(SplitFields("   \t ", ' ').empty());
}

TEST(SplitFieldsTest, SpaceStripsTrailingCarriageReturn) {
  EXPECT_EQ(Strings(SplitFields("0000 empty 0 153\r", ' ')),
            (std::vector<std::string>{"0000", "empty", "0", "153"}));
}

// A CRLF line whose last field is followed by a blank ("a b \r", as written by tools that put a
// space after every field) must still give only the two real fields.
TEST(SplitFieldsTest, SpaceTrailingBlankThenCarriageReturnGivesNoEmptyField) {
  EXPECT_EQ(Strings(SplitFields("a b \r", ' ')), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(Strings(SplitFields("0000 empty 0 153 \r", ' ')),
            (std::vector<std::string>{"0000", "empty", "0", "153"}));
}

TEST(SplitFieldsTest, SpaceSplitsTheRealLabelLine) {
  const auto f = SplitFields(
      "0 1 Car 0 0 0 0 0 0 0 1.6980522 2.0622315 3.9799347 -20.500578 -0.978255 -0.10612263 "
      "0.026179945",
      ' ');
  ASSERT_EQ(f.size(), 17u);
  EXPECT_EQ(f[2], "Car");
  EXPECT_EQ(f[10], "1.6980522");
  EXPECT_EQ(f[16], "0.026179945");
}

// ---------------------------------------------------------------------------------------------
// ParseDouble

TEST(ParseDoubleTest, AcceptsPlainSignedAndExponentForms) {
  const LineRef where{"f.txt", 1};
  struct Case {
    const char* text;
    double value;
  } cases[] = {{"1.5", 1.5},   {"-2e3", -2000.0},   {"+3", 3.0},       {"0", 0.0},
               {"-0.0", -0.0}, {"1E2", 100.0},      {"0.000000", 0.0}, {"-20.691526", -20.691526},
               {"3", 3.0},     {"+1.25e-1", 0.125}, {"1e-300", 1e-300}};
  for (const Case& c : cases) {
    Result<double> r = ParseDouble(c.text, where, "x", 1);
    ASSERT_TRUE(r.ok()) << c.text << ": " << r.status().ToString();
    EXPECT_DOUBLE_EQ(*r, c.value) << c.text;
  }
}

// ParseDouble reads plain decimals without std::from_chars (a fast path); every value must be the
// double std::from_chars reads, bit for bit, signed zeros and the longest digit strings included.
TEST(ParseDoubleTest, ReadsEveryDecimalAsFromCharsDoes) {
  const LineRef where{"f.txt", 1};
  std::vector<std::string> texts = {"0.1",
                                    "-0",
                                    "-0.000000",
                                    "00012.5000",
                                    "0.30000000000000004",
                                    "9007199254740993",
                                    "123456789012345.6",
                                    "999999999999999",
                                    "1000000000000000",
                                    "0.0000000000000000000001",
                                    "1.",
                                    ".5",
                                    "4.35",
                                    "-20.691526",
                                    "1234567890123456789012345"};
  std::mt19937_64 rng(36);
  for (int i = 0; i < 200000; ++i) {
    std::string t = (rng() & 1) ? "-" : "";
    const int int_digits = 1 + static_cast<int>(rng() % 12);
    const int decimals = static_cast<int>(rng() % 12);
    for (int d = 0; d < int_digits; ++d) t += static_cast<char>('0' + rng() % 10);
    if (decimals > 0) t += '.';
    for (int d = 0; d < decimals; ++d) t += static_cast<char>('0' + rng() % 10);
    texts.push_back(t);
  }
  for (const std::string& t : texts) {
    double expected = 0;
    const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), expected);
    ASSERT_TRUE(ec == std::errc() && ptr == t.data() + t.size()) << t;
    Result<double> r = ParseDouble(t, where, "x", 1);
    ASSERT_TRUE(r.ok()) << t << ": " << r.status().ToString();
    ASSERT_EQ(std::bit_cast<uint64_t>(*r), std::bit_cast<uint64_t>(expected)) << t;
  }
}

TEST(ParseDoubleTest, RejectsBadTextWithFileLineFieldAndText) {
  const LineRef where{"dir/det.txt", 17};
  for (const char* text : {"abc", "1.5x", "nan", "NaN", "inf", "-inf", "infinity", "1e999",
                           "-1e999", "1,5", "1.5.2", "--1", "++3", "+", "-", "0x10", "e5"}) {
    Result<double> r = ParseDouble(text, where, "score", 7);
    ASSERT_FALSE(r.ok()) << "accepted '" << text << "' as " << *r;
    ExpectFieldError(r.status(), "dir/det.txt:17", "score", 7, std::string("'") + text + "'");
  }
}

TEST(ParseDoubleTest, RejectsEmptyText) {
  const LineRef where{"dir/det.txt", 3};
  Result<double> r = ParseDouble("", where, "h", 8);
  ASSERT_FALSE(r.ok());
  ExpectFieldError(r.status(), "dir/det.txt:3", "h", 8, "''");
}

TEST(ParseDoubleTest, ErrorMessageFollowsDocumentedLayout) {
  const LineRef where{"a.txt", 5};
  Result<double> r = ParseDouble("abc", where, "x", 11);
  ASSERT_FALSE(r.ok());
  // "<file>:<line>: field 'x' (7): ..."
  EXPECT_EQ(r.status().message().rfind("a.txt:5: field 'x' (11): ", 0), 0u) << r.status().message();
}

TEST(ParseDoubleTest, DoesNotAcceptSurroundingBlanks) {
  // Fields are trimmed by SplitFields; ParseDouble itself takes the text as is.
  const LineRef where{"f.txt", 1};
  EXPECT_FALSE(ParseDouble(" 1.5", where, "x", 1).ok());
  EXPECT_FALSE(ParseDouble("1.5 ", where, "x", 1).ok());
}

// A '+' followed by another sign is not a number.
TEST(ParseDoubleTest, RejectsPlusFollowedByMinus) {
  const LineRef where{"f.txt", 1};
  Result<double> r = ParseDouble("+-3", where, "x", 1);
  EXPECT_FALSE(r.ok()) << "accepted '+-3' as " << *r;
}

// ---------------------------------------------------------------------------------------------
// ParseIntegral

TEST(ParseIntegralTest, AcceptsIntegersAndIntegralFloats) {
  const LineRef where{"f.txt", 1};
  struct Case {
    const char* text;
    int value;
  } cases[] = {{"3", 3},
               {"3.0", 3},
               {"3e0", 3},
               {"-1", -1},
               {"0", 0},
               {"+7", 7},
               {"-0", 0},
               {"1e3", 1000},
               {"2147483647", 2147483647},
               {"-2147483648", -2147483647 - 1}};
  for (const Case& c : cases) {
    Result<int> r = ParseIntegral(c.text, where, "frame", 1);
    ASSERT_TRUE(r.ok()) << c.text << ": " << r.status().ToString();
    EXPECT_EQ(*r, c.value) << c.text;
  }
}

TEST(ParseIntegralTest, RejectsFractionalValues) {
  const LineRef where{"seq.txt", 9};
  for (const char* text : {"3.5", "0.1", "-1.5", "1e-1"}) {
    Result<int> r = ParseIntegral(text, where, "frame", 1);
    ASSERT_FALSE(r.ok()) << "accepted '" << text << "' as " << *r;
    ExpectFieldError(r.status(), "seq.txt:9", "frame", 1, std::string("'") + text + "'");
    EXPECT_NE(r.status().message().find("integer"), std::string::npos) << r.status().message();
  }
}

TEST(ParseIntegralTest, RejectsOutOfIntRange) {
  const LineRef where{"seq.txt", 2};
  for (const char* text : {"2147483648", "-2147483649", "1e10", "1e300"}) {
    Result<int> r = ParseIntegral(text, where, "last", 4);
    ASSERT_FALSE(r.ok()) << "accepted '" << text << "' as " << *r;
    ExpectFieldError(r.status(), "seq.txt:2", "last", 4, std::string("'") + text + "'");
  }
}

TEST(ParseIntegralTest, RejectsNonNumbers) {
  const LineRef where{"seq.txt", 4};
  for (const char* text : {"", "abc", "3x", "nan", "inf", "1e999"}) {
    Result<int> r = ParseIntegral(text, where, "type", 2);
    ASSERT_FALSE(r.ok()) << "accepted '" << text << "' as " << *r;
    ExpectFieldError(r.status(), "seq.txt:4", "type", 2, std::string("'") + text + "'");
  }
}

// ---------------------------------------------------------------------------------------------
// ReadLines

TEST(ReadLinesTest, ReadsLinesWithAndWithoutFinalNewline) {
  TempDir dir;
  const std::string a = dir.File("a.txt");
  WriteRaw(a, "one\ntwo\n\nfour\n");
  Result<std::vector<std::string>> r = ReadLines(a);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(*r, (std::vector<std::string>{"one", "two", "", "four"}));

  const std::string b = dir.File("b.txt");
  WriteRaw(b, "one\ntwo");
  r = ReadLines(b);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(*r, (std::vector<std::string>{"one", "two"}));
}

TEST(ReadLinesTest, EmptyFileGivesNoLines) {
  TempDir dir;
  const std::string p = dir.File("empty.txt");
  WriteRaw(p, "");
  Result<std::vector<std::string>> r = ReadLines(p);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->empty());
}

TEST(ReadLinesTest, KeepsCarriageReturnForTheParsersToTrim) {
  TempDir dir;
  const std::string p = dir.File("crlf.txt");
  WriteRaw(p, "a b\r\nc\r\n");
  Result<std::vector<std::string>> r = ReadLines(p);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ(Trim((*r)[0]), "a b");
  EXPECT_EQ(Trim((*r)[1]), "c");
}

TEST(ReadLinesTest, MissingFileIsNotFoundNamingThePath) {
  TempDir dir;
  const std::string p = dir.File("does-not-exist.txt");
  Result<std::vector<std::string>> r = ReadLines(p);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kNotFound) << r.status().ToString();
  EXPECT_NE(r.status().message().find(p), std::string::npos) << r.status().message();
}

TEST(ReadLinesTest, DirectoryIsIoError) {
  TempDir dir;
  Result<std::vector<std::string>> r = ReadLines(dir.path());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kIoError) << r.status().ToString();
  EXPECT_NE(r.status().message().find(dir.path()), std::string::npos) << r.status().message();
}

}  // namespace
}  // namespace cdkf::dataset
