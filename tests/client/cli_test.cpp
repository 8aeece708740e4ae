// The cdkf commands end to end on the bundled sample: in-process through RunTrack/RunEval, and
// through the real binary for argument errors and exit codes.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "cdkf/support/process.h"
#include "cdkf/version.h"
#include "commands.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

namespace fs = std::filesystem;

std::string Sample() { return CDKF_SAMPLE_DIR; }

TrackArgs SampleTrack(const std::string& out, const std::string& mode = "aggregate") {
  TrackArgs a;
  a.det = {"ego=" + Sample() + "/detection/ego", "1=" + Sample() + "/detection/1"};
  a.seqmap = Sample() + "/seqmap.txt";
  a.mode = mode;
  a.out = out;
  return a;
}

EvalArgs SampleEval(const std::string& results) {
  EvalArgs a;
  a.labels = Sample() + "/label";
  a.seqmap = Sample() + "/seqmap.txt";
  a.results = results;
  return a;
}

TEST(CliTest, TrackThenEvalJsonHasEveryMetric) {
  testing::TempDir tmp;
  std::ostringstream out, err;
  ASSERT_EQ(RunTrack(SampleTrack(tmp.File("agg")), out, err), 0) << err.str();
  EXPECT_TRUE(fs::exists(tmp.File("agg/0000.txt")));
  EXPECT_TRUE(fs::exists(tmp.File("agg/0001.txt")));
  EvalArgs e = SampleEval(tmp.File("agg"));
  e.json = true;
  e.per_recall = true;
  std::ostringstream jout, jerr;
  ASSERT_EQ(RunEval(e, jout, jerr), 0) << jerr.str();
  const nlohmann::json j = nlohmann::json::parse(jout.str())["metrics"];
  for (const char* key :
       {"samota", "amota", "amotp", "mota", "motp", "mt", "ml", "ids", "frag", "tp", "fp", "fn"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_GT(j["tp"].get<int>(), 0);
  EXPECT_GT(j["samota"].get<double>(), 1.0) << "percentages, not fractions";
  EXPECT_LE(j["samota"].get<double>(), 100.0);
  EXPECT_TRUE(j["sweep"].is_array());
  EXPECT_FALSE(j["sweep"].empty());
}

TEST(CliTest, TableOutputAndProtocolsDiffer) {
  testing::TempDir tmp;
  std::ostringstream out, err;
  ASSERT_EQ(RunTrack(SampleTrack(tmp.path()), out, err), 0) << err.str();
  EvalArgs e = SampleEval(tmp.path());
  std::ostringstream t1, t2, e1;
  ASSERT_EQ(RunEval(e, t1, e1), 0);
  EXPECT_NE(t1.str().find("sAMOTA"), std::string::npos);
  e.protocol = "3d";
  e.json = true;
  ASSERT_EQ(RunEval(e, t2, e1), 0);
  e.protocol = "ab3dmot";
  std::ostringstream t3;
  ASSERT_EQ(RunEval(e, t3, e1), 0);
  // The sample's 2D boxes are zero: without the sticky flag (--fixed) the shipped protocol
  // ignores every unmatched box, while 3d counts them.
  e.fixed = true;
  std::ostringstream t4, t5;
  ASSERT_EQ(RunEval(e, t4, e1), 0);
  e.protocol = "3d";
  ASSERT_EQ(RunEval(e, t5, e1), 0);
  EXPECT_EQ(nlohmann::json::parse(t4.str())["metrics"]["fp"].get<int>(), 0) << t4.str();
  EXPECT_GT(nlohmann::json::parse(t5.str())["metrics"]["fp"].get<int>(), 0) << t5.str();
  EXPECT_NE(t2.str(), t3.str());
}

TEST(CliTest, SingleModeWithTwoAgentsWritesOneFolderPerAgent) {
  testing::TempDir tmp;
  std::ostringstream out, err;
  ASSERT_EQ(RunTrack(SampleTrack(tmp.path(), "single"), out, err), 0) << err.str();
  EXPECT_TRUE(fs::exists(tmp.File("ego/0000.txt")));
  EXPECT_TRUE(fs::exists(tmp.File("1/0001.txt")));
}

TEST(CliTest, MalformedDetectionLineNamesFileLineAndField) {
  testing::TempDir tmp;
  fs::create_directories(tmp.File("det"));
  fs::copy_file(Sample() + "/detection/ego/0000.txt", tmp.File("det/0000.txt"));
  std::ofstream(tmp.File("det/0001.txt")) << "0,2,0,0,0,0,0.5,1.5,1.8,4.0,1.0,-1.0,2.0,0.1,0\n"
                                          << "1,2,0,0,0,0,0.5,1.5,oops,4.0,1.0,-1.0,2.0,0.1,0\n";
  TrackArgs a = SampleTrack(tmp.File("out"));
  a.det = {"ego=" + tmp.File("det")};
  std::ostringstream out, err;
  EXPECT_EQ(RunTrack(a, out, err), 2);
  EXPECT_NE(err.str().find("det/0001.txt:2"), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("'w'"), std::string::npos) << err.str();
  // The sequence before it was tracked and written, as it is when the files are read one by one
  // (they are read ahead of the tracking, and written behind it).
  EXPECT_GT(fs::file_size(tmp.File("out/0000.txt")), 0u);
}

TEST(CliTest, AFailedWriteIsReportedAndStopsTheRun) {
  testing::TempDir tmp;
  fs::create_directories(tmp.File("out/0000.txt"));  // the first result file cannot be written
  std::ostringstream out, err;
  EXPECT_EQ(RunTrack(SampleTrack(tmp.File("out")), out, err), 2);
  EXPECT_NE(err.str().find("0000.txt"), std::string::npos) << err.str();
  EXPECT_FALSE(fs::exists(tmp.File("out/0001.txt"))) << "the run goes on after a failed write";
}

TEST(CliTest, MissingDetectionFileIsAnEmptySequence) {
  testing::TempDir tmp;
  fs::create_directories(tmp.File("det"));
  fs::copy_file(Sample() + "/detection/ego/0000.txt", tmp.File("det/0000.txt"));
  TrackArgs a = SampleTrack(tmp.File("out"));
  a.det = {"ego=" + tmp.File("det")};
  std::ostringstream out, err;
  ASSERT_EQ(RunTrack(a, out, err), 0) << err.str();
  EXPECT_EQ(fs::file_size(tmp.File("out/0001.txt")), 0u);
  EXPECT_GT(fs::file_size(tmp.File("out/0000.txt")), 0u);
}

// cdkf eval --jobs: the sequences read and the metric families evaluated on several threads give
// the serial evaluation's document byte for byte (every family, both protocols, the sweep and
// HOTA per alpha); on V2V4Real's train split too when CDKF_DATA is set.
TEST(CliTest, EvalOnSeveralThreadsPrintsTheSerialDocument) {
  auto document = [](EvalArgs e, int jobs) {
    e.json = true;
    e.per_recall = true;
    e.jobs = jobs;
    std::ostringstream out, err;
    EXPECT_EQ(RunEval(e, out, err), 0) << err.str();
    return out.str() + err.str();
  };
  testing::TempDir tmp;
  std::ostringstream out, err;
  ASSERT_EQ(RunTrack(SampleTrack(tmp.File("agg")), out, err), 0) << err.str();
  for (const char* protocol : {"ab3dmot", "3d"}) {
    EvalArgs e = SampleEval(tmp.File("agg"));
    e.protocol = protocol;
    const std::string serial = document(e, 1);
    EXPECT_NE(serial.find("\"hota\""), std::string::npos);
    EXPECT_EQ(document(e, 2), serial) << protocol;
    EXPECT_EQ(document(e, 5), serial) << protocol;
  }
  const std::string data = testing::EnvFolder("CDKF_DATA");
  if (data.empty())
    GTEST_SKIP() << "set CDKF_DATA=<shared>/data to compare on V2V4Real's train split";
  const std::string train = data + "/v2v4real/train";
  TrackArgs t = SampleTrack(tmp.File("train"));
  t.det = {"ego=" + train + "/detection/ego", "1=" + train + "/detection/1"};
  t.seqmap = train + "/seqmap.txt";
  ASSERT_EQ(RunTrack(t, out, err), 0) << err.str();
  EvalArgs e;
  e.labels = train + "/label";
  e.seqmap = train + "/seqmap.txt";
  e.results = tmp.File("train");
  EXPECT_EQ(document(e, 2), document(e, 1));
}

TEST(CliTest, BadDetSpecIsRejected) {
  testing::TempDir tmp;
  TrackArgs a = SampleTrack(tmp.path());
  std::ostringstream out, err;
  a.det = {"ego"};
  EXPECT_EQ(RunTrack(a, out, err), 2);
  EXPECT_NE(err.str().find("NAME=DIR"), std::string::npos) << err.str();
  a.det = {"ego=" + tmp.File("nope")};
  EXPECT_EQ(RunTrack(a, out, err), 2);
  EXPECT_NE(err.str().find("not a directory"), std::string::npos) << err.str();
}

TEST(CliTest, DuplicateTrackIdInResultsIsReportedWithLines) {
  testing::TempDir tmp;
  const std::string line = "0 5 Car 0 0 0 0 0 0 0 1.5 1.8 4.0 1.0 -1.0 2.0 0.1 0.9\n";
  std::ofstream(tmp.File("0000.txt")) << line << line;
  std::ostringstream out, err;
  EXPECT_EQ(RunEval(SampleEval(tmp.path()), out, err), 2);
  EXPECT_NE(err.str().find("0000.txt:2"), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("line 1"), std::string::npos) << err.str();
}

using testing::RunBinary;

// Issue 30: `--version` said 0.2.0 for every build. Both programs name the commit they were
// built from: the source tree's HEAD at configure time, +dirty with changed tracked files.
TEST(CliBinaryTest, BothProgramsPrintTheBuildsVersionAndCommit) {
  std::string out;
  ASSERT_EQ(RunBinary("--version", &out), 0) << out;
  EXPECT_EQ(out, std::string("cdkf ") + kVersion + " (commit " + kCommit + ")\n");
  ASSERT_EQ(support::Shell(testing::BinPath("cdkf-server") + " --version 2>&1", &out), 0) << out;
  EXPECT_EQ(out, std::string("cdkf-server ") + kVersion + " (commit " + kCommit + ")\n");
  EXPECT_STRNE(kVersion, "");
  EXPECT_EQ(std::string(kBuild), std::string(kVersion) + " (commit " + kCommit + ")");
  EXPECT_TRUE(std::regex_match(kCommit, std::regex("[0-9a-f]{40}(\\+dirty)?|unknown"))) << kCommit;
  // Built from a git checkout (the test's source tree), the commit is that tree's HEAD.
  const std::string source = std::string(CDKF_SAMPLE_DIR) + "/../..";
  std::string head;
  if (support::Shell("git -C " + source + " rev-parse HEAD 2>/dev/null", &head) == 0 &&
      !head.empty() && std::string(kCommit) != "unknown") {
    EXPECT_EQ(std::string(kCommit).substr(0, 40), head.substr(0, 40))
        << "the build is older than the checkout's HEAD: configure again";
  }
}

TEST(CliBinaryTest, UnknownProtocolIsAnArgumentError) {
  std::string out;
  const int rc = RunBinary("eval --labels " + Sample() + "/label --seqmap " + Sample() +
                               "/seqmap.txt --results " + Sample() + "/label --protocol 2d",
                           &out);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("--protocol"), std::string::npos) << out;
}

TEST(CliBinaryTest, MissingSeqmapIsNamed) {
  std::string out;
  const int rc = RunBinary("eval --labels " + Sample() +
                               "/label --seqmap /nonexistent/seqmap "
                               "--results " +
                               Sample() + "/label",
                           &out);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("/nonexistent/seqmap"), std::string::npos) << out;
}

TEST(CliBinaryTest, TrackAndEvalThroughTheBinary) {
  testing::TempDir tmp;
  std::string out;
  ASSERT_EQ(RunBinary("track --det ego=" + Sample() + "/detection/ego --seqmap " + Sample() +
                          "/seqmap.txt --out " + tmp.path(),
                      &out),
            0)
      << out;
  ASSERT_EQ(RunBinary("eval --labels " + Sample() + "/label --seqmap " + Sample() +
                          "/seqmap.txt --results " + tmp.path() + " --json",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("\"samota\""), std::string::npos) << out;
}

// Every usage error exits 2 with CLI11's message, whatever CLI11's own code for it (104, 105,
// 106, 109, ...); --help and --version exit 0; a mistyped command gets a suggestion.
TEST(CliBinaryTest, EveryUsageErrorExits2) {
  const std::string s = Sample();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"summary abc", "abc"},
      {"track --preset cdfk --det ego=" + s + "/detection/ego --seqmap " + s +
           "/seqmap.txt --out /tmp/x",
       "cdfk"},
      {"submit", "--det"},
      {"submit --preset cdfk --det ego=" + s + "/detection/ego --seqmap " + s +
           "/seqmap.txt --name x --timeout 100",
       "--preset: cdfk not in"},
      {"runs --foo", "--foo"},
      {"runs --since yesterday", "'yesterday' is not an ISO-8601 date"},
      {"runs --since 2026-02-30", "not a date of the calendar"},
      {"eval --labels " + s + "/label", "--seqmap"},
      {"", "subcommand"},
      {"evl", "did you mean 'eval'?"},
      {"sumary 3", "did you mean 'summary'?"},
      {"frobnicate", "'frobnicate' is not a command"},
  };
  for (const auto& [args, says] : cases) {
    std::string out;
    EXPECT_EQ(RunBinary(args, &out), 2) << "cdkf " << args << ": " << out;
    EXPECT_NE(out.find(says), std::string::npos) << "cdkf " << args << ": " << out;
  }
  std::string out;
  EXPECT_EQ(RunBinary("--help", &out), 0);
  EXPECT_EQ(RunBinary("runs --help", &out), 0);
  // Help shows the defaults, and track and submit share theirs.
  for (const char* cmd : {"track", "submit"}) {
    EXPECT_EQ(RunBinary(std::string(cmd) + " --help", &out), 0);
    EXPECT_NE(out.find("cascade}=cdkf"), std::string::npos) << cmd << ": " << out;
  }
  EXPECT_NE(out.find("REQUIRED"), std::string::npos) << "required options are marked: " << out;
  EXPECT_EQ(RunBinary("frobnicate", &out), 2);
  EXPECT_EQ(out.find("did you mean"), std::string::npos) << "nothing near: " << out;
}

}  // namespace
}  // namespace cdkf::client
