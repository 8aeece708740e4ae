// cdkf gate in-process on the bundled sample: requirements that pass and fail, a baseline drop
// within and beyond --max-drop, counts with and without --max-increase, the JUnit XML parsed back
// by a small XML reader, the JSON report, bad expressions and files; the real binary's exit
// codes; and --run against a real cdkf-server.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "rpc.h"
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

// The sample tracked once (preset cdkf-paper, both agents) for every test here; the relative
// limits below need its FN above 60 (the cdkf preset misses fewer boxes of the sample).
class GateTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new testing::TempDir();
    TrackArgs t;
    t.det = {"ego=" + Sample() + "/detection/ego", "1=" + Sample() + "/detection/1"};
    t.seqmap = Sample() + "/seqmap.txt";
    t.preset = "cdkf-paper";
    t.out = tmp_->File("results");
    std::ostringstream out, err;
    ASSERT_EQ(RunTrack(t, out, err), 0) << err.str();
    EvalArgs e;
    e.labels = Sample() + "/label";
    e.seqmap = Sample() + "/seqmap.txt";
    e.results = t.out;
    e.json = true;
    std::ostringstream jout, jerr;
    ASSERT_EQ(RunEval(e, jout, jerr), 0) << jerr.str();
    eval_ = new json(json::parse(jout.str()));
    std::ofstream(tmp_->File("eval.json")) << jout.str();
  }
  static void TearDownTestSuite() {
    delete eval_;
    delete tmp_;
  }

  static GateArgs Args() {
    GateArgs a;
    a.labels = Sample() + "/label";
    a.seqmap = Sample() + "/seqmap.txt";
    a.results = tmp_->File("results");
    return a;
  }
  static double Metric(const char* k) { return (*eval_)["metrics"][k].get<double>(); }
  // A baseline file: the sample's eval --json with `changes` applied.
  std::string Baseline(const std::string& name, const std::map<std::string, double>& changes) {
    json b = *eval_;
    for (const auto& [k, v] : changes) b["metrics"][k] = v;
    const std::string path = dir_.File(name);
    std::ofstream(path) << b.dump();
    return path;
  }

  static testing::TempDir* tmp_;
  static json* eval_;
  testing::TempDir dir_;
};
testing::TempDir* GateTest::tmp_ = nullptr;
json* GateTest::eval_ = nullptr;

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", v);
  return buf;
}

TEST_F(GateTest, PassingRequirementsExitZeroAndPrintATable) {
  GateArgs a = Args();
  a.require = {"samota>=" + Num(Metric("samota") - 1),
               "ids <= " + std::to_string(static_cast<int>(Metric("ids")) + 10), "MOTA > -100",
               "tp==" + std::to_string(static_cast<int>(Metric("tp")))};
  std::ostringstream out, err;
  EXPECT_EQ(RunGate(a, out, err), 0) << out.str() << err.str();
  EXPECT_NE(out.str().find("gate: PASS (4 of 4 checks passed)"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find(" samota "), std::string::npos) << out.str();
  EXPECT_NE(out.str().find(Num(Metric("samota"))), std::string::npos) << out.str();
  EXPECT_EQ(out.str().find("FAIL"), std::string::npos) << out.str();
}

TEST_F(GateTest, FailingRequirementExitsOneAndNamesTheCheck) {
  GateArgs a = Args();
  a.require = {"samota>=" + Num(Metric("samota") + 0.01), "ids<=100000"};
  std::ostringstream out, err;
  EXPECT_EQ(RunGate(a, out, err), 1) << out.str() << err.str();
  EXPECT_NE(out.str().find("gate: FAIL (1 of 2 checks passed)"), std::string::npos) << out.str();
  EXPECT_NE(err.str().find("FAIL samota>="), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("is not >="), std::string::npos) << err.str();
}

TEST_F(GateTest, RequirementFileWithComments) {
  GateArgs a = Args();
  a.require_file = dir_.File("gate.txt");
  std::ofstream(a.require_file) << "# accuracy\nsamota >= 1   # at least something\n\n"
                                << "fp <= 100000\n";
  std::ostringstream out, err;
  EXPECT_EQ(RunGate(a, out, err), 0) << out.str() << err.str();
  EXPECT_NE(out.str().find("2 of 2 checks passed"), std::string::npos) << out.str();
  std::ofstream(a.require_file) << "samota >= 1\nsamota >>= 1\n";
  std::ostringstream out2, err2;
  EXPECT_EQ(RunGate(a, out2, err2), 2);
  EXPECT_NE(err2.str().find(a.require_file + ":2"), std::string::npos) << err2.str();
  EXPECT_NE(err2.str().find("'>>='"), std::string::npos) << err2.str();
  a.require_file = dir_.File("missing.txt");
  std::ostringstream out3, err3;
  EXPECT_EQ(RunGate(a, out3, err3), 2);
  EXPECT_NE(err3.str().find(a.require_file), std::string::npos) << err3.str();
}

TEST_F(GateTest, BaselineDropWithinMaxDropPassesAndBeyondFails) {
  GateArgs a = Args();
  // The baseline was 0.4 points better: within the default 0.5.
  a.baseline = Baseline("within.json", {{"samota", Metric("samota") + 0.4}});
  std::ostringstream out, err;
  EXPECT_EQ(RunGate(a, out, err), 0) << out.str() << err.str();
  EXPECT_NE(out.str().find("-0.40"), std::string::npos) << out.str();
  // 0.6 points better: the drop is beyond 0.5.
  a.baseline = Baseline("beyond.json", {{"samota", Metric("samota") + 0.6}});
  std::ostringstream out2, err2;
  EXPECT_EQ(RunGate(a, out2, err2), 1) << out2.str();
  EXPECT_NE(err2.str().find("FAIL baseline samota"), std::string::npos) << err2.str();
  EXPECT_NE(err2.str().find("dropped by 0.60, more than 0.50"), std::string::npos) << err2.str();
  // A wider --max-drop lets it through; an improvement always passes.
  a.max_drop = 1.0;
  std::ostringstream out3, err3;
  EXPECT_EQ(RunGate(a, out3, err3), 0) << out3.str();
  a.max_drop = 0.0;
  a.baseline =
      Baseline("better.json", {{"samota", Metric("samota") - 3}, {"mota", Metric("mota") - 1}});
  std::ostringstream out4, err4;
  EXPECT_EQ(RunGate(a, out4, err4), 0) << out4.str() << err4.str();
  EXPECT_NE(out4.str().find("+3.00"), std::string::npos) << out4.str();
}

TEST_F(GateTest, LowerIsBetterMetricsAndCounts) {
  GateArgs a = Args();
  // ML (a percentage) was 1 point lower in the baseline: a rise beyond 0.5 fails.
  a.baseline = Baseline("ml.json", {{"ml", Metric("ml") - 1}});
  std::ostringstream out, err;
  EXPECT_EQ(RunGate(a, out, err), 1) << out.str();
  EXPECT_NE(err.str().find("FAIL baseline ml"), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("rose by 1.00"), std::string::npos) << err.str();
  // FN was 10 lower: reported only by default...
  a.baseline = Baseline("fn.json", {{"fn", Metric("fn") - 10}});
  std::ostringstream out2, err2;
  EXPECT_EQ(RunGate(a, out2, err2), 0) << out2.str() << err2.str();
  EXPECT_NE(out2.str().find("(report only)"), std::string::npos) << out2.str();
  EXPECT_NE(out2.str().find("reported only"), std::string::npos) << out2.str();
  // ... and gated with --max-increase, as a count or relative to the baseline.
  a.max_increase = "2";
  std::ostringstream out3, err3;
  EXPECT_EQ(RunGate(a, out3, err3), 1) << out3.str();
  EXPECT_NE(err3.str().find("FAIL baseline fn"), std::string::npos) << err3.str();
  EXPECT_NE(err3.str().find("rose by 10, more than 2"), std::string::npos) << err3.str();
  EXPECT_EQ(err3.str().find("FAIL baseline ids"), std::string::npos) << err3.str();
  a.max_increase = "10";
  std::ostringstream out4, err4;
  EXPECT_EQ(RunGate(a, out4, err4), 0) << out4.str() << err4.str();
  ASSERT_GT(Metric("fn") - 10, 50) << "the relative limits below assume FN > 60";
  a.max_increase = "25%";
  std::ostringstream out5, err5;
  EXPECT_EQ(RunGate(a, out5, err5), 0) << out5.str() << err5.str();
  a.max_increase = "10%";
  std::ostringstream out5b, err5b;
  EXPECT_EQ(RunGate(a, out5b, err5b), 1) << out5b.str() << err5b.str();
  a.max_increase = "ten";
  std::ostringstream out6, err6;
  EXPECT_EQ(RunGate(a, out6, err6), 2);
  EXPECT_NE(err6.str().find("--max-increase 'ten'"), std::string::npos) << err6.str();
}

TEST_F(GateTest, BaselineInEveryAcceptedLayout) {
  GateArgs a = Args();
  // cdkf eval --json as written.
  a.baseline = tmp_->File("eval.json");
  a.json = dir_.File("gate.json");
  std::ostringstream out, err;
  ASSERT_EQ(RunGate(a, out, err), 0) << out.str() << err.str();
  // cdkf gate --json: its "metrics" are read; identical metrics, every delta 0.
  GateArgs b = Args();
  b.baseline = a.json;
  b.max_drop = 0;
  b.max_increase = "0";
  std::ostringstream out2, err2;
  EXPECT_EQ(RunGate(b, out2, err2), 0) << out2.str() << err2.str();
  // cdkf eval --json of a version before 0.3 (metrics at the top level), as users keep them.
  GateArgs legacy = Args();
  legacy.baseline = dir_.File("legacy-eval.json");
  json flat = (*eval_)["metrics"];
  for (const char* k : {"protocol", "class", "iou", "fixed", "sequences", "frames"})
    flat[k] = (*eval_)[k];
  std::ofstream(legacy.baseline) << flat.dump();
  legacy.max_drop = 0;
  std::ostringstream out_l, err_l;
  EXPECT_EQ(RunGate(legacy, out_l, err_l), 0) << out_l.str() << err_l.str();
  EXPECT_EQ(err_l.str().find("warning"), std::string::npos) << err_l.str();
  // cdkf summary --json: evaluation.overall.<protocol>.
  b.baseline = dir_.File("summary.json");
  const json metrics = (*eval_)["metrics"];
  std::ofstream(b.baseline)
      << json{{"run", {{"id", 1}}}, {"evaluation", {{"overall", {{"ab3dmot", metrics}}}}}}.dump();
  std::ostringstream out3, err3;
  EXPECT_EQ(RunGate(b, out3, err3), 0) << out3.str() << err3.str();
  b.protocol = "3d";
  std::ostringstream out4, err4;
  EXPECT_EQ(RunGate(b, out4, err4), 2);
  EXPECT_NE(err4.str().find("evaluation.overall.3d"), std::string::npos) << err4.str();
}

// A baseline evaluated with another protocol, IoU threshold or data set is refused (exit 2)
// naming what differs, unless --allow-mismatch; a gate --json report records what it evaluated.
TEST_F(GateTest, ABaselineEvaluatedAnotherWayIsRefusedNamingTheDifference) {
  auto gate = [](GateArgs a, std::string* err) {
    std::ostringstream out, e;
    const int rc = RunGate(a, out, e);
    *err = e.str();
    return rc;
  };
  std::string err;
  GateArgs a = Args();
  a.baseline = tmp_->File("eval.json");  // ab3dmot, IoU 0.25, 3 sequences, 120 frames
  a.protocol = "3d";
  EXPECT_EQ(gate(a, &err), 2);
  EXPECT_NE(err.find("protocol ab3dmot vs 3d"), std::string::npos) << err;
  EXPECT_NE(err.find("--allow-mismatch"), std::string::npos) << err;
  a = Args();
  a.baseline = tmp_->File("eval.json");
  a.iou = 0.5;
  EXPECT_EQ(gate(a, &err), 2);
  EXPECT_NE(err.find("IoU 0.25 vs 0.5"), std::string::npos) << err;
  // Two of the three sequences.
  a = Args();
  a.baseline = tmp_->File("eval.json");
  a.seqmap = dir_.File("two.txt");
  {
    std::ifstream in(Sample() + "/seqmap.txt");
    std::ofstream two(a.seqmap);
    std::string line;
    for (int i = 0; i < 2 && std::getline(in, line); ++i) two << line << "\n";
  }
  EXPECT_EQ(gate(a, &err), 2);
  EXPECT_NE(err.find("3 vs 2 sequences"), std::string::npos) << err;
  // Compared anyway when told, with the warning.
  a.allow_mismatch = true;
  EXPECT_NE(gate(a, &err), 2) << err;
  EXPECT_NE(err.find("warning: --baseline"), std::string::npos) << err;
  EXPECT_NE(err.find("compared anyway"), std::string::npos) << err;
  // A gate report records what it evaluated, and serves as a baseline of the same evaluation.
  GateArgs r = Args();
  r.require = {"samota>=0"};
  r.json = dir_.File("report.json");
  ASSERT_EQ(gate(r, &err), 0) << err;
  const json report = json::parse(ReadAll(r.json));
  EXPECT_EQ(report["evaluated"], (json{{"protocol", "ab3dmot"},
                                       {"iou", 0.25},
                                       {"sequences", 3},
                                       {"frames", 120},
                                       {"class", "car"}}));
  GateArgs again = Args();
  again.baseline = r.json;
  EXPECT_EQ(gate(again, &err), 0) << err;
  again.seqmap = dir_.File("two.txt");
  EXPECT_EQ(gate(again, &err), 2);
  EXPECT_NE(err.find("3 vs 2 sequences"), std::string::npos) << err;
  // A baseline that records none of it: compared, with a warning.
  json bare = *eval_;
  for (const char* k : {"protocol", "iou", "sequences", "frames", "class"}) bare.erase(k);
  GateArgs old = Args();
  old.baseline = dir_.File("bare.json");
  std::ofstream(old.baseline) << bare.dump();
  EXPECT_EQ(gate(old, &err), 0) << err;
  EXPECT_NE(err.find("does not say what it evaluated"), std::string::npos) << err;
}

TEST_F(GateTest, MissingOrBrokenBaselineIsAnInputErrorNamingTheFile) {
  GateArgs a = Args();
  a.baseline = dir_.File("nope/baseline.json");
  std::ostringstream out, err;
  EXPECT_EQ(RunGate(a, out, err), 2);
  EXPECT_NE(err.str().find(a.baseline), std::string::npos) << err.str();
  a.baseline = dir_.File("broken.json");
  std::ofstream(a.baseline) << "{\"samota\": ";
  std::ostringstream out2, err2;
  EXPECT_EQ(RunGate(a, out2, err2), 2);
  EXPECT_NE(err2.str().find(a.baseline + ": not valid JSON"), std::string::npos) << err2.str();
  std::ofstream(a.baseline) << "{\"answer\": 42}";
  std::ostringstream out3, err3;
  EXPECT_EQ(RunGate(a, out3, err3), 2);
  EXPECT_NE(err3.str().find("no metrics found"), std::string::npos) << err3.str();
  // A baseline it cannot use: metrics as strings, or every one null.
  std::ofstream(a.baseline) << R"({"samota": "89.6", "amota": 40})";
  std::ostringstream out4, err4;
  EXPECT_EQ(RunGate(a, out4, err4), 2);
  EXPECT_NE(err4.str().find("samota is a string, not a number"), std::string::npos) << err4.str();
  std::ofstream(a.baseline) << R"({"samota": null, "amota": null})";
  std::ostringstream out5, err5;
  EXPECT_EQ(RunGate(a, out5, err5), 2);
  EXPECT_NE(err5.str().find("every metric is null"), std::string::npos) << err5.str();
}

TEST_F(GateTest, BadExpressionsAreUsageErrorsSayingWhatIsWrong) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"samota", "no comparison operator"},
      {"foo>=1", "unknown metric 'foo'"},
      {">=85", "no metric"},
      {"samota>>85", "unknown operator '>>'"},
      {"samota=85", "unknown operator '='"},
      {"samota!=85", "unknown operator '!='"},
      {"samota>=", "no number after '>='"},
      {"samota>=8x5", "'8x5' is not a finite number"},
      {"samota>=inf", "'inf' is not a finite number"},
  };
  for (const auto& [expr, why] : cases) {
    GateArgs a = Args();
    a.require = {"samota>=0", expr};
    std::ostringstream out, err;
    EXPECT_EQ(RunGate(a, out, err), 2) << expr;
    EXPECT_NE(err.str().find("'" + expr + "'"), std::string::npos) << expr << ": " << err.str();
    EXPECT_NE(err.str().find(why), std::string::npos) << expr << ": " << err.str();
    EXPECT_TRUE(out.str().empty()) << "nothing is evaluated on a usage error: " << out.str();
  }
  Result<Requirement> r = ParseRequirement(" IDS <= 120.5 ");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->metric, "ids");
  EXPECT_EQ(r->op, "<=");
  EXPECT_DOUBLE_EQ(r->value, 120.5);
}

TEST_F(GateTest, OtherUsageErrors) {
  GateArgs a = Args();
  std::ostringstream out, err;
  EXPECT_EQ(RunGate(a, out, err), 2);
  EXPECT_NE(err.str().find("nothing to check"), std::string::npos) << err.str();
  a.require = {"samota>=0"};
  a.results = dir_.File("no-such-dir");
  std::ostringstream out2, err2;
  EXPECT_EQ(RunGate(a, out2, err2), 2);
  EXPECT_NE(err2.str().find(a.results), std::string::npos) << err2.str();
  a = Args();
  a.require = {"samota>=0"};
  a.protocol = "2d";
  std::ostringstream out3, err3;
  EXPECT_EQ(RunGate(a, out3, err3), 2);
  EXPECT_NE(err3.str().find("--protocol 2d"), std::string::npos) << err3.str();
}

// A small XML reader for the JUnit report: checks well-formedness (prolog, properly nested and
// matched tags, quoted attributes, known entities only, one root) and builds a tree.
struct XmlNode {
  std::string name;
  std::map<std::string, std::string> attrs;
  std::vector<XmlNode> children;
  std::string text;
};

class XmlReader {
 public:
  explicit XmlReader(std::string s) : s_(std::move(s)) {}
  bool Parse(XmlNode* root, std::string* error) {
    if (s_.rfind("<?xml", 0) == 0) {
      const size_t e = s_.find("?>");
      if (e == std::string::npos) return Fail("unterminated prolog", error);
      i_ = e + 2;
    }
    Skip();
    if (!Element(root)) return Fail(error_, error);
    Skip();
    if (i_ != s_.size()) return Fail("content after the root element", error);
    return true;
  }

 private:
  bool Fail(const std::string& why, std::string* error) {
    *error = why + " at offset " + std::to_string(i_);
    return false;
  }
  void Skip() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  bool Name(std::string* n) {
    const size_t b = i_;
    while (i_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[i_])) || s_[i_] == '-' ||
                              s_[i_] == '_' || s_[i_] == ':' || s_[i_] == '.'))
      ++i_;
    *n = s_.substr(b, i_ - b);
    return !n->empty();
  }
  bool Decode(const std::string& raw, std::string* out) {
    static const std::map<std::string, char> kEntities = {
        {"amp", '&'}, {"lt", '<'}, {"gt", '>'}, {"quot", '"'}, {"apos", '\''}};
    out->clear();
    for (size_t k = 0; k < raw.size(); ++k) {
      if (raw[k] == '<') return Err("'<' in text or attribute");
      if (raw[k] != '&') {
        *out += raw[k];
        continue;
      }
      const size_t semi = raw.find(';', k);
      if (semi == std::string::npos) return Err("unterminated entity");
      auto it = kEntities.find(raw.substr(k + 1, semi - k - 1));
      if (it == kEntities.end()) return Err("unknown entity " + raw.substr(k, semi - k + 1));
      *out += it->second;
      k = semi;
    }
    return true;
  }
  bool Err(const std::string& why) {
    error_ = why;
    return false;
  }
  bool Element(XmlNode* node) {
    if (i_ >= s_.size() || s_[i_] != '<') return Err("expected '<'");
    ++i_;
    if (!Name(&node->name)) return Err("expected an element name");
    for (;;) {
      Skip();
      if (i_ >= s_.size()) return Err("unterminated start tag");
      if (s_.compare(i_, 2, "/>") == 0) {
        i_ += 2;
        return true;
      }
      if (s_[i_] == '>') {
        ++i_;
        break;
      }
      std::string an;
      if (!Name(&an)) return Err("expected an attribute name");
      Skip();
      if (i_ >= s_.size() || s_[i_] != '=') return Err("expected '=' after " + an);
      ++i_;
      Skip();
      if (i_ >= s_.size() || (s_[i_] != '"' && s_[i_] != '\'')) return Err("unquoted attribute");
      const char q = s_[i_++];
      const size_t e = s_.find(q, i_);
      if (e == std::string::npos) return Err("unterminated attribute");
      std::string v;
      if (!Decode(s_.substr(i_, e - i_), &v)) return false;
      if (node->attrs.count(an)) return Err("attribute " + an + " twice");
      node->attrs[an] = v;
      i_ = e + 1;
    }
    for (;;) {
      const size_t lt = s_.find('<', i_);
      if (lt == std::string::npos) return Err("unterminated element " + node->name);
      std::string t;
      if (!Decode(s_.substr(i_, lt - i_), &t)) return false;
      node->text += t;
      i_ = lt;
      if (s_.compare(i_, 2, "</") == 0) {
        i_ += 2;
        std::string end;
        if (!Name(&end) || end != node->name)
          return Err("</" + end + "> closes <" + node->name + ">");
        Skip();
        if (i_ >= s_.size() || s_[i_] != '>') return Err("bad end tag");
        ++i_;
        return true;
      }
      node->children.emplace_back();
      if (!Element(&node->children.back())) return false;
    }
  }

  std::string s_;
  size_t i_ = 0;
  std::string error_;
};

TEST_F(GateTest, JunitXmlIsWellFormedWithTheRightCounts) {
  GateArgs a = Args();
  a.require = {"samota>=0", "ids<0", "precision<=100"};
  a.baseline = Baseline("b.json", {{"mota", Metric("mota") + 2}});  // one baseline failure
  a.junit = dir_.File("junit.xml");
  std::ostringstream out, err;
  ASSERT_EQ(RunGate(a, out, err), 1) << out.str() << err.str();
  XmlNode root;
  std::string error;
  const std::string xml = ReadAll(a.junit);
  ASSERT_TRUE(XmlReader(xml).Parse(&root, &error)) << error << "\n" << xml;
  EXPECT_EQ(root.name, "testsuites");
  ASSERT_EQ(root.children.size(), 1u);
  const XmlNode& suite = root.children[0];
  EXPECT_EQ(suite.name, "testsuite");
  EXPECT_EQ(suite.attrs.at("name"), "cdkf-gate");
  // 3 requirements + 14 baseline checks (5 of them reported only: ids frag tp fp fn).
  int cases = 0, failures = 0, skipped = 0;
  std::vector<std::string> failed;
  for (const XmlNode& c : suite.children) {
    if (c.name != "testcase") continue;
    ++cases;
    for (const XmlNode& f : c.children) {
      if (f.name == "failure") {
        ++failures;
        failed.push_back(c.attrs.at("name"));
        EXPECT_FALSE(f.attrs.at("message").empty());
      }
      if (f.name == "skipped") ++skipped;
    }
  }
  EXPECT_EQ(cases, 22);  // 3 requirements, a baseline check per metric (19)
  EXPECT_EQ(failures, 2);
  EXPECT_EQ(skipped, 5);
  EXPECT_EQ(suite.attrs.at("tests"), std::to_string(cases));
  EXPECT_EQ(suite.attrs.at("failures"), std::to_string(failures));
  EXPECT_EQ(suite.attrs.at("skipped"), std::to_string(skipped));
  EXPECT_EQ(root.attrs.at("tests"), std::to_string(cases));
  EXPECT_EQ(failed, (std::vector<std::string>{"baseline mota", "ids<0"}));
  EXPECT_NE(xml.find("name=\"ids&lt;0\""), std::string::npos) << "escaped: " << xml;
}

TEST_F(GateTest, JsonReportHasEveryMetricAndEveryCheck) {
  GateArgs a = Args();
  a.require = {"samota>=0", "fn<0"};
  a.baseline = tmp_->File("eval.json");
  a.max_increase = "5%";
  a.json = dir_.File("report.json");
  std::ostringstream out, err;
  ASSERT_EQ(RunGate(a, out, err), 1) << out.str() << err.str();
  const json r = json::parse(ReadAll(a.json));
  EXPECT_FALSE(r["pass"].get<bool>());
  EXPECT_EQ(r["protocol"], "ab3dmot");
  for (const char* k : {"samota", "amota", "amotp", "mota", "motp", "mt", "ml", "ids", "frag", "tp",
                        "fp", "fn", "recall", "precision"}) {
    ASSERT_TRUE(r["metrics"].contains(k)) << k;
    EXPECT_EQ(r["metrics"][k], (*eval_)["metrics"][k]) << k;
  }
  ASSERT_EQ(r["checks"].size(), 21u);  // 2 requirements, a baseline check per metric
  int failed = 0, info = 0;
  for (const json& c : r["checks"]) {
    for (const char* k : {"name", "kind", "metric", "value", "outcome", "message"})
      EXPECT_TRUE(c.contains(k)) << k << " in " << c.dump();
    failed += c["outcome"] == "fail";
    info += c["outcome"] == "info";
    if (c["kind"] == "baseline" && c["outcome"] != "info") {
      EXPECT_EQ(c["delta"], 0) << c.dump();
    }
  }
  EXPECT_EQ(failed, 1);
  EXPECT_EQ(info, 1) << "only tp is reported only when --max-increase is given";
  EXPECT_EQ(r["counts"]["failed"], 1);
  EXPECT_EQ(r["counts"]["checks"], 21);
  EXPECT_EQ(r["baseline"]["max_increase"], "5%");
  EXPECT_EQ(r["checks"][0]["metric"], "samota") << "grouped in metric order";
}

TEST_F(GateTest, SameInputsGiveTheSameReports) {
  GateArgs a = Args();
  a.require = {"samota>=0"};
  a.baseline = tmp_->File("eval.json");
  a.json = dir_.File("a.json");
  a.junit = dir_.File("a.xml");
  std::ostringstream o1, e1, o2, e2;
  ASSERT_EQ(RunGate(a, o1, e1), 0);
  const std::string j1 = ReadAll(a.json), x1 = ReadAll(a.junit);
  ASSERT_EQ(RunGate(a, o2, e2), 0);
  EXPECT_EQ(o1.str(), o2.str());
  EXPECT_EQ(j1, ReadAll(a.json));
  EXPECT_EQ(x1, ReadAll(a.junit));
}

using testing::RunBinary;

TEST_F(GateTest, ExitCodesThroughTheBinary) {
  const std::string base = "gate --labels " + Sample() + "/label --seqmap " + Sample() +
                           "/seqmap.txt --results " + tmp_->File("results");
  std::string out;
  EXPECT_EQ(RunBinary(base + " --require 'samota>=0' --require 'ids>=0'", &out), 0) << out;
  EXPECT_NE(out.find("gate: PASS"), std::string::npos) << out;
  EXPECT_EQ(RunBinary(base + " --require 'samota>100'", &out), 1) << out;
  EXPECT_NE(out.find("gate: FAIL"), std::string::npos) << out;
  EXPECT_EQ(RunBinary(base + " --require 'samota=>1'", &out), 2) << out;
  EXPECT_EQ(RunBinary(base + " --baseline " + dir_.File("none.json"), &out), 2) << out;
  EXPECT_NE(out.find(dir_.File("none.json")), std::string::npos) << out;
}

using testing::ServerProcess;

TEST_F(GateTest, StoredRunOfARealServer) {
  const std::string partition = "cdkf-gate-" + std::to_string(::getpid());
  ServerProcess server(dir_.File("cdkf.sqlite"), partition);
  const ServiceArgs s = testing::SampleSubmission(partition, "gate-run", "cdkf", 40);
  std::ostringstream sout, serr;
  ASSERT_EQ(RunSubmit(s, sout, serr), 0) << serr.str();
  const json submitted = json::parse(sout.str());
  const int64_t run = submitted["run"]["id"].get<int64_t>();
  const json stored = submitted["evaluation"]["overall"]["3d"];

  GateArgs a;
  a.run_id = run;
  a.service.partition = partition;
  a.service.timeout_ms = 8000;
  a.protocol = "3d";
  a.require = {"samota>=" + Num(stored["samota"].get<double>()),
               "fp<=" + std::to_string(stored["fp"].get<int>())};
  a.json = dir_.File("run.json");
  std::ostringstream out, err;
  EXPECT_EQ(RunGate(a, out, err), 0) << out.str() << err.str();
  EXPECT_NE(out.str().find("run " + std::to_string(run) + " 'gate-run'"), std::string::npos)
      << out.str();
  const json r = json::parse(ReadAll(a.json));
  EXPECT_EQ(r["metrics"]["samota"], stored["samota"]);
  EXPECT_EQ(r["run"]["name"], "gate-run");
  a.require = {"samota>" + Num(stored["samota"].get<double>())};
  std::ostringstream out2, err2;
  EXPECT_EQ(RunGate(a, out2, err2), 1) << out2.str() << err2.str();
  // The stored run gated against itself as a baseline (cdkf summary --json layout).
  ServiceArgs q;
  q.partition = partition;
  q.json = true;
  q.run_id = run;
  std::ostringstream qout, qerr;
  ASSERT_EQ(RunSummary(q, qout, qerr), 0) << qerr.str();
  a.require.clear();
  a.baseline = dir_.File("summary.json");
  std::ofstream(a.baseline) << qout.str();
  a.max_drop = 0;
  a.max_increase = "0";
  std::ostringstream out3, err3;
  EXPECT_EQ(RunGate(a, out3, err3), 0) << out3.str() << err3.str();
  // A run still in progress has nothing to gate: exit 4 saying so.
  {
    transport::DdsConfig c;
    c.partition = partition;
    auto session = Session::Create(c, std::chrono::milliseconds(8000), 2);
    ASSERT_TRUE(session.ok()) << session.status().ToString();
    transport::Request begin;
    begin.kind = static_cast<int32_t>(transport::RequestKind::kBeginRun);
    begin.body = R"({"name": "unfinished", "preset": "cdkf"})";
    Result<transport::Reply> reply = (*session)->Call(begin);
    ASSERT_TRUE(reply.ok()) << reply.status().message();
    GateArgs u = a;
    u.run_id = reply->run_id;
    std::ostringstream uout, uerr;
    EXPECT_EQ(RunGate(u, uout, uerr), 4) << uout.str();
    EXPECT_NE(uerr.str().find("is running, not complete"), std::string::npos) << uerr.str();
  }
  // A run the server does not have: the server's error, exit 4.
  a.run_id = run + 100;
  std::ostringstream out4, err4;
  EXPECT_EQ(RunGate(a, out4, err4), 4) << out4.str() << err4.str();
  // No server on the partition: exit 3.
  a.service.partition = partition + "-nobody";
  a.service.timeout_ms = 300;
  std::ostringstream out5, err5;
  EXPECT_EQ(RunGate(a, out5, err5), 3) << out5.str() << err5.str();
  // Result-file options do not mix with --run.
  a.results = tmp_->File("results");
  std::ostringstream out6, err6;
  EXPECT_EQ(RunGate(a, out6, err6), 2) << err6.str();
}

}  // namespace
}  // namespace cdkf::client
