// cdkf report: the offline form on the bundled sample (page, SVG files, tables, plots, no network
// references, same bytes for the same inputs, bad --frames), the page rendered in headless
// Chromium (skipped when chromium is not installed), and the RUN form against a real
// cdkf-server.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "cdkf/support/process.h"
#include "commands.h"
#include "sample_submission.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string Sample() { return CDKF_SAMPLE_DIR; }

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int Count(const std::string& s, const std::string& what) {
  int n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + what.size())) ++n;
  return n;
}

using support::Shell;

// Every http:// or https:// of a page, other than the SVG namespace name (an identifier that is
// never fetched), and every src/href that leaves the folder.
std::vector<std::string> NetworkReferences(std::string page) {
  std::vector<std::string> found;
  const std::regex link(R"re((src|href)\s*=\s*["']?\s*([a-zA-Z][a-zA-Z0-9+.-]*:|//)[^"' >]*)re");
  for (std::sregex_iterator it(page.begin(), page.end(), link), end; it != end; ++it)
    found.push_back(it->str());
  const std::string ns = "\"http://www.w3.org/2000/svg\"";
  for (size_t at = page.find(ns); at != std::string::npos; at = page.find(ns))
    page.erase(at, ns.size());
  for (const char* scheme : {"http://", "https://"}) {
    if (const size_t at = page.find(scheme); at != std::string::npos)
      found.push_back(page.substr(at, 60));
  }
  return found;
}

class ReportTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new testing::TempDir();
    TrackArgs t;
    t.det = {"ego=" + Sample() + "/detection/ego", "1=" + Sample() + "/detection/1"};
    t.seqmap = Sample() + "/seqmap.txt";
    t.preset = "cdkf";
    t.out = tmp_->File("results");
    std::ostringstream out, err;
    ASSERT_EQ(RunTrack(t, out, err), 0) << err.str();
  }
  static void TearDownTestSuite() { delete tmp_; }

  static ReportArgs Offline(const std::string& out) {
    ReportArgs a;
    a.results = {tmp_->File("results")};
    a.det = {"ego=" + Sample() + "/detection/ego", "1=" + Sample() + "/detection/1"};
    a.labels = Sample() + "/label";
    a.seqmap = Sample() + "/seqmap.txt";
    a.frames = "0000:20,0002:5";
    a.out = out;
    return a;
  }

  static testing::TempDir* tmp_;
  testing::TempDir dir_;
};
testing::TempDir* ReportTest::tmp_ = nullptr;

// The representatives drawn are the ones the pipeline gave its tracker (cdkf track
// --dump-stages), for a configuration whose rules (error model, consistency gate, best-localized
// anchors and representatives, the disputed boxes' score) no copy of the stages would know.
TEST_F(ReportTest, RepresentativesAreThoseThePipelineTracked) {
  TrackArgs t;
  t.det = {"ego=" + Sample() + "/detection/ego", "1=" + Sample() + "/detection/1"};
  t.seqmap = Sample() + "/seqmap.txt";
  t.preset = "cdkf";
  t.out = dir_.File("tracked");
  t.dump_stages = dir_.File("stages");
  std::ostringstream out, err;
  ASSERT_EQ(RunTrack(t, out, err), 0) << err.str();
  for (const auto& [seq, frame] : {std::pair<std::string, int>{"0000", 20}, {"0002", 5}}) {
    std::multiset<std::string> dumped, drawn;
    std::istringstream in(ReadAll(dir_.File("stages/representatives/" + seq + ".txt")));
    for (std::string line; std::getline(in, line);) {
      std::istringstream fields(line);
      std::vector<std::string> f;
      for (std::string x; fields >> x;) f.push_back(x);
      ASSERT_EQ(f.size(), 18u) << line;
      if (std::stoi(f[0]) != frame) continue;
      // Result line: ... h w l x y z ry score (x, z: the ground plane the view draws).
      char rep[96];
      std::snprintf(rep, sizeof rep, "%.3f at x %.2f m, z %.2f m", std::stod(f[17]),
                    std::stod(f[13]), std::stod(f[15]));
      dumped.insert(rep);
    }
    ASSERT_FALSE(dumped.empty()) << seq;
    std::ostringstream o, e;
    ReportArgs a = Offline(dir_.File("r-" + seq));
    a.frames = seq + ":" + std::to_string(frame);
    ASSERT_EQ(RunReport(a, o, e), 0) << e.str();
    char name[64];
    std::snprintf(name, sizeof name, "r-%s/bev-%s-%06d.svg", seq.c_str(), seq.c_str(), frame);
    const std::string bev = ReadAll(dir_.File(name));
    const std::string tip = "<title>representative, score ";
    for (size_t at = bev.find(tip); at != std::string::npos; at = bev.find(tip, at + 1)) {
      const size_t from = at + tip.size();
      drawn.insert(bev.substr(from, bev.find('<', from) - from));
    }
    EXPECT_EQ(drawn, dumped) << seq << ":" << frame;
  }
}

TEST_F(ReportTest, OfflinePageHasTablesPlotsAndSvgFiles) {
  std::ostringstream out, err;
  ASSERT_EQ(RunReport(Offline(dir_.File("r")), out, err), 0) << err.str();
  EXPECT_NE(out.str().find("1 run, 3 sequences, 7 plots"), std::string::npos) << out.str();
  const std::string html = ReadAll(dir_.File("r/index.html"));
  // One SVG file per plot, and the same SVG inline in the page.
  for (const char* id : {"alpha-all", "sweep-3d", "sweep-ab3dmot", "metrics-3d", "metrics-ab3dmot",
                         "bev-0000-000020", "bev-0002-000005"}) {
    const std::string file = dir_.File(std::string("r/") + id + ".svg");
    ASSERT_TRUE(fs::exists(file)) << file;
    const std::string svg = ReadAll(file);
    EXPECT_EQ(svg.rfind("<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"" + std::string(id), 0), 0u)
        << svg.substr(0, 200);
    EXPECT_NE(html.find(svg), std::string::npos) << id << " is inlined byte for byte";
  }
  EXPECT_EQ(Count(html, "<svg "), 7);
  // Tables: summary per protocol, every sequence per protocol.
  for (const char* row : {"summary-3d", "summary-ab3dmot", "seq-3d-0000", "seq-3d-0001",
                          "seq-3d-0002", "seq-ab3dmot-0000", "seq-ab3dmot-0002"}) {
    EXPECT_NE(html.find("<tr id=\"" + std::string(row) + "\">"), std::string::npos) << row;
  }
  // TrackEval's metrics are in the tables, and every cell has one number format: a count, two
  // decimals, or n/a.
  for (const char* head : {"<th>HOTA</th>", "<th>DetA</th>", "<th>AssA</th>", "<th>IDF1</th>"})
    EXPECT_NE(html.find(head), std::string::npos) << head;
  const std::regex cell(R"(<td[^>]*>([^<]*)</td>)");
  const std::regex number(R"(-?[0-9]+(\.[0-9]{2})?|n/a)");
  for (const char* row : {"summary-3d", "summary-ab3dmot", "seq-3d-0000", "seq-ab3dmot-0002"}) {
    const size_t at = html.find("<tr id=\"" + std::string(row) + "\">");
    ASSERT_NE(at, std::string::npos) << row;
    const std::string tr = html.substr(at, html.find("</tr>", at) - at);
    int cells = 0;
    for (std::sregex_iterator it(tr.begin(), tr.end(), cell), end; it != end; ++it, ++cells) {
      if (cells == 0) continue;  // the protocol or sequence name
      EXPECT_TRUE(std::regex_match((*it)[1].str(), number)) << row << ": " << (*it)[1].str();
    }
    EXPECT_EQ(cells, 19) << row;
  }
  // The sweep: sMOTA and MOTA lines with points.
  const std::string sweep = ReadAll(dir_.File("r/sweep-3d.svg"));
  EXPECT_EQ(Count(sweep, "<polyline class=\"smota\""), 1);
  EXPECT_EQ(Count(sweep, "<polyline class=\"mota\""), 1);
  EXPECT_GT(Count(sweep, "class=\"smota-point\""), 5);
  EXPECT_EQ(Count(sweep, "class=\"operating-point\""), 1) << "the best-MOTA pass, marked once";
  // HOTA, DetA and AssA against alpha: a point per alpha, the values of cdkf eval --per-recall.
  const std::string alpha = ReadAll(dir_.File("r/alpha-all.svg"));
  for (const char* line : {"hota", "deta", "assa"}) {
    EXPECT_EQ(Count(alpha, "<polyline class=\"" + std::string(line) + "\""), 1) << line;
    EXPECT_EQ(Count(alpha, "class=\"" + std::string(line) + "-point\""), 19) << line;
  }
  {
    const json report = json::parse(ReadAll(dir_.File("r/summary.json")));
    const ReportArgs r = Offline("");
    EvalArgs e;
    e.labels = r.labels;
    e.seqmap = r.seqmap;
    e.results = r.results[0];
    e.json = true;
    e.per_recall = true;
    std::ostringstream eo, ee;
    ASSERT_EQ(RunEval(e, eo, ee), 0) << ee.str();
    const json offline = json::parse(eo.str())["metrics"]["hota_alpha"];
    ASSERT_EQ(report["hota_alpha"]["alpha"].size(), 19u);
    for (const char* k : {"alpha", "hota", "deta", "assa", "loca"}) {
      EXPECT_EQ(report["hota_alpha"][k], offline[k]) << k;
    }
  }
  // The bird's-eye view: ground truth, both agents' detections, representatives, tracks + ids.
  const std::string bev = ReadAll(dir_.File("r/bev-0000-000020.svg"));
  for (const char* cls :
       {"class=\"gt gt-", "class=\"det det-0\"", "class=\"det det-1\"", "class=\"rep\"",
        "class=\"track track-", "class=\"track-id\"", "class=\"legend\"", "class=\"ego\""}) {
    EXPECT_GT(Count(bev, cls), 0) << cls;
  }
  EXPECT_LE(Count(bev, "class=\"rep\""),
            Count(bev, "class=\"det det-0\"") + Count(bev, "class=\"det det-1\""))
      << "fusion never adds boxes";
  EXPECT_NE(bev.find("agent 1 detection"), std::string::npos);
  EXPECT_TRUE(NetworkReferences(html).empty()) << NetworkReferences(html)[0];
  // summary.json doubles as a gate baseline.
  const json s = json::parse(ReadAll(dir_.File("r/summary.json")));
  EXPECT_TRUE(s["evaluation"]["overall"]["3d"]["samota"].is_number());
  EXPECT_FALSE(s["sweep"]["ab3dmot"].empty());
  GateArgs g;
  g.labels = Sample() + "/label";
  g.seqmap = Sample() + "/seqmap.txt";
  g.results = tmp_->File("results");
  g.baseline = dir_.File("r/summary.json");
  g.max_drop = 0;
  std::ostringstream gout, gerr;
  EXPECT_EQ(RunGate(g, gout, gerr), 0) << gout.str() << gerr.str();
}

// The marks the views and players draw are the evaluator's: over every frame of every player,
// the false positives, misses and ID switches add up to the summary's FP, FN and IDS (protocol 3d,
// the marks' default), and every frame of each sequence has its player frame.
TEST_F(ReportTest, PlayersMarkEveryFrameAsTheEvaluatorCounted) {
  std::ostringstream out, err;
  ASSERT_EQ(RunReport(Offline(dir_.File("r")), out, err), 0) << err.str();
  const json summary = json::parse(ReadAll(dir_.File("r/summary.json")));
  const json& overall = summary["evaluation"]["overall"]["3d"];
  int64_t fp = 0, fn = 0, ids = 0, tp = 0;
  for (const char* seq : {"0000", "0001", "0002"}) {
    const std::string page = ReadAll(dir_.File(std::string("r/player-") + seq + ".html"));
    const std::string open = "<script type=\"application/json\" id=\"player-data\">";
    const size_t at = page.find(open);
    ASSERT_NE(at, std::string::npos) << seq;
    const size_t from = at + open.size();
    const json data = json::parse(page.substr(from, page.find("</script>", from) - from));
    ASSERT_EQ(data["frames"].size(), 40u) << seq;
    for (size_t f = 0; f < 40; ++f) {
      EXPECT_EQ(data["frames"][f]["frame"], f);
      for (const json& shape : data["frames"][f]["layout"]["s"]) {
        const int look = shape[0].get<int>();  // report_scene.h's Look
        fp += look == 6;
        fn += look == 1;
        ids += look == 5;
        tp += look == 4 || look == 5;
      }
    }
  }
  EXPECT_EQ(fp, overall["fp"].get<int64_t>());
  EXPECT_EQ(fn, overall["fn"].get<int64_t>());
  EXPECT_EQ(ids, overall["ids"].get<int64_t>());
  EXPECT_GT(ids, 0);
  EXPECT_LE(tp, overall["tp"].get<int64_t>()) << "the summary's TP also counts ignored matches";
  EXPECT_GT(tp, 0);
}

TEST_F(ReportTest, SameInputsGiveTheSameBytes) {
  std::ostringstream o1, e1, o2, e2;
  ASSERT_EQ(RunReport(Offline(dir_.File("a")), o1, e1), 0) << e1.str();
  ASSERT_EQ(RunReport(Offline(dir_.File("b")), o2, e2), 0) << e2.str();
  for (const char* f : {"index.html", "summary.json", "bev-0000-000020.svg", "sweep-3d.svg"}) {
    EXPECT_EQ(ReadAll(dir_.File(std::string("a/") + f)), ReadAll(dir_.File(std::string("b/") + f)))
        << f;
  }
}

TEST_F(ReportTest, DefaultFramesAndNoDetections) {
  ReportArgs a = Offline(dir_.File("r"));
  a.frames.clear();
  a.det.clear();
  std::ostringstream out, err;
  ASSERT_EQ(RunReport(a, out, err), 0) << err.str();
  // The middle frame (20 of 0..39) of each sequence.
  for (const char* f : {"bev-0000-000020.svg", "bev-0001-000020.svg", "bev-0002-000020.svg"})
    EXPECT_TRUE(fs::exists(dir_.File(std::string("r/") + f))) << f;
  const std::string bev = ReadAll(dir_.File("r/bev-0001-000020.svg"));
  EXPECT_EQ(Count(bev, "class=\"det "), 0);
  EXPECT_EQ(Count(bev, "class=\"rep\""), 0);
  EXPECT_GT(Count(bev, "class=\"track track-"), 0);
}

TEST_F(ReportTest, BadArgumentsAreUsageErrors) {
  const std::vector<std::pair<std::string, std::string>> frames = {
      {"0000", "expected SEQ:FRAME"},
      {"9999:1", "no sequence '9999'"},
      {"0000:40", "outside sequence 0000 (0..39)"},
      {"0000:x", "'x' is not a frame number"},
  };
  for (const auto& [spec, why] : frames) {
    ReportArgs a = Offline(dir_.File("r"));
    a.frames = "0001:3," + spec;
    std::ostringstream out, err;
    EXPECT_EQ(RunReport(a, out, err), 2) << spec;
    EXPECT_NE(err.str().find("--frames '" + spec + "'"), std::string::npos) << err.str();
    EXPECT_NE(err.str().find(why), std::string::npos) << err.str();
  }
  ReportArgs a = Offline(dir_.File("r"));
  a.labels.clear();
  std::ostringstream out, err;
  EXPECT_EQ(RunReport(a, out, err), 2);
  EXPECT_NE(err.str().find("--labels"), std::string::npos) << err.str();
  a = Offline(dir_.File("r"));
  a.preset = "nope";
  std::ostringstream out2, err2;
  EXPECT_EQ(RunReport(a, out2, err2), 2);
  EXPECT_NE(err2.str().find("nope"), std::string::npos) << err2.str();
  a = Offline(dir_.File("r"));
  a.protocol = "2d";
  std::ostringstream out3, err3;
  EXPECT_EQ(RunReport(a, out3, err3), 2);
  EXPECT_NE(err3.str().find("--protocol: protocol must be 3d or ab3dmot, got '2d'"),
            std::string::npos)
      << err3.str();
  a = Offline(dir_.File("r"));
  a.results = {"x=" + tmp_->File("results"), "x=" + tmp_->File("results")};
  std::ostringstream out4, err4;
  EXPECT_EQ(RunReport(a, out4, err4), 2);
  EXPECT_NE(err4.str().find("the name 'x' is given twice"), std::string::npos) << err4.str();
}

using testing::ServerProcess;

TEST_F(ReportTest, RunFormAgainstARealServer) {
  const std::string partition = "cdkf-report-" + std::to_string(::getpid());
  ServerProcess server(dir_.File("cdkf.sqlite"), partition);
  const ServiceArgs s = testing::SampleSubmission(partition, "report <run> & co", "cdkf", 40);
  std::ostringstream sout, serr;
  ASSERT_EQ(RunSubmit(s, sout, serr), 0) << serr.str();
  const json submitted = json::parse(sout.str());
  const int64_t run = submitted["run"]["id"].get<int64_t>();

  ReportArgs a;
  a.runs = {run};
  a.service.partition = partition;
  a.service.timeout_ms = 8000;
  a.det = s.det;
  a.labels = s.labels;
  a.seqmap = s.seqmap;
  a.frames = "0001:12";
  a.out = dir_.File("r");
  std::ostringstream out, err;
  ASSERT_EQ(RunReport(a, out, err), 0) << err.str();
  EXPECT_EQ(err.str().find("warning"), std::string::npos)
      << "the exported tracks evaluate to the stored evaluation: " << err.str();
  const std::string html = ReadAll(dir_.File("r/index.html"));
  EXPECT_NE(html.find("report &lt;run&gt; &amp; co"), std::string::npos)
      << "the run's name, escaped";
  EXPECT_NE(html.find("<tr id=\"seq-3d-0002\">"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir_.File("r/sweep-3d.svg")));
  EXPECT_TRUE(fs::exists(dir_.File("r/results/0001.txt")));
  const std::string bev = ReadAll(dir_.File("r/bev-0001-000012.svg"));
  EXPECT_GT(Count(bev, "class=\"track track-"), 0);
  EXPECT_GT(Count(bev, "class=\"rep\""), 0);
  const json summary = json::parse(ReadAll(dir_.File("r/summary.json")));
  EXPECT_EQ(summary["evaluation"]["overall"], submitted["evaluation"]["overall"]);
  EXPECT_EQ(summary["run"]["id"], run);
  EXPECT_TRUE(NetworkReferences(html).empty());

  // Only the run: the server sends its stored inputs (ground truth, both agents' detections),
  // so the page has the sweep and the views the options gave above, byte for byte.
  ReportArgs b;
  b.runs = {run};
  b.service = a.service;
  b.frames = a.frames;
  b.out = dir_.File("bare");
  std::ostringstream out2, err2;
  ASSERT_EQ(RunReport(b, out2, err2), 0) << err2.str();
  EXPECT_EQ(err2.str().find("warning"), std::string::npos) << err2.str();
  const std::string bare = ReadAll(dir_.File("bare/index.html"));
  EXPECT_EQ(bare.find("id=\"sweep-missing\""), std::string::npos);
  EXPECT_NE(bare.find("the run&apos;s stored input frames (120 frames; 2 agents, with ground "
                      "truth)"),
            std::string::npos);
  for (const char* f : {"bev-0001-000012.svg", "sweep-3d.svg", "summary.json", "player-0002.html"})
    EXPECT_EQ(ReadAll(dir_.File(std::string("bare/") + f)),
              ReadAll(dir_.File(std::string("r/") + f)))
        << f;

  // A run the server does not have.
  b.runs = {run + 100};
  std::ostringstream out3, err3;
  EXPECT_EQ(RunReport(b, out3, err3), 4) << err3.str();
}

}  // namespace
}  // namespace cdkf::client
