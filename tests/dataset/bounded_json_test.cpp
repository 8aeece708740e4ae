// Tests of cdkf/dataset/bounded_json.h: the depth and size bounds every parse of outside JSON
// goes through (issue 29: a BeginRun config nested 100,000 deep crashed the server), and the
// bounded file reads (a grid file that was a symlink to /dev/zero was read until the OOM killer
// came).
#include "cdkf/dataset/bounded_json.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/text_fields.h"
#include "test_env.h"

namespace cdkf::dataset {
namespace {

using ::cdkf::testing::TempDir;

std::string Nested(int depth, char open = '[', char close = ']') {
  return std::string(depth, open) + std::string(depth, close);
}

// {"a":{"a":...{}...}}, `depth` objects.
std::string NestedObjects(int depth) {
  std::string s;
  for (int i = 0; i < depth - 1; ++i) s += "{\"a\":";
  s += "{}";
  s += std::string(depth - 1, '}');
  return s;
}

void ExpectRefused(const Status& s, const std::string& expect) {
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), Status::Code::kInvalidArgument) << s.ToString();
  EXPECT_NE(s.message().find(expect), std::string::npos) << s.message();
}

TEST(BoundedJsonTest, AcceptsDocumentsUpToTheDepthBound) {
  Result<nlohmann::json> at = ParseJson(Nested(kMaxJsonDepth), "body");
  ASSERT_TRUE(at.ok()) << at.status().ToString();
  EXPECT_TRUE(at->is_array());
  EXPECT_TRUE(ParseJson(NestedObjects(kMaxJsonDepth), "body").ok());
  EXPECT_TRUE(ParseJson("3", "body").ok());  // a scalar has depth 0
}

TEST(BoundedJsonTest, RefusesDeeperDocumentsNamingWhereAndTheBound) {
  ExpectRefused(ParseJson(Nested(kMaxJsonDepth + 1), "begin run: the body").status(),
                "begin run: the body: JSON nested deeper than 64 levels (at byte 64)");
  ExpectRefused(ParseJson(NestedObjects(kMaxJsonDepth + 1), "cfg").status(),
                "nested deeper than 64");
  // The depth of the issue's attack: refused by the scan, before any document is built.
  ExpectRefused(ParseJson(NestedObjects(100000), "cfg").status(), "nested deeper than 64");
  ExpectRefused(ParseOrderedJson(Nested(1000000), "cfg").status(), "nested deeper than 64");
  EXPECT_TRUE(ParseJsonOrDiscarded(Nested(100000)).is_discarded());
  EXPECT_FALSE(ParseJsonOrDiscarded(Nested(3)).is_discarded());
}

TEST(BoundedJsonTest, BracketsInStringsAndEscapesDoNotCount) {
  const std::string deep_text = "\"" + Nested(1000) + "\"";
  ASSERT_TRUE(ParseJson("[" + deep_text + "]", "s").ok());
  // An escaped quote does not end the string; the brackets after it are still inside it.
  EXPECT_TRUE(
      ParseJson(R"(["\"[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[["])",
                "s", JsonBounds{1 << 20, 2})
          .ok());
  // An escaped backslash does end it.
  ExpectRefused(ParseJson(R"(["\\", [[]]])", "s", JsonBounds{1 << 20, 2}).status(),
                "nested deeper than 2");
}

TEST(BoundedJsonTest, RefusesDocumentsOverTheSizeBound) {
  ExpectRefused(ParseJson(std::string(100, ' ') + "1", "body", JsonBounds{100, 8}).status(),
                "body: JSON of 101 bytes, the limit is 100");
}

TEST(BoundedJsonTest, NamesInvalidJsonAndOutOfRangeNumbers) {
  ExpectRefused(ParseJson("{\"a\": ", "f.json").status(), "f.json: not valid JSON");
  ExpectRefused(ParseJson("[1e400]", "f.json").status(), "f.json: not valid JSON");
  ExpectRefused(ParseJson("]]]]", "f.json").status(), "not valid JSON");  // unbalanced closes
}

// The configuration parser (cdkf track --config, BeginRun's config, sweep's grid points) goes
// through the bound.
TEST(BoundedJsonTest, DeepConfigurationIsRefusedNotCrashed) {
  std::string deep = "{\"tracker\": " + NestedObjects(100000) + "}";
  Result<tracker::CdkfParams> p = ParseConfig(deep, "run configuration");
  ExpectRefused(p.status(), "run configuration: JSON nested deeper than 64 levels");
}

TEST(BoundedFileTest, ReadsARegularFile) {
  TempDir tmp;
  std::ofstream(tmp.File("a.json")) << "{\"x\": 1}";
  Result<std::string> text = ReadBoundedFile(tmp.File("a.json"), 100, "--config");
  ASSERT_TRUE(text.ok()) << text.status().ToString();
  EXPECT_EQ(*text, "{\"x\": 1}");
}

TEST(BoundedFileTest, RefusesDevicesFifosAndFolders) {
  TempDir tmp;
  // The issue's attack: a grid file that is a symlink to /dev/zero.
  std::filesystem::create_symlink("/dev/zero", tmp.File("grid.json"));
  ExpectRefused(
      ReadBoundedFile(tmp.File("grid.json"), 1 << 20, "the grid file").status(),
      "the grid file " + tmp.File("grid.json") + ": is a character device, not a regular file");
  ASSERT_EQ(::mkfifo(tmp.File("fifo").c_str(), 0600), 0);
  ExpectRefused(ReadBoundedFile(tmp.File("fifo"), 1 << 20).status(), ": is a FIFO");
  ExpectRefused(ReadBoundedFile(tmp.path(), 1 << 20).status(), ": is a directory");
  const Result<std::string> missing = ReadBoundedFile(tmp.File("none"), 10, "--baseline");
  EXPECT_EQ(missing.status().code(), Status::Code::kNotFound);
  EXPECT_NE(missing.status().message().find("--baseline " + tmp.File("none") + ": no such file"),
            std::string::npos);
}

TEST(BoundedFileTest, RefusesAFileOverTheBound) {
  TempDir tmp;
  std::ofstream(tmp.File("big")) << std::string(1001, 'x');
  ExpectRefused(ReadBoundedFile(tmp.File("big"), 1000).status(),
                "is 1001 bytes, the limit is 1000");
}

// Detection, label, seqmap and config files all come through ReadLines.
TEST(BoundedFileTest, ReadLinesRefusesDevicesAndOversizedFiles) {
  TempDir tmp;
  std::filesystem::create_symlink("/dev/zero", tmp.File("0000.txt"));
  Result<std::vector<std::string>> zero = ReadLines(tmp.File("0000.txt"));
  ASSERT_FALSE(zero.ok());
  EXPECT_EQ(zero.status().code(), Status::Code::kIoError);
  EXPECT_NE(zero.status().message().find("is a character device"), std::string::npos);
  std::ofstream(tmp.File("big.txt")) << "a\nb\nc\n";
  EXPECT_FALSE(ReadLines(tmp.File("big.txt"), 5).ok());
  Result<std::vector<std::string>> lines = ReadLines(tmp.File("big.txt"), 6);
  ASSERT_TRUE(lines.ok());
  EXPECT_EQ(*lines, (std::vector<std::string>{"a", "b", "c"}));
}

TEST(BoundedFileTest, ReadLinesSplitsAsGetlineDid) {
  TempDir tmp;
  const auto lines_of = [&](const std::string& text) {
    std::ofstream(tmp.File("f"), std::ios::binary | std::ios::trunc) << text;
    return ReadLines(tmp.File("f")).value();
  };
  EXPECT_EQ(lines_of(""), std::vector<std::string>{});
  EXPECT_EQ(lines_of("\n"), std::vector<std::string>{""});
  EXPECT_EQ(lines_of("a"), std::vector<std::string>{"a"});
  EXPECT_EQ(lines_of("a\n\nb"), (std::vector<std::string>{"a", "", "b"}));
  EXPECT_EQ(lines_of("a\r\nb\n"), (std::vector<std::string>{"a\r", "b"}));
}

}  // namespace
}  // namespace cdkf::dataset
