// Conformance with the original AB3DMOT code (DMSTrack's fork), on the fixture in
// shared/reference/v2v4real-train-subset: the tracker's result files line for line, and every
// metric and recall-sweep row of the evaluator to the printed precision.
//
// Needs CDKF_DATA (shared/data) and CDKF_REFERENCE (shared/reference); skips without them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cdkf/dataset/kitti_io.h"
#include "cdkf/dataset/text_fields.h"
#include "cdkf/eval/tracking_eval.h"
#include "cdkf/tracker/ab3dmot.h"
#include "test_env.h"

namespace cdkf {
namespace {

namespace fs = std::filesystem;

struct Paths {
  std::string train;    // data/v2v4real/train
  std::string fixture;  // reference/v2v4real-train-subset
};

bool FindPaths(Paths* p) {
  const std::string data = testing::EnvFolder("CDKF_DATA");
  const std::string ref = testing::EnvFolder("CDKF_REFERENCE");
  if (data.empty() || ref.empty()) return false;
  p->train = (fs::path(data) / "v2v4real" / "train").string();
  p->fixture = (fs::path(ref) / "v2v4real-train-subset").string();
  return fs::is_directory(p->train) && fs::is_directory(p->fixture);
}

#define REQUIRE_FIXTURE(paths)                                                              \
  Paths paths;                                                                              \
  if (!FindPaths(&paths)) {                                                                 \
    GTEST_SKIP() << "set CDKF_DATA=<shared>/data and CDKF_REFERENCE=<shared>/reference to " \
                    "run the AB3DMOT conformance tests";                                    \
  }

std::vector<std::string> Lines(const std::string& path) {
  auto lines = dataset::ReadLines(path);
  EXPECT_TRUE(lines.ok()) << lines.status().ToString();
  return lines.ok() ? *lines : std::vector<std::string>{};
}

// Runs the AB3DMOT preset over the fixture's sequences, like `cdkf track`, returning the result
// text per sequence.
std::map<std::string, std::string> RunTracker(const Paths& p,
                                              const std::vector<std::string>& agents) {
  auto seqmap = dataset::ReadSeqmap(p.fixture + "/seqmap.txt");
  EXPECT_TRUE(seqmap.ok());
  std::map<std::string, std::string> out;
  std::vector<std::string> dirs;
  for (const std::string& a : agents) dirs.push_back(p.train + "/detection/" + a);
  int next_id = 1;
  for (const auto& e : *seqmap) {
    auto frames = dataset::ReadAgentFrames(dirs, e);
    EXPECT_TRUE(frames.ok()) << frames.status().ToString();
    if (!frames.ok()) break;
    const auto outputs = tracker::TrackAggregated(tracker::Ab3dmotPreset(), *frames, &next_id);
    std::string text;
    for (size_t f = 0; f < outputs.size(); ++f)
      for (const auto& t : outputs[f]) text += dataset::FormatResultLine(e.first + int(f), t);
    out[e.name] = text;
  }
  return out;
}

void ExpectSameResults(const std::string& run, const std::map<std::string, std::string>& ours,
                       const std::string& fixture_dir) {
  for (const auto& [name, text] : ours) {
    std::vector<std::string> mine;
    std::istringstream in(text);
    for (std::string l; std::getline(in, l);) mine.push_back(l);
    const std::vector<std::string> ref = Lines(fixture_dir + "/" + name + ".txt");
    ASSERT_EQ(mine.size(), ref.size()) << run << " sequence " << name << ": line count";
    for (size_t i = 0; i < ref.size(); ++i) {
      const auto a = dataset::SplitFields(mine[i], ' ');
      const auto b = dataset::SplitFields(ref[i], ' ');
      ASSERT_EQ(a.size(), 18u);
      ASSERT_EQ(b.size(), 18u);
      const std::string where = run + " " + name + ".txt line " + std::to_string(i + 1) +
                                "\n  ours: " + mine[i] + "\n  ref:  " + ref[i];
      // frame, id, type exactly; the score (copied from the detection) exactly.
      for (int k : {0, 1, 2, 17}) ASSERT_EQ(a[k], b[k]) << where;
      for (int k = 3; k < 17; ++k) {
        ASSERT_NEAR(std::stod(std::string(a[k])), std::stod(std::string(b[k])), 1e-4) << where;
      }
    }
  }
}

TEST(Ab3dmotTrackerConformance, AggregatedRunMatchesOriginalLineForLine) {
  REQUIRE_FIXTURE(p);
  ExpectSameResults("aggregated", RunTracker(p, {"ego", "1"}), p.fixture + "/tracker/aggregated");
}

TEST(Ab3dmotTrackerConformance, EgoRunMatchesOriginalLineForLine) {
  REQUIRE_FIXTURE(p);
  ExpectSameResults("ego", RunTracker(p, {"ego"}), p.fixture + "/tracker/ego");
}

// ---- evaluator ----------------------------------------------------------------------------

std::vector<eval::SequenceData> LoadRun(const Paths& p, const std::string& run) {
  auto seqmap = dataset::ReadSeqmap(p.fixture + "/seqmap.txt");
  EXPECT_TRUE(seqmap.ok());
  std::vector<eval::SequenceData> seqs;
  for (const auto& e : *seqmap) {
    eval::SequenceData s;
    s.name = e.name;
    s.num_frames = e.num_frames();
    auto gt = dataset::ReadTrackingFile(p.train + "/label/" + e.name + ".txt",
                                        dataset::TrackingFileKind::kLabels);
    EXPECT_TRUE(gt.ok()) << gt.status().ToString();
    s.ground_truth = *gt;
    if (run == "gt") {
      s.results = *gt;  // run C: the labels with score 1
      for (auto& o : s.results) o.score = 1;
    } else {
      auto res = dataset::ReadTrackingFile(p.fixture + "/tracker/" + run + "/" + e.name + ".txt",
                                           dataset::TrackingFileKind::kResults);
      EXPECT_TRUE(res.ok()) << res.status().ToString();
      s.results = *res;
    }
    seqs.push_back(std::move(s));
  }
  return seqs;
}

std::string F4(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.4f", v);
  return buf;
}
std::string F6(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%f", v);
  return buf;
}

std::vector<std::map<std::string, std::string>> ReadCsv(const std::string& path) {
  const std::vector<std::string> lines = Lines(path);
  std::vector<std::map<std::string, std::string>> rows;
  if (lines.empty()) return rows;
  const auto header = dataset::SplitFields(lines[0], ',');
  for (size_t i = 1; i < lines.size(); ++i) {
    if (dataset::Trim(lines[i]).empty()) continue;
    const auto f = dataset::SplitFields(lines[i], ',');
    std::map<std::string, std::string> row;
    for (size_t k = 0; k < header.size() && k < f.size(); ++k)
      row[std::string(header[k])] = std::string(f[k]);
    rows.push_back(row);
  }
  return rows;
}

eval::EvalSummary Evaluate(const Paths& p, const std::string& run, const std::string& mode) {
  eval::EvalOptions opt;
  opt.protocol = mode == "shipped" ? eval::Protocol::kAb3dmot : eval::Protocol::k3d;
  auto s = eval::EvaluateTracking(LoadRun(p, run), opt);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return *s;
}

TEST(Ab3dmotEvalConformance, EveryMetricOfEveryRunMatchesPrintedValues) {
  REQUIRE_FIXTURE(p);
  const auto rows = ReadCsv(p.fixture + "/metrics.csv");
  ASSERT_EQ(rows.size(), 6u);
  for (const auto& row : rows) {
    const std::string run = row.at("run"), mode = row.at("mode");
    SCOPED_TRACE(run + "/" + mode);
    const eval::EvalSummary s = Evaluate(p, run, mode);
    const eval::PassMetrics& b = s.best;
    EXPECT_EQ(F4(s.samota), row.at("sAMOTA"));
    EXPECT_EQ(F4(s.amota), row.at("AMOTA"));
    EXPECT_EQ(F4(s.amotp), row.at("AMOTP"));
    EXPECT_EQ(F4(b.mota), row.at("MOTA"));
    EXPECT_EQ(F4(b.motp), row.at("MOTP"));
    EXPECT_EQ(F4(b.mt), row.at("MT"));
    EXPECT_EQ(F4(b.ml), row.at("ML"));
    EXPECT_EQ(std::to_string(b.ids), row.at("IDS"));
    EXPECT_EQ(std::to_string(b.frag), row.at("FRAG"));
    EXPECT_EQ(std::to_string(b.tp), row.at("TP"));
    EXPECT_EQ(std::to_string(b.fp), row.at("FP"));
    EXPECT_EQ(std::to_string(b.fn), row.at("FN"));
    EXPECT_EQ(F4(b.recall), row.at("recall"));
    EXPECT_EQ(F4(b.precision), row.at("precision"));
  }
}

TEST(Ab3dmotEvalConformance, UnroundedAveragesMatchTheOriginal) {
  REQUIRE_FIXTURE(p);
  // evaluate()'s return values, from the fixture README.
  const struct {
    const char* run;
    const char* mode;
    double samota, amota, amotp;
  } expected[] = {
      {"aggregated", "shipped", 0.9084032559765417, 0.44816138917262516, 0.6884486777794853},
      {"aggregated", "fpcount", 0.6502738933453952, 0.28107443820224726, 0.6884486777794853},
      {"ego", "shipped", 0.5872271178692225, 0.20242275280898875, 0.43934169961647607},
      {"ego", "fpcount", 0.5460529438291333, 0.17910495403472934, 0.43934169961647607},
  };
  for (const auto& e : expected) {
    SCOPED_TRACE(std::string(e.run) + "/" + e.mode);
    const eval::EvalSummary s = Evaluate(p, e.run, e.mode);
    EXPECT_NEAR(s.samota, e.samota, 1e-12);
    EXPECT_NEAR(s.amota, e.amota, 1e-12);
    EXPECT_NEAR(s.amotp, e.amotp, 1e-12);
  }
}

TEST(Ab3dmotEvalConformance, BestThresholdsAndPrintedCountsMatch) {
  REQUIRE_FIXTURE(p);
  const eval::EvalSummary agg = Evaluate(p, "aggregated", "shipped");
  EXPECT_EQ(F6(agg.best.threshold), "0.250039");
  EXPECT_EQ(F4(agg.best.pt), "0.1935");
  EXPECT_EQ(agg.best.n_tr, 13407);
  EXPECT_EQ(agg.best.n_itr, 5620);
  EXPECT_EQ(F6(Evaluate(p, "aggregated", "fpcount").best.threshold), "0.424959");
  const eval::EvalSummary ego = Evaluate(p, "ego", "shipped");
  EXPECT_EQ(F6(ego.best.threshold), "0.213724");
  EXPECT_EQ(ego.best.n_tr, 7155);
  EXPECT_EQ(ego.best.n_itr, 2264);
  EXPECT_EQ(ego.sweep.size(), 25u);
  const eval::EvalSummary ego3d = Evaluate(p, "ego", "fpcount");
  EXPECT_EQ(F6(ego3d.best.threshold), "0.361743");
  EXPECT_EQ(ego3d.best.n_tr, 4770);
  EXPECT_EQ(ego3d.best.n_itr, 0);
  const eval::EvalSummary gt = Evaluate(p, "gt", "shipped");
  EXPECT_EQ(F6(gt.best.threshold), "1.000000");
  EXPECT_EQ(gt.sweep.size(), 40u);
}

TEST(Ab3dmotEvalConformance, EveryRecallSweepRowMatches) {
  REQUIRE_FIXTURE(p);
  for (const std::string mode : {"shipped", "fpcount"}) {
    SCOPED_TRACE(mode);
    const auto rows = ReadCsv(p.fixture + "/recall_sweep_aggregated_" + mode + ".csv");
    ASSERT_EQ(rows.size(), 38u);
    const eval::EvalSummary s = Evaluate(p, "aggregated", mode);
    ASSERT_EQ(s.sweep.size(), rows.size());
    for (size_t i = 0; i < rows.size(); ++i) {
      const auto& r = rows[i];
      const eval::PassMetrics& m = s.sweep[i];
      SCOPED_TRACE("sweep row " + std::to_string(i + 1));
      EXPECT_EQ(F6(m.threshold), r.at("threshold"));
      EXPECT_EQ(F6(m.recall_point), r.at("recall"));
      EXPECT_EQ(F4(m.smota), r.at("sMOTA"));
      EXPECT_EQ(F4(m.mota), r.at("MOTA"));
      EXPECT_EQ(F4(m.motp), r.at("MOTP"));
      EXPECT_EQ(std::to_string(m.tp), r.at("TP"));
      EXPECT_EQ(std::to_string(m.fp), r.at("FP"));
      EXPECT_EQ(std::to_string(m.fn), r.at("FN"));
      EXPECT_EQ(std::to_string(m.ids), r.at("IDS"));
      EXPECT_EQ(F4(m.recall), r.at("recall_achieved"));
      EXPECT_EQ(F4(m.precision), r.at("precision"));
      EXPECT_EQ(F4(m.f1), r.at("F1"));
      EXPECT_EQ(F4(m.mt), r.at("MT"));
      EXPECT_EQ(F4(m.ml), r.at("ML"));
      EXPECT_EQ(std::to_string(m.frag), r.at("FRAG"));
      EXPECT_EQ(F4(m.far), r.at("FAR"));
    }
  }
}

// The fixture README's diagnostics of the two quirks, each switched off alone.
TEST(Ab3dmotEvalConformance, ClearingTheStickyFlagGivesTheReadmeDiagnostic) {
  REQUIRE_FIXTURE(p);
  eval::EvalOptions opt;
  opt.sticky_valid = false;
  auto s = eval::EvaluateTracking(LoadRun(p, "aggregated"), opt);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(F4(s->samota), "0.9338");
  EXPECT_EQ(F4(s->amota), "0.4702");
  ASSERT_EQ(s->sweep.size(), 38u);
  for (const auto& m : s->sweep) EXPECT_EQ(m.fp, 0) << "threshold " << m.threshold;
  EXPECT_EQ(F4(s->best.mota), "0.9330");
  EXPECT_EQ(s->best.ids, 69);
}

TEST(Ab3dmotEvalConformance, AveragingRawScoresGivesTheReadmeDiagnostic) {
  REQUIRE_FIXTURE(p);
  eval::EvalOptions opt;
  opt.reaverage_scores = false;
  auto shipped = eval::EvaluateTracking(LoadRun(p, "aggregated"), opt);
  ASSERT_TRUE(shipped.ok());
  EXPECT_EQ(F4(shipped->samota), "0.9317");
  EXPECT_EQ(F4(shipped->amota), "0.4570");
  opt.protocol = eval::Protocol::k3d;
  auto s3d = eval::EvaluateTracking(LoadRun(p, "aggregated"), opt);
  ASSERT_TRUE(s3d.ok());
  EXPECT_EQ(F4(s3d->samota), "0.6825");
  EXPECT_EQ(F4(s3d->amota), "0.2891");
  EXPECT_EQ(s3d->best.tp, 5293);
  EXPECT_EQ(s3d->best.fp, 1618);
}

// The first sweep row of the README's example: track 546 of sequence 0001 sets the threshold
// 0.777995 and, its re-averaged mean having drifted down by an ulp, is dropped there.
TEST(Ab3dmotEvalConformance, UlpDriftDropsTheTrackThatSetTheThreshold) {
  REQUIRE_FIXTURE(p);
  const eval::EvalSummary quirky = Evaluate(p, "aggregated", "shipped");
  ASSERT_FALSE(quirky.sweep.empty());
  EXPECT_EQ(F6(quirky.sweep[0].threshold), "0.777995");
  EXPECT_EQ(quirky.sweep[0].tp, 157);
  eval::EvalOptions opt;
  opt.reaverage_scores = false;
  auto raw = eval::EvaluateTracking(LoadRun(p, "aggregated"), opt);
  ASSERT_TRUE(raw.ok());
  EXPECT_EQ(raw->sweep[0].tp, 328);
}

}  // namespace
}  // namespace cdkf
