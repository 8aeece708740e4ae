// Tests of the AB3DMOT / KITTI tracking file formats in cdkf/dataset/kitti_io.h.
#include "cdkf/dataset/kitti_io.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "test_env.h"

namespace cdkf::dataset {
namespace {

using ::cdkf::testing::TempDir;

void WriteRaw(const std::string& path, const std::string& contents) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  ASSERT_TRUE(out) << path;
  out << contents;
}

bool Contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

// Asserts an InvalidArgument whose message names `path:line` and the field '<field>'.
void ExpectLineError(const Status& s, const std::string& path, int line, const std::string& field) {
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), Status::Code::kInvalidArgument) << s.ToString();
  EXPECT_TRUE(Contains(s.message(), path + ":" + std::to_string(line))) << s.message();
  if (!field.empty()) {
    EXPECT_TRUE(Contains(s.message(), "'" + field + "'")) << s.message();
  }
}

std::string Join(const std::vector<std::string>& fields, char sep) {
  std::string out;
  for (size_t i = 0; i < fields.size(); ++i) {
    if (i) out += sep;
    out += fields[i];
  }
  return out;
}

// =============================================================================================
// ReadSeqmap

TEST(ReadSeqmapTest, ReadsEntries) {
  TempDir dir;
  const std::string p = dir.File("seqmap.txt");
  WriteRaw(p, "0000 empty 0 153\n0001 empty 0 9\n0007 empty 5 5\n");
  Result<std::vector<SeqmapEntry>> r = ReadSeqmap(p);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 3u);
  EXPECT_EQ((*r)[0].name, "0000");
  EXPECT_EQ((*r)[0].first, 0);
  EXPECT_EQ((*r)[0].last, 153);
  EXPECT_EQ((*r)[0].num_frames(), 154);
  EXPECT_EQ((*r)[1].name, "0001");
  EXPECT_EQ((*r)[1].num_frames(), 10);
  EXPECT_EQ((*r)[2].name, "0007");
  EXPECT_EQ((*r)[2].first, 5);
  EXPECT_EQ((*r)[2].last, 5);
  EXPECT_EQ((*r)[2].num_frames(), 1);
}

TEST(ReadSeqmapTest, SkipsBlankLinesCommentsAndToleratesCrlfAndTabs) {
  TempDir dir;
  const std::string p = dir.File("seqmap.txt");
  WriteRaw(p,
           "# V2V4Real test split\n\n   \n0000\tempty  0   99\r\n# 0001 empty 0 5\n"
           "0002 empty 3 7");
  Result<std::vector<SeqmapEntry>> r = ReadSeqmap(p);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ((*r)[0].name, "0000");
  EXPECT_EQ((*r)[0].num_frames(), 100);
  EXPECT_EQ((*r)[1].name, "0002");
  EXPECT_EQ((*r)[1].first, 3);
  EXPECT_EQ((*r)[1].last, 7);
  EXPECT_EQ((*r)[1].num_frames(), 5);
}

TEST(ReadSeqmapTest, EmptyFileGivesNoEntries) {
  TempDir dir;
  const std::string p = dir.File("seqmap.txt");
  WriteRaw(p, "");
  Result<std::vector<SeqmapEntry>> r = ReadSeqmap(p);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->empty());
}

TEST(ReadSeqmapTest, MissingFileIsNotFound) {
  TempDir dir;
  Result<std::vector<SeqmapEntry>> r = ReadSeqmap(dir.File("nope.txt"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kNotFound) << r.status().ToString();
}

TEST(ReadSeqmapTest, WrongFieldCountIsErrorNamingLine) {
  TempDir dir;
  const std::string p = dir.File("seqmap.txt");
  for (const char* bad : {"0000 empty 0", "0000 empty 0 10 20", "0000", "0000 0 10"}) {
    WriteRaw(p, std::string("# header\n0001 empty 0 3\n") + bad + "\n");
    Result<std::vector<SeqmapEntry>> r = ReadSeqmap(p);
    ASSERT_FALSE(r.ok()) << bad;
    ExpectLineError(r.status(), p, 3, "");
    EXPECT_TRUE(Contains(r.status().message(), "4 fields")) << r.status().message();
  }
}

TEST(ReadSeqmapTest, NonIntegerFrameIsErrorNamingField) {
  TempDir dir;
  const std::string p = dir.File("seqmap.txt");
  struct Case {
    const char* line;
    const char* field;
    const char* text;
  } cases[] = {{"0000 empty x 10", "first", "x"},
               {"0000 empty 0.5 10", "first", "0.5"},
               {"0000 empty 0 ten", "last", "ten"},
               {"0000 empty 0 10.5", "last", "10.5"},
               {"0000 empty 0 nan", "last", "nan"}};
  for (const Case& c : cases) {
    WriteRaw(p, std::string("0001 empty 0 3\n") + c.line + "\n");
    Result<std::vector<SeqmapEntry>> r = ReadSeqmap(p);
    ASSERT_FALSE(r.ok()) << c.line;
    ExpectLineError(r.status(), p, 2, c.field);
    EXPECT_TRUE(Contains(r.status().message(), std::string("'") + c.text + "'"))
        << r.status().message();
  }
}

TEST(ReadSeqmapTest, IntegralFloatFramesAreAccepted) {
  TempDir dir;
  const std::string p = dir.File("seqmap.txt");
  WriteRaw(p, "0000 empty 0.0 10.0\n");
  Result<std::vector<SeqmapEntry>> r = ReadSeqmap(p);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 1u);
  EXPECT_EQ((*r)[0].num_frames(), 11);
}

TEST(ReadSeqmapTest, LastBeforeFirstIsError) {
  TempDir dir;
  const std::string p = dir.File("seqmap.txt");
  WriteRaw(p, "0000 empty 0 3\n0001 empty 10 9\n");
  Result<std::vector<SeqmapEntry>> r = ReadSeqmap(p);
  ASSERT_FALSE(r.ok());
  ExpectLineError(r.status(), p, 2, "last");
  EXPECT_TRUE(Contains(r.status().message(), "10")) << r.status().message();
  EXPECT_TRUE(Contains(r.status().message(), "9")) << r.status().message();
}

TEST(ReadSeqmapTest, NegativeFirstIsError) {
  TempDir dir;
  const std::string p = dir.File("seqmap.txt");
  WriteRaw(p, "0000 empty -1 3\n");
  Result<std::vector<SeqmapEntry>> r = ReadSeqmap(p);
  ASSERT_FALSE(r.ok());
  ExpectLineError(r.status(), p, 1, "");
}

TEST(ReadSeqmapTest, DuplicateSequenceIsErrorNamingBothLines) {
  TempDir dir;
  const std::string p = dir.File("seqmap.txt");
  WriteRaw(p, "0000 empty 0 3\n0001 empty 0 4\n\n0000 empty 0 5\n");
  Result<std::vector<SeqmapEntry>> r = ReadSeqmap(p);
  ASSERT_FALSE(r.ok());
  ExpectLineError(r.status(), p, 4, "");
  EXPECT_TRUE(Contains(r.status().message(), "'0000'")) << r.status().message();
  EXPECT_TRUE(Contains(r.status().message(), "line 1")) << r.status().message();
}

TEST(ReadSeqmapTest, PathLikeSequenceNameIsError) {
  TempDir dir;
  const std::string p = dir.File("seqmap.txt");
  for (const char* bad : {"../0000 empty 0 3", "a/b empty 0 3", ". empty 0 3", ".. empty 0 3"}) {
    WriteRaw(p, std::string(bad) + "\n");
    Result<std::vector<SeqmapEntry>> r = ReadSeqmap(p);
    ASSERT_FALSE(r.ok()) << bad;
    ExpectLineError(r.status(), p, 1, "sequence");
  }
}

// =============================================================================================
// ReadDetections

// Columns of the AB3DMOT detection file, 1-based index = position + 1.
const std::vector<std::string> kDetColumns = {"frame", "type", "x1", "y1", "x2", "y2", "score", "h",
                                              "w",     "l",    "x",  "y",  "z",  "ry", "alpha"};

// A valid line with a distinct value in every column.
std::vector<std::string> GoodDetFields() {
  return {"4",          "2",          "11.5",        "12.25",       "13.75",
          "14.125",     "0.552363",   "1.7276131",   "1.9572484",   "4.295991",
          "-20.691526", "-1.1836913", "-0.09900831", "0.048317425", "-0.25"};
}

TEST(ReadDetectionsTest, ParsesEveryColumnIntoTheRightMember) {
  TempDir dir;
  const std::string p = dir.File("det.txt");
  WriteRaw(p, Join(GoodDetFields(), ',') + "\n");
  Result<std::vector<DetectionRow>> r = ReadDetections(p);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 1u);
  const DetectionRow& row = (*r)[0];
  EXPECT_EQ(row.frame, 4);
  const tracker::Detection& d = row.detection;
  EXPECT_EQ(d.type, 2);
  EXPECT_DOUBLE_EQ(d.x1, 11.5);
  EXPECT_DOUBLE_EQ(d.y1, 12.25);
  EXPECT_DOUBLE_EQ(d.x2, 13.75);
  EXPECT_DOUBLE_EQ(d.y2, 14.125);
  EXPECT_DOUBLE_EQ(d.score, 0.552363);
  EXPECT_DOUBLE_EQ(d.box.h, 1.7276131);
  EXPECT_DOUBLE_EQ(d.box.w, 1.9572484);
  EXPECT_DOUBLE_EQ(d.box.l, 4.295991);
  EXPECT_DOUBLE_EQ(d.box.x, -20.691526);
  EXPECT_DOUBLE_EQ(d.box.y, -1.1836913);
  EXPECT_DOUBLE_EQ(d.box.z, -0.09900831);
  EXPECT_DOUBLE_EQ(d.box.yaw, 0.048317425);
  EXPECT_DOUBLE_EQ(d.alpha, -0.25);
}

TEST(ReadDetectionsTest, ParsesTheRealLineAndAllTypes) {
  TempDir dir;
  const std::string p = dir.File("det.txt");
  WriteRaw(p,
           "0,2,0,0,0,0,0.552363,1.7276131,1.9572484,4.295991,-20.691526,-1.1836913,-0.09900831,"
           "0.048317425,0.000000\n"
           "# a comment\n"
           "\n"
           "1,1,0,0,0,0,0.9,1.7,0.6,0.8,1,2,3,0.1,0\r\n"
           "1 , 3 , 0,0,0,0, 0.5 ,1.7,0.6,1.8,1,2,3,0.1,0\n"
           "2.0,2.0,0,0,0,0,0.5,1.5,1.6,3.9,1,2,3,-3.1,0");  // no final newline
  Result<std::vector<DetectionRow>> r = ReadDetections(p);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 4u);
  EXPECT_EQ((*r)[0].frame, 0);
  EXPECT_EQ((*r)[0].detection.type, 2);
  EXPECT_DOUBLE_EQ((*r)[0].detection.box.l, 4.295991);
  EXPECT_DOUBLE_EQ((*r)[0].detection.alpha, 0.0);
  EXPECT_EQ((*r)[1].frame, 1);
  EXPECT_EQ((*r)[1].detection.type, 1);
  EXPECT_DOUBLE_EQ((*r)[1].detection.alpha, 0.0);
  EXPECT_EQ((*r)[2].frame, 1);
  EXPECT_EQ((*r)[2].detection.type, 3);
  EXPECT_DOUBLE_EQ((*r)[2].detection.score, 0.5);
  EXPECT_EQ((*r)[3].frame, 2);
  EXPECT_EQ((*r)[3].detection.type, 2);
  EXPECT_DOUBLE_EQ((*r)[3].detection.box.yaw, -3.1);
}

TEST(ReadDetectionsTest, MissingFileIsEmpty) {
  TempDir dir;
  Result<std::vector<DetectionRow>> r = ReadDetections(dir.File("no-such-file.txt"));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->empty());
}

TEST(ReadDetectionsTest, EmptyOrCommentOnlyFileIsEmpty) {
  TempDir dir;
  const std::string p = dir.File("det.txt");
  for (const char* contents : {"", "\n", "\n\n  \n", "# only a comment\n\r\n"}) {
    WriteRaw(p, contents);
    Result<std::vector<DetectionRow>> r = ReadDetections(p);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_TRUE(r->empty());
  }
}

TEST(ReadDetectionsTest, DirectoryIsIoError) {
  TempDir dir;
  Result<std::vector<DetectionRow>> r = ReadDetections(dir.path());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kIoError) << r.status().ToString();
}

// Writes a good line, a comment and `bad` (line 3) and expects an error naming line 3 and `field`.
void ExpectBadDetLine(const std::string& bad, const std::string& field, const std::string& what) {
  TempDir dir;
  const std::string p = dir.File("det.txt");
  WriteRaw(p, Join(GoodDetFields(), ',') + "\n# comment\n" + bad + "\n" +
                  Join(GoodDetFields(), ',') + "\n");
  Result<std::vector<DetectionRow>> r = ReadDetections(p);
  ASSERT_FALSE(r.ok()) << what << ": accepted '" << bad << "' (" << r->size() << " rows)";
  ExpectLineError(r.status(), p, 3, field);
}

TEST(ReadDetectionsTest, WrongFieldCountIsError) {
  std::vector<std::string> f = GoodDetFields();
  std::vector<std::string> f14(f.begin(), f.end() - 1);
  ExpectBadDetLine(Join(f14, ','), "", "14 fields");
  std::vector<std::string> f16 = f;
  f16.push_back("0");
  ExpectBadDetLine(Join(f16, ','), "", "16 fields");
  ExpectBadDetLine(Join(f, ',') + ",", "", "trailing comma");
  ExpectBadDetLine(Join(f, ' '), "", "space-separated");
  ExpectBadDetLine("1", "", "one field");
}

TEST(ReadDetectionsTest, WrongFieldCountMessageGivesCounts) {
  TempDir dir;
  const std::string p = dir.File("det.txt");
  std::vector<std::string> f = GoodDetFields();
  f.pop_back();
  WriteRaw(p, Join(f, ',') + "\n");
  Result<std::vector<DetectionRow>> r = ReadDetections(p);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Contains(r.status().message(), "15")) << r.status().message();
  EXPECT_TRUE(Contains(r.status().message(), "14")) << r.status().message();
}

TEST(ReadDetectionsTest, NonNumericValueInEachColumnIsErrorNamingTheColumn) {
  for (size_t k = 0; k < kDetColumns.size(); ++k) {
    for (const char* bad : {"abc", "", "1.5x", "nan", "inf", "-inf", "1e999"}) {
      std::vector<std::string> f = GoodDetFields();
      f[k] = bad;
      SCOPED_TRACE("column " + kDetColumns[k] + " = '" + bad + "'");
      ExpectBadDetLine(Join(f, ','), kDetColumns[k], "bad value");
    }
  }
}

TEST(ReadDetectionsTest, NonPositiveSizeIsErrorNamingTheFileColumn) {
  // h, w, l are columns 8, 9, 10 (1-based).
  const struct {
    size_t index;
    const char* name;
  } sizes[] = {{7, "h"}, {8, "w"}, {9, "l"}};
  for (const auto& s : sizes) {
    for (const char* bad : {"0", "-0", "-1.5", "0.0", "-1e-9"}) {
      std::vector<std::string> f = GoodDetFields();
      f[s.index] = bad;
      SCOPED_TRACE(std::string(s.name) + " = " + bad);
      TempDir dir;
      const std::string p = dir.File("det.txt");
      WriteRaw(p, "\n" + Join(f, ',') + "\n");
      Result<std::vector<DetectionRow>> r = ReadDetections(p);
      ASSERT_FALSE(r.ok());
      ExpectLineError(r.status(), p, 2, s.name);
      EXPECT_TRUE(Contains(r.status().message(), std::string("field '") + s.name + "' (" +
                                                     std::to_string(s.index + 1) + ")"))
          << r.status().message();
    }
  }
}

TEST(ReadDetectionsTest, UnknownTypeIsError) {
  for (const char* bad : {"7", "0", "4", "-1", "2.5"}) {
    std::vector<std::string> f = GoodDetFields();
    f[1] = bad;
    SCOPED_TRACE(std::string("type = ") + bad);
    ExpectBadDetLine(Join(f, ','), "type", "unknown type");
  }
}

TEST(ReadDetectionsTest, UnknownTypeMessageGivesTheId) {
  TempDir dir;
  const std::string p = dir.File("det.txt");
  std::vector<std::string> f = GoodDetFields();
  f[1] = "7";
  WriteRaw(p, Join(f, ',') + "\n");
  Result<std::vector<DetectionRow>> r = ReadDetections(p);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Contains(r.status().message(), "7")) << r.status().message();
}

TEST(ReadDetectionsTest, NegativeOrNonIntegerFrameIsError) {
  for (const char* bad : {"-1", "-5", "1.5", "0.5", "1e10"}) {
    std::vector<std::string> f = GoodDetFields();
    f[0] = bad;
    SCOPED_TRACE(std::string("frame = ") + bad);
    ExpectBadDetLine(Join(f, ','), "frame", "bad frame");
  }
}

TEST(ReadDetectionsTest, IntegralFloatFrameAndTypeAreAccepted) {
  TempDir dir;
  const std::string p = dir.File("det.txt");
  std::vector<std::string> f = GoodDetFields();
  f[0] = "12.0";
  f[1] = "3.0";
  WriteRaw(p, Join(f, ',') + "\n");
  Result<std::vector<DetectionRow>> r = ReadDetections(p);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 1u);
  EXPECT_EQ((*r)[0].frame, 12);
  EXPECT_EQ((*r)[0].detection.type, 3);
}

TEST(ReadDetectionsTest, NegativePositionsAndAnglesAreLegal) {
  TempDir dir;
  const std::string p = dir.File("det.txt");
  WriteRaw(p, "0,1,-1,-2,-3,-4,-0.5,1,1,1,-100,-200,-300,-3.14,-1.5\n");
  Result<std::vector<DetectionRow>> r = ReadDetections(p);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 1u);
  EXPECT_DOUBLE_EQ((*r)[0].detection.box.z, -300);
  EXPECT_DOUBLE_EQ((*r)[0].detection.score, -0.5);
}

// =============================================================================================
// GroupByFrame

tracker::Detection DetWithScore(double score) {
  tracker::Detection d;
  d.box = Box3D{1, 2, 3, 4, 2, 1.5, 0};
  d.score = score;
  return d;
}

TEST(GroupByFrameTest, GroupsInFileOrderWithEmptyFrames) {
  std::vector<DetectionRow> rows = {{7, DetWithScore(0.1)},
                                    {5, DetWithScore(0.2)},
                                    {7, DetWithScore(0.3)},
                                    {7, DetWithScore(0.4)},
                                    {5, DetWithScore(0.5)}};
  auto r = GroupByFrame(rows, 5, 9, "det.txt");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 5u);  // frames 5..9
  ASSERT_EQ((*r)[0].size(), 2u);
  EXPECT_DOUBLE_EQ((*r)[0][0].score, 0.2);
  EXPECT_DOUBLE_EQ((*r)[0][1].score, 0.5);
  EXPECT_TRUE((*r)[1].empty());
  ASSERT_EQ((*r)[2].size(), 3u);
  EXPECT_DOUBLE_EQ((*r)[2][0].score, 0.1);
  EXPECT_DOUBLE_EQ((*r)[2][1].score, 0.3);
  EXPECT_DOUBLE_EQ((*r)[2][2].score, 0.4);
  EXPECT_TRUE((*r)[3].empty());
  EXPECT_TRUE((*r)[4].empty());
}

TEST(GroupByFrameTest, NoRowsGivesAllEmptyFrames) {
  auto r = GroupByFrame({}, 0, 3, "det.txt");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 4u);
  for (const auto& frame : *r) EXPECT_TRUE(frame.empty());
}

TEST(GroupByFrameTest, BoundaryFramesAreInside) {
  std::vector<DetectionRow> rows = {{2, DetWithScore(0.1)}, {4, DetWithScore(0.2)}};
  auto r = GroupByFrame(rows, 2, 4, "det.txt");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 3u);
  EXPECT_EQ((*r)[0].size(), 1u);
  EXPECT_TRUE((*r)[1].empty());
  EXPECT_EQ((*r)[2].size(), 1u);
}

TEST(GroupByFrameTest, RowAfterLastIsErrorNamingFrameAndPath) {
  std::vector<DetectionRow> rows = {{1, DetWithScore(0.1)}, {12, DetWithScore(0.2)}};
  auto r = GroupByFrame(rows, 0, 10, "dir/0003.txt");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kInvalidArgument);
  EXPECT_TRUE(Contains(r.status().message(), "dir/0003.txt")) << r.status().message();
  EXPECT_TRUE(Contains(r.status().message(), "frame 12")) << r.status().message();
}

TEST(GroupByFrameTest, RowBeforeFirstIsErrorNamingFrame) {
  std::vector<DetectionRow> rows = {{3, DetWithScore(0.1)}};
  auto r = GroupByFrame(rows, 4, 10, "dir/0003.txt");
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Contains(r.status().message(), "frame 3")) << r.status().message();
}

TEST(GroupByFrameTest, WorksOnReadDetectionsOutput) {
  TempDir dir;
  const std::string p = dir.File("det.txt");
  WriteRaw(p,
           "0,2,0,0,0,0,0.9,1.5,1.6,3.9,1,2,3,0,0\n"
           "2,1,0,0,0,0,0.8,1.7,0.6,0.8,1,2,3,0,0\n"
           "0,3,0,0,0,0,0.7,1.7,0.6,1.8,1,2,3,0,0\n");
  auto rows = ReadDetections(p);
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  auto frames = GroupByFrame(*rows, 0, 3, p);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  ASSERT_EQ(frames->size(), 4u);
  ASSERT_EQ((*frames)[0].size(), 2u);
  EXPECT_EQ((*frames)[0][0].type, 2);
  EXPECT_EQ((*frames)[0][1].type, 3);
  EXPECT_TRUE((*frames)[1].empty());
  ASSERT_EQ((*frames)[2].size(), 1u);
  EXPECT_EQ((*frames)[2][0].type, 1);
  EXPECT_TRUE((*frames)[3].empty());
}

// An inverted range (last < first - 1) must be an error, not a crash.
TEST(GroupByFrameTest, InvertedRangeIsErrorNotException) {
  Result<std::vector<std::vector<tracker::Detection>>> r = Status::Internal("not run");
  EXPECT_NO_THROW(r = GroupByFrame({}, 10, 5, "det.txt"));
  EXPECT_FALSE(r.ok());
}

// =============================================================================================
// ReadTrackingFile

const char kRealLabel[] =
    "0 1 Car 0 0 0 0 0 0 0 1.6980522 2.0622315 3.9799347 -20.500578 -0.978255 -0.10612263 "
    "0.026179945";
const char kDontCare[] =
    "0 -1 DontCare -1 -1 -10.000000 219.310000 188.490000 245.500000 218.560000 -1000.000000 "
    "-1000.000000 -1000.000000 -10.000000 -1.000000 -1.000000 -1.000000";

TEST(ReadTrackingFileTest, LabelParsesEveryColumn) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  WriteRaw(p,
           "3 12 Pedestrian 1 2 -1.25 10.5 20.25 30.75 40.125 1.75 0.6 0.8 -5.5 1.25 "
           "7.5 0.3\n");
  auto r = ReadTrackingFile(p, TrackingFileKind::kLabels);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 1u);
  const eval::TrackingObject& o = (*r)[0];
  EXPECT_EQ(o.frame, 3);
  EXPECT_EQ(o.track_id, 12);
  EXPECT_EQ(o.type, "pedestrian");
  EXPECT_EQ(o.truncation, 1);
  EXPECT_EQ(o.occlusion, 2);
  EXPECT_DOUBLE_EQ(o.alpha, -1.25);
  EXPECT_DOUBLE_EQ(o.x1, 10.5);
  EXPECT_DOUBLE_EQ(o.y1, 20.25);
  EXPECT_DOUBLE_EQ(o.x2, 30.75);
  EXPECT_DOUBLE_EQ(o.y2, 40.125);
  EXPECT_DOUBLE_EQ(o.box.h, 1.75);
  EXPECT_DOUBLE_EQ(o.box.w, 0.6);
  EXPECT_DOUBLE_EQ(o.box.l, 0.8);
  EXPECT_DOUBLE_EQ(o.box.x, -5.5);
  EXPECT_DOUBLE_EQ(o.box.y, 1.25);
  EXPECT_DOUBLE_EQ(o.box.z, 7.5);
  EXPECT_DOUBLE_EQ(o.box.yaw, 0.3);
  EXPECT_DOUBLE_EQ(o.score, -1);  // labels have no score
}

TEST(ReadTrackingFileTest, LabelRealLineAndLowerCasedTypes) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  WriteRaw(p, std::string(kRealLabel) + "\n" +
                  "1 2 CYCLIST 0 0 0 0 0 0 0 1.7 0.6 1.8 1 2 3 0\r\n"
                  "# comment\n\n"
                  "1 3 Van 0 0 0 0 0 0 0 2.0 2.0 5.0 1 2 3 0\n");
  auto r = ReadTrackingFile(p, TrackingFileKind::kLabels);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 3u);
  EXPECT_EQ((*r)[0].type, "car");
  EXPECT_EQ((*r)[0].frame, 0);
  EXPECT_EQ((*r)[0].track_id, 1);
  EXPECT_DOUBLE_EQ((*r)[0].box.h, 1.6980522);
  EXPECT_DOUBLE_EQ((*r)[0].box.w, 2.0622315);
  EXPECT_DOUBLE_EQ((*r)[0].box.l, 3.9799347);
  EXPECT_DOUBLE_EQ((*r)[0].box.x, -20.500578);
  EXPECT_DOUBLE_EQ((*r)[0].box.y, -0.978255);
  EXPECT_DOUBLE_EQ((*r)[0].box.z, -0.10612263);
  EXPECT_DOUBLE_EQ((*r)[0].box.yaw, 0.026179945);
  EXPECT_EQ((*r)[1].type, "cyclist");
  EXPECT_DOUBLE_EQ((*r)[1].box.yaw, 0.0);
  EXPECT_EQ((*r)[2].type, "van");
}

TEST(ReadTrackingFileTest, LabelDontCareRowIsAcceptedWithUnvalidatedBox) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  WriteRaw(p, std::string(kDontCare) + "\n" + kDontCare + "\n" + kRealLabel + "\n");
  auto r = ReadTrackingFile(p, TrackingFileKind::kLabels);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 3u);
  const eval::TrackingObject& o = (*r)[0];
  EXPECT_EQ(o.type, "dontcare");
  EXPECT_EQ(o.track_id, -1);
  EXPECT_EQ(o.truncation, -1);
  EXPECT_EQ(o.occlusion, -1);
  EXPECT_DOUBLE_EQ(o.alpha, -10.0);
  EXPECT_DOUBLE_EQ(o.x1, 219.31);
  EXPECT_DOUBLE_EQ(o.y1, 188.49);
  EXPECT_DOUBLE_EQ(o.x2, 245.5);
  EXPECT_DOUBLE_EQ(o.y2, 218.56);
  EXPECT_DOUBLE_EQ(o.box.h, -1000.0);
  EXPECT_DOUBLE_EQ(o.box.w, -1000.0);
  EXPECT_DOUBLE_EQ(o.box.l, -1000.0);
  EXPECT_DOUBLE_EQ(o.box.x, -10.0);
  EXPECT_DOUBLE_EQ(o.box.y, -1.0);
  EXPECT_DOUBLE_EQ(o.box.z, -1.0);
  EXPECT_DOUBLE_EQ(o.box.yaw, -1.0);
  EXPECT_EQ((*r)[2].type, "car");
}

TEST(ReadTrackingFileTest, LabelDontCareStillNeedsNumbers) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  WriteRaw(p, "0 -1 DontCare -1 -1 -10 219 188 245 218 abc -1000 -1000 -10 -1 -1 -1\n");
  auto r = ReadTrackingFile(p, TrackingFileKind::kLabels);
  ASSERT_FALSE(r.ok());
  ExpectLineError(r.status(), p, 1, "h");
}

TEST(ReadTrackingFileTest, LabelWithMoreThan17FieldsIsAccepted) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  WriteRaw(p, std::string(kRealLabel) + " 0.9\n" + kRealLabel + " 0.9 extra stuff\n");
  auto r = ReadTrackingFile(p, TrackingFileKind::kLabels);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ((*r)[0].type, "car");
  EXPECT_DOUBLE_EQ((*r)[0].box.yaw, 0.026179945);
}

TEST(ReadTrackingFileTest, LabelWithFewerThan17FieldsIsError) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  WriteRaw(p,
           std::string(kRealLabel) + "\n" + "0 2 Car 0 0 0 0 0 0 0 1.6 2.0 3.9 -20.5 -0.9 -0.1\n");
  auto r = ReadTrackingFile(p, TrackingFileKind::kLabels);
  ASSERT_FALSE(r.ok());
  ExpectLineError(r.status(), p, 2, "");
  EXPECT_TRUE(Contains(r.status().message(), "17")) << r.status().message();
  EXPECT_TRUE(Contains(r.status().message(), "16")) << r.status().message();
}

TEST(ReadTrackingFileTest, MissingLabelFileIsNotFound) {
  TempDir dir;
  auto r = ReadTrackingFile(dir.File("0000.txt"), TrackingFileKind::kLabels);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kNotFound) << r.status().ToString();
}

TEST(ReadTrackingFileTest, MissingResultFileIsEmpty) {
  TempDir dir;
  auto r = ReadTrackingFile(dir.File("0000.txt"), TrackingFileKind::kResults);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->empty());
}

TEST(ReadTrackingFileTest, DirectoryIsIoErrorForBothKinds) {
  TempDir dir;
  for (TrackingFileKind kind : {TrackingFileKind::kLabels, TrackingFileKind::kResults}) {
    auto r = ReadTrackingFile(dir.path(), kind);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), Status::Code::kIoError) << r.status().ToString();
  }
}

TEST(ReadTrackingFileTest, ResultWith17FieldsHasScoreMinusOne) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  WriteRaw(p, std::string(kRealLabel) + "\n");
  auto r = ReadTrackingFile(p, TrackingFileKind::kResults);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 1u);
  EXPECT_DOUBLE_EQ((*r)[0].score, -1.0);
  EXPECT_EQ((*r)[0].type, "car");
}

TEST(ReadTrackingFileTest, ResultWith18FieldsParsesScore) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  WriteRaw(p, std::string(kRealLabel) + " 0.552363\n" +
                  "0 2 Car 0 0 0 0 0 0 0 1.6 2.0 3.9 -20.5 -0.9 -0.1 0.02 -3.5\r\n");
  auto r = ReadTrackingFile(p, TrackingFileKind::kResults);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_DOUBLE_EQ((*r)[0].score, 0.552363);
  EXPECT_EQ((*r)[0].track_id, 1);
  EXPECT_DOUBLE_EQ((*r)[1].score, -3.5);
  EXPECT_EQ((*r)[1].track_id, 2);
}

TEST(ReadTrackingFileTest, ResultWith19FieldsIsError) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  WriteRaw(p, std::string("\n") + kRealLabel + " 0.5 0.7\n");
  auto r = ReadTrackingFile(p, TrackingFileKind::kResults);
  ASSERT_FALSE(r.ok());
  ExpectLineError(r.status(), p, 2, "");
  EXPECT_TRUE(Contains(r.status().message(), "19")) << r.status().message();
}

TEST(ReadTrackingFileTest, ResultWith16FieldsIsError) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  WriteRaw(p, "0 2 Car 0 0 0 0 0 0 0 1.6 2.0 3.9 -20.5 -0.9 -0.1\n");
  auto r = ReadTrackingFile(p, TrackingFileKind::kResults);
  ASSERT_FALSE(r.ok());
  ExpectLineError(r.status(), p, 1, "");
}

TEST(ReadTrackingFileTest, ResultBadScoreIsErrorNamingScore) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  for (const char* bad : {"abc", "nan", "inf"}) {
    WriteRaw(p, std::string(kRealLabel) + " " + bad + "\n");
    auto r = ReadTrackingFile(p, TrackingFileKind::kResults);
    ASSERT_FALSE(r.ok()) << bad;
    ExpectLineError(r.status(), p, 1, "score");
  }
}

TEST(ReadTrackingFileTest, BadValueInEachNumericColumnIsErrorNamingTheColumn) {
  const std::vector<std::string> names = {
      "frame", "track_id", "type", "truncated", "occluded", "alpha", "x1", "y1", "x2",
      "y2",    "h",        "w",    "l",         "x",        "y",     "z",  "ry"};
  const std::vector<std::string> good = {"3", "5",   "Car", "0",   "1",   "0.5", "1",   "2",  "3",
                                         "4", "1.5", "1.6", "3.9", "-20", "-1",  "0.1", "0.2"};
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  for (TrackingFileKind kind : {TrackingFileKind::kLabels, TrackingFileKind::kResults}) {
    for (size_t k = 0; k < names.size(); ++k) {
      if (k == 2) continue;  // the type is free text
      std::vector<std::string> f = good;
      f[k] = "abc";
      WriteRaw(p, "# header\n" + Join(f, ' ') + "\n");
      SCOPED_TRACE("column " + names[k]);
      auto r = ReadTrackingFile(p, kind);
      ASSERT_FALSE(r.ok());
      ExpectLineError(r.status(), p, 2, names[k]);
    }
  }
}

TEST(ReadTrackingFileTest, NonPositiveSizeOfNonDontCareIsError) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  WriteRaw(p, "0 1 Car 0 0 0 0 0 0 0 1.6 -2.0 3.9 -20.5 -0.9 -0.1 0.02\n");
  auto r = ReadTrackingFile(p, TrackingFileKind::kLabels);
  ASSERT_FALSE(r.ok());
  ExpectLineError(r.status(), p, 1, "w");
  EXPECT_TRUE(Contains(r.status().message(), "field 'w' (12)")) << r.status().message();
}

TEST(ReadTrackingFileTest, NegativeOrNonIntegerFrameOrIdIsError) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  const struct {
    const char* line;
    const char* field;
  } cases[] = {{"-1 1 Car 0 0 0 0 0 0 0 1.6 2.0 3.9 -20.5 -0.9 -0.1 0.02", "frame"},
               {"1.5 1 Car 0 0 0 0 0 0 0 1.6 2.0 3.9 -20.5 -0.9 -0.1 0.02", "frame"},
               {"1 1.5 Car 0 0 0 0 0 0 0 1.6 2.0 3.9 -20.5 -0.9 -0.1 0.02", "track_id"}};
  for (const auto& c : cases) {
    WriteRaw(p, std::string(c.line) + "\n");
    auto r = ReadTrackingFile(p, TrackingFileKind::kLabels);
    ASSERT_FALSE(r.ok()) << c.line;
    ExpectLineError(r.status(), p, 1, c.field);
  }
}

TEST(ReadTrackingFileTest, DuplicateIdInFrameOfResultFileIsErrorNamingBothLines) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  WriteRaw(p,
           "0 1 Car 0 0 0 0 0 0 0 1.6 2.0 3.9 -20.5 -0.9 -0.1 0.02 0.9\n"    // line 1
           "0 2 Car 0 0 0 0 0 0 0 1.6 2.0 3.9 -10.5 -0.9 -0.1 0.02 0.8\n"    // line 2
           "1 1 Car 0 0 0 0 0 0 0 1.6 2.0 3.9 -20.4 -0.9 -0.1 0.02 0.9\n"    // line 3: other frame
           "# comment\n"                                                     // line 4
           "0 2 Car 0 0 0 0 0 0 0 1.6 2.0 3.9 -10.4 -0.9 -0.1 0.02 0.7\n");  // line 5: dup of 2
  auto r = ReadTrackingFile(p, TrackingFileKind::kResults);
  ASSERT_FALSE(r.ok());
  ExpectLineError(r.status(), p, 5, "track_id");
  EXPECT_TRUE(Contains(r.status().message(), "line 2")) << r.status().message();
}

TEST(ReadTrackingFileTest, SameIdInDifferentFramesIsFineAndLabelsMayRepeat) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  WriteRaw(p,
           "0 1 Car 0 0 0 0 0 0 0 1.6 2.0 3.9 -20.5 -0.9 -0.1 0.02 0.9\n"
           "1 1 Car 0 0 0 0 0 0 0 1.6 2.0 3.9 -20.4 -0.9 -0.1 0.02 0.9\n");
  auto r = ReadTrackingFile(p, TrackingFileKind::kResults);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->size(), 2u);

  // Only result files are checked for repeated ids.
  WriteRaw(p, std::string(kRealLabel) + "\n" + kRealLabel + "\n");
  auto labels = ReadTrackingFile(p, TrackingFileKind::kLabels);
  ASSERT_TRUE(labels.ok()) << labels.status().ToString();
  EXPECT_EQ(labels->size(), 2u);
}

// A 17-field result line written with a blank after the last field and CRLF line ends must read
// like the same line without them (score -1).
TEST(ReadTrackingFileTest, ResultTrailingBlankBeforeCrlfIsIgnored) {
  TempDir dir;
  const std::string p = dir.File("0000.txt");
  WriteRaw(p, std::string(kRealLabel) + " \r\n");
  auto r = ReadTrackingFile(p, TrackingFileKind::kResults);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 1u);
  EXPECT_DOUBLE_EQ((*r)[0].score, -1.0);
}

// =============================================================================================
// TypeName / FormatResultLine / WriteTextFile

TEST(TypeNameTest, MapsAb3dmotIds) {
  EXPECT_EQ(TypeName(1), "Pedestrian");
  EXPECT_EQ(TypeName(2), "Car");
  EXPECT_EQ(TypeName(3), "Cyclist");
  EXPECT_EQ(TypeName(0), "");
  EXPECT_EQ(TypeName(4), "");
  EXPECT_EQ(TypeName(-1), "");
}

tracker::TrackOutput KnownTrack() {
  tracker::TrackOutput t;
  t.id = 7;
  t.box = Box3D{-20.5, -1.25, 3.0625, 4.25, 1.75, 1.5, 0.5};  // x y z l w h yaw
  t.info.box = Box3D{99, 99, 99, 9, 9, 9, 9};                 // the detection box is not written
  t.info.type = 2;
  t.info.alpha = -1.5;
  t.info.x1 = 10;
  t.info.y1 = 20.25;
  t.info.x2 = 30.5;
  t.info.y2 = 40.125;
  t.info.score = 0.875;
  return t;
}

TEST(FormatResultLineTest, ExactAb3dmotFormat) {
  EXPECT_EQ(FormatResultLine(3, KnownTrack()),
            "3 7 Car 0 0 -1.500000 10.000000 20.250000 30.500000 40.125000 1.500000 1.750000 "
            "4.250000 -20.500000 -1.250000 3.062500 0.500000 0.875000\n");
}

TEST(FormatResultLineTest, RoundsToSixDecimalsAndNamesTypes) {
  tracker::TrackOutput t = KnownTrack();
  t.id = 0;
  t.info.type = 1;
  t.info.alpha = 0.1234567;
  t.box.yaw = -0.0000004;
  EXPECT_EQ(FormatResultLine(0, t),
            "0 0 Pedestrian 0 0 0.123457 10.000000 20.250000 30.500000 40.125000 1.500000 "
            "1.750000 4.250000 -20.500000 -1.250000 3.062500 -0.000000 0.875000\n");
  t.info.type = 3;
  EXPECT_EQ(FormatResultLine(151, t).rfind("151 0 Cyclist 0 0 ", 0), 0u);
}

// What the line was before std::to_chars wrote it: printf's own bytes.
std::string PrintfResultLine(int frame, const tracker::TrackOutput& t) {
  std::string type = TypeName(t.info.type);
  if (type.empty()) type = "Unknown";
  char buf[8192];
  std::snprintf(buf, sizeof(buf), "%d %d %s 0 0 %f %f %f %f %f %f %f %f %f %f %f %f %f\n", frame,
                t.id, type.c_str(), t.info.alpha, t.info.x1, t.info.y1, t.info.x2, t.info.y2,
                t.box.h, t.box.w, t.box.l, t.box.x, t.box.y, t.box.z, t.box.yaw, t.info.score);
  return buf;
}

TEST(FormatResultLineTest, WritesPrintfsBytesForEveryKindOfValue) {
  // Halfway cases of the sixth decimal (exact in binary and not), signed zeros, tiny negatives
  // that print as -0.000000, the largest and smallest doubles, and not-finite values.
  std::vector<double> values = {0.0,
                                -0.0,
                                0.5e-6,
                                1.5e-6,
                                2.5e-6,
                                0.0000005,
                                -0.0000004,
                                0.1234565,
                                1234567.0000005,
                                0.125,
                                -0.8750005,
                                1e-300,
                                -5e-324,
                                1e16,
                                123456789012345678.0,
                                std::numeric_limits<double>::max(),
                                -std::numeric_limits<double>::max(),
                                std::numeric_limits<double>::infinity(),
                                -std::numeric_limits<double>::infinity(),
                                std::numeric_limits<double>::quiet_NaN(),
                                -std::numeric_limits<double>::quiet_NaN()};
  std::mt19937_64 rng(35);
  std::uniform_real_distribution<double> box(-200.0, 200.0);
  std::uniform_int_distribution<int> micro(-200000000, 200000000);
  for (int i = 0; i < 20000; ++i) {
    values.push_back(box(rng));
    values.push_back((micro(rng) + 0.5) * 1e-6);  // near a rounding tie of "%f"
    values.push_back(std::ldexp(box(rng), micro(rng) % 60));
  }
  tracker::TrackOutput t = KnownTrack();
  std::string appended;
  std::string expected;
  for (size_t i = 0; i < values.size(); ++i) {
    double* fields[] = {&t.info.alpha, &t.info.x1, &t.info.y1,   &t.info.x2, &t.info.y2,
                        &t.box.h,      &t.box.w,   &t.box.l,     &t.box.x,   &t.box.y,
                        &t.box.z,      &t.box.yaw, &t.info.score};
    for (size_t k = 0; k < std::size(fields); ++k) *fields[k] = values[(i + k) % values.size()];
    t.id = static_cast<int>(i) - 5;
    t.info.type = static_cast<int>(i % 5);
    const int frame = static_cast<int>(i * 7919);
    AppendResultLine(frame, t, &appended);
    expected += PrintfResultLine(frame, t);
    ASSERT_EQ(FormatResultLine(frame, t), PrintfResultLine(frame, t)) << "value " << i;
  }
  EXPECT_EQ(appended, expected);
}

TEST(FormatResultLineTest, RoundTripThroughWriteTextFileAndReadTrackingFile) {
  std::vector<std::pair<int, tracker::TrackOutput>> tracks;
  {
    tracker::TrackOutput t = KnownTrack();
    tracks.emplace_back(0, t);
    t.id = 8;
    t.box = Box3D{-20.691526, -1.1836913, -0.09900831, 4.295991, 1.9572484, 1.7276131, 0.048317425};
    t.info.score = 0.552363;
    t.info.alpha = 3.1415926535;
    t.info.x1 = t.info.y1 = t.info.x2 = t.info.y2 = 0;
    tracks.emplace_back(0, t);
    t.id = 7;
    t.info.type = 1;
    t.box = Box3D{1.23456789, -2.3456789, 34.5678901, 0.8123456, 0.6987654, 1.7654321, -3.1};
    t.info.score = -0.123456789;
    tracks.emplace_back(1, t);
    t.id = 123456;
    t.info.type = 3;
    t.box = Box3D{-123.456789, 0, 1e-7, 1.8, 0.6, 1.7, 1.5707963};
    t.info.score = 1e3;
    tracks.emplace_back(42, t);
  }
  std::string contents;
  for (const auto& [frame, t] : tracks) contents += FormatResultLine(frame, t);

  TempDir dir;
  const std::string p = dir.File("0000.txt");
  ASSERT_TRUE(WriteTextFile(p, contents).ok());
  EXPECT_FALSE(std::filesystem::exists(p + ".tmp"));
  auto r = ReadTrackingFile(p, TrackingFileKind::kResults);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), tracks.size());
  const char* kTypes[] = {"", "pedestrian", "car", "cyclist"};
  constexpr double kTol = 1e-6;
  for (size_t i = 0; i < tracks.size(); ++i) {
    SCOPED_TRACE("track " + std::to_string(i));
    const auto& [frame, t] = tracks[i];
    const eval::TrackingObject& o = (*r)[i];
    EXPECT_EQ(o.frame, frame);
    EXPECT_EQ(o.track_id, t.id);
    EXPECT_EQ(o.type, kTypes[t.info.type]);
    EXPECT_EQ(o.truncation, 0);
    EXPECT_EQ(o.occlusion, 0);
    EXPECT_NEAR(o.alpha, t.info.alpha, kTol);
    EXPECT_NEAR(o.x1, t.info.x1, kTol);
    EXPECT_NEAR(o.y1, t.info.y1, kTol);
    EXPECT_NEAR(o.x2, t.info.x2, kTol);
    EXPECT_NEAR(o.y2, t.info.y2, kTol);
    EXPECT_NEAR(o.box.x, t.box.x, kTol);
    EXPECT_NEAR(o.box.y, t.box.y, kTol);
    EXPECT_NEAR(o.box.z, t.box.z, kTol);
    EXPECT_NEAR(o.box.l, t.box.l, kTol);
    EXPECT_NEAR(o.box.w, t.box.w, kTol);
    EXPECT_NEAR(o.box.h, t.box.h, kTol);
    EXPECT_NEAR(o.box.yaw, t.box.yaw, kTol);
    EXPECT_NEAR(o.score, t.info.score, kTol);
  }
}

TEST(WriteTextFileTest, WritesAndReplacesContents) {
  TempDir dir;
  const std::string p = dir.File("out.txt");
  ASSERT_TRUE(WriteTextFile(p, "first\n").ok());
  ASSERT_TRUE(WriteTextFile(p, "a\nb\n").ok());
  std::ifstream in(p, std::ios::binary);
  std::string got((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(got, "a\nb\n");
  EXPECT_FALSE(std::filesystem::exists(p + ".tmp"));
}

// In a shared folder another user can plant a symlink where the temporary file used to be
// (OUT/0000.txt.tmp): the write must neither follow it nor leave a temporary behind.
TEST(WriteTextFileTest, APlantedSymlinkIsNotFollowed) {
  TempDir dir;
  const std::string victim = dir.File("victim.txt");
  std::ofstream(victim) << "victim's data\n";
  const std::string p = dir.File("0000.txt");
  std::filesystem::create_symlink(victim, p + ".tmp");
  const mode_t old_mask = ::umask(022);
  ASSERT_TRUE(WriteTextFile(p, "results\n").ok());
  ::umask(old_mask);
  std::ifstream v(victim);
  std::string got((std::istreambuf_iterator<char>(v)), std::istreambuf_iterator<char>());
  EXPECT_EQ(got, "victim's data\n");
  std::ifstream out(p);
  std::string written((std::istreambuf_iterator<char>(out)), std::istreambuf_iterator<char>());
  EXPECT_EQ(written, "results\n");
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    ++files;
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path() << " left behind";
  }
  EXPECT_EQ(files, 3) << "victim, the planted link and the result";
  const auto perms = std::filesystem::status(p).permissions();
  EXPECT_NE(perms & std::filesystem::perms::others_read, std::filesystem::perms::none)
      << "a result file is readable like one the shell creates (mode 0644 under umask 022)";
}

TEST(WriteTextFileTest, EmptyContentsGiveEmptyFile) {
  TempDir dir;
  const std::string p = dir.File("out.txt");
  ASSERT_TRUE(WriteTextFile(p, "").ok());
  EXPECT_TRUE(std::filesystem::exists(p));
  EXPECT_EQ(std::filesystem::file_size(p), 0u);
}

TEST(WriteTextFileTest, NonExistentDirectoryIsIoError) {
  TempDir dir;
  const std::string p = dir.File("no/such/dir/out.txt");
  Status s = WriteTextFile(p, "x\n");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), Status::Code::kIoError) << s.ToString();
  EXPECT_TRUE(Contains(s.message(), p)) << s.message();
  EXPECT_FALSE(std::filesystem::exists(p));
}

TEST(WriteTextFileTest, TargetIsDirectoryIsIoError) {
  TempDir dir;
  const std::string p = dir.File("sub");
  std::filesystem::create_directory(p);
  Status s = WriteTextFile(p, "x\n");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), Status::Code::kIoError) << s.ToString();
  EXPECT_TRUE(std::filesystem::is_directory(p));
}

}  // namespace
}  // namespace cdkf::dataset

namespace cdkf::dataset {
namespace {

// ToResultObject must carry exactly what "%f" prints and strtod reads back (the evaluation of a
// stored run equals cdkf eval on its exported files).
TEST(ToResultObjectTest, CarriesTheValuesPrintfAndStrtodGive) {
  auto via_printf = [](double v) {
    char buf[400];
    std::snprintf(buf, sizeof(buf), "%f", v);
    return std::strtod(buf, nullptr);
  };
  std::mt19937_64 rng(5);
  std::vector<double> values = {0.0,
                                -0.0,
                                0.0000005,
                                0.0000015,
                                -0.0000005,
                                2.5e-7,
                                1e-300,
                                0.1234565,
                                1.0000005,
                                123456.7890125,
                                1e15 + 0.5,
                                1e22,
                                1e56,
                                1e300,
                                -1e308,
                                std::numeric_limits<double>::max(),
                                std::numeric_limits<double>::denorm_min()};
  std::uniform_real_distribution<double> mantissa(-10, 10);
  std::uniform_int_distribution<int> exponent(-9, 12);
  for (int i = 0; i < 20000; ++i) values.push_back(mantissa(rng) * std::pow(10.0, exponent(rng)));
  for (int i = 0; i < 2000; ++i) values.push_back(std::round(mantissa(rng) * 1e7) / 1e7 + 5e-7);
  // Exact ties of the sixth decimal (dyadic x 10^6 = k + 1/2) round half to even.
  for (int k = -3000; k <= 3000; ++k) values.push_back(k / 128.0);
  for (int k = 1; k < 400; ++k) values.push_back(k * 15625 / 2048.0 + 1e-6 * (k % 3));
  for (double big : {9.007e9, 9.0072e9, 9.0073e9, -9.0071992547e9, 1.5e9 + 1.0 / 64})
    values.push_back(big);
  for (int e = -60; e <= 40; ++e) values.push_back(std::ldexp(1.0, e) * 3);
  for (double v : values) {
    tracker::TrackOutput t;
    t.id = 3;
    t.box = Box3D{v, v, v, v, v, v, v};
    t.info.score = v;
    t.info.alpha = v;
    const eval::TrackingObject o = ToResultObject(7, t);
    const double want = via_printf(v);
    ASSERT_EQ(std::signbit(o.box.x), std::signbit(want)) << v;
    ASSERT_EQ(o.box.x, want) << std::hexfloat << v;
    ASSERT_EQ(o.score, want) << v;
    ASSERT_EQ(o.alpha, want) << v;
  }
}

}  // namespace
}  // namespace cdkf::dataset

namespace cdkf::dataset {
namespace {

// =============================================================================================
// The parsers over lines (the Python module's arrays) and the writers of whole objects

TEST(ParseLinesTest, ParsersOverLinesAreTheReadersOfTheirFile) {
  TempDir dir;
  const std::vector<std::string> det = {"0,2,0,0,0,0,0.9,1.5,1.8,4.2,1,-1,3,0.1,0", "# a comment",
                                        "1,1,1,2,3,4,0.5,1.7,0.6,0.8,-2,-1,9,3,0.2"};
  const std::string path = dir.path() + "/0000.txt";
  WriteRaw(path, Join(det, '\n') + "\n");
  Result<std::vector<DetectionRow>> read = ReadDetections(path);
  Result<std::vector<DetectionRow>> parsed = ParseDetections(det, path);
  ASSERT_TRUE(read.ok() && parsed.ok());
  ASSERT_EQ(read->size(), 2u);
  for (size_t i = 0; i < read->size(); ++i) {
    EXPECT_EQ((*read)[i].frame, (*parsed)[i].frame);
    EXPECT_EQ((*read)[i].detection.box, (*parsed)[i].detection.box);
  }
  ExpectLineError(ParseDetections({"0,2,0,0,0,0,0.9,1.5,x,4.2,1,-1,3,0.1,0"}, "arr").status(),
                  "arr", 1, "w");
  ExpectLineError(ParseTrackingLines({"0 1 Car 0 0 0 0 0 0 0 1.5 1.8 4.2 1 -1 3"}, "labels['7']",
                                     TrackingFileKind::kResults)
                      .status(),
                  "labels['7']", 1, "");
  Result<std::vector<SeqmapEntry>> seqmap = ParseSeqmap({"0007 empty 000002 000009"}, "seqmap");
  ASSERT_TRUE(seqmap.ok());
  EXPECT_EQ((*seqmap)[0].name, "0007");
  EXPECT_EQ((*seqmap)[0].num_frames(), 8);
  EXPECT_FALSE(ParseSeqmap({"0007 empty 9 2"}, "seqmap").ok());
}

TEST(FormatLinesTest, ADetectionLineReadsBackAsTheSameDoubles) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-50, 50), size(0.1, 9);
  for (int i = 0; i < 200; ++i) {
    tracker::Detection d;
    d.box = {u(rng), u(rng), u(rng), size(rng), size(rng), size(rng), u(rng) / 20};
    d.score = size(rng) / 9;
    d.type = 1 + i % 3;
    d.x1 = u(rng);
    d.alpha = u(rng) / 20;
    const std::string line = FormatDetectionLine(i, d);
    ASSERT_EQ(line.back(), '\n');
    Result<std::vector<DetectionRow>> back =
        ParseDetections({line.substr(0, line.size() - 1)}, "l");
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    EXPECT_EQ((*back)[0].frame, i);
    EXPECT_EQ((*back)[0].detection.box, d.box);
    EXPECT_EQ((*back)[0].detection.score, d.score);
    EXPECT_EQ((*back)[0].detection.x1, d.x1);
    EXPECT_EQ((*back)[0].detection.alpha, d.alpha);
    EXPECT_EQ((*back)[0].detection.type, d.type);
  }
}

TEST(FormatLinesTest, ATrackingLineOfACarTrackIsCdkfTracksResultLine) {
  tracker::TrackOutput t;
  t.id = 12;
  t.box = {1.25, -1.5, 20.125, 4.5, 1.9, 1.6, 0.3};
  t.info.score = 0.875;
  t.info.alpha = 0.1;
  eval::TrackingObject o;
  o.frame = 7;
  o.track_id = 12;
  o.type = "car";
  o.truncation = 0;
  o.occlusion = 0;
  o.alpha = 0.1;
  o.x1 = o.y1 = o.x2 = o.y2 = 0;
  o.box = t.box;
  o.score = 0.875;
  EXPECT_EQ(FormatTrackingLine(o, TrackingFileKind::kResults), FormatResultLine(7, t));
  o.type = "dontcare";
  o.track_id = -1;
  const std::string label = FormatTrackingLine(o, TrackingFileKind::kLabels);
  EXPECT_EQ(label.substr(0, 14), "7 -1 DontCare ");
  Result<std::vector<eval::TrackingObject>> back =
      ParseTrackingLines({label.substr(0, label.size() - 1)}, "l", TrackingFileKind::kLabels);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ((*back)[0].type, "dontcare");
  o.type = "person_sitting";
  EXPECT_NE(FormatTrackingLine(o, TrackingFileKind::kLabels).find(" Person_sitting "),
            std::string::npos);
}

}  // namespace
}  // namespace cdkf::dataset
