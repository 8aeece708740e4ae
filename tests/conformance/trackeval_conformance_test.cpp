// Conformance with TrackEval's HOTA, CLEAR, Identity and Count metrics on the fixture in
// shared/reference/hota-v2v4real-train-subset: both AB3DMOT runs of the sibling fixture
// (v2v4real-train-subset/tracker/{aggregated,ego}), every value of every sequence and of
// COMBINED, the per-alpha arrays, and the CLEAR / Identity block at threshold 0.25, to 1e-12
// relative. Also the fixture's similarity statistics (the 3D IoU of every GT-tracker pair).
//
// Needs CDKF_DATA (shared/data) and CDKF_REFERENCE (shared/reference); skips without them.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cdkf/dataset/kitti_io.h"
#include "cdkf/eval/trackeval.h"
#include "test_env.h"

namespace cdkf {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kRelTol = 1e-12;

struct Paths {
  std::string train;    // data/v2v4real/train
  std::string tracker;  // reference/v2v4real-train-subset/tracker
  std::string fixture;  // reference/hota-v2v4real-train-subset
};

bool FindPaths(Paths* p) {
  const std::string data = testing::EnvFolder("CDKF_DATA");
  const std::string ref = testing::EnvFolder("CDKF_REFERENCE");
  if (data.empty() || ref.empty()) return false;
  p->train = (fs::path(data) / "v2v4real" / "train").string();
  p->tracker = (fs::path(ref) / "v2v4real-train-subset" / "tracker").string();
  p->fixture = (fs::path(ref) / "hota-v2v4real-train-subset").string();
  return fs::is_directory(p->train) && fs::is_directory(p->tracker) && fs::is_directory(p->fixture);
}

#define REQUIRE_FIXTURE(paths)                                                              \
  Paths paths;                                                                              \
  if (!FindPaths(&paths)) {                                                                 \
    GTEST_SKIP() << "set CDKF_DATA=<shared>/data and CDKF_REFERENCE=<shared>/reference to " \
                    "run the TrackEval (HOTA) conformance tests";                           \
  }

json ReadJson(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  return json::parse(in);
}

std::vector<eval::SequenceData> LoadRun(const Paths& p, const std::string& run) {
  auto seqmap = dataset::ReadSeqmap(p.fixture + "/seqmap.txt");
  EXPECT_TRUE(seqmap.ok()) << seqmap.status().ToString();
  std::vector<eval::SequenceData> seqs;
  if (!seqmap.ok()) return seqs;
  for (const auto& e : *seqmap) {
    eval::SequenceData s;
    s.name = e.name;
    s.num_frames = e.num_frames();
    auto gt = dataset::ReadTrackingFile(p.train + "/label/" + e.name + ".txt",
                                        dataset::TrackingFileKind::kLabels);
    EXPECT_TRUE(gt.ok()) << gt.status().ToString();
    if (gt.ok()) s.ground_truth = *gt;
    auto res = dataset::ReadTrackingFile(p.tracker + "/" + run + "/" + e.name + ".txt",
                                         dataset::TrackingFileKind::kResults);
    EXPECT_TRUE(res.ok()) << res.status().ToString();
    if (res.ok()) s.results = *res;
    seqs.push_back(std::move(s));
  }
  return seqs;
}

// Compares values and keeps the largest relative error seen.
class Checker {
 public:
  void Value(const std::string& where, double ours, const json& ref) {
    ASSERT_TRUE(ref.is_number()) << where;
    const double r = ref.get<double>();
    ++count_;
    if (r == 0) {
      EXPECT_EQ(ours, 0.0) << where;
      return;
    }
    const double rel = std::abs(ours - r) / std::abs(r);
    if (rel > max_rel_) {
      max_rel_ = rel;
      worst_ = where;
    }
    EXPECT_LE(rel, kRelTol) << where << ": ours " << ours << ", TrackEval " << r;
  }
  void Count(const std::string& where, int64_t ours, const json& ref) {
    ASSERT_TRUE(ref.is_number_integer()) << where;
    ++count_;
    EXPECT_EQ(ours, ref.get<int64_t>()) << where;
  }
  void Array(const std::string& where, const eval::PerAlpha& ours, const json& ref) {
    ASSERT_TRUE(ref.is_array() && ref.size() == eval::kNumAlphas) << where;
    for (int a = 0; a < eval::kNumAlphas; ++a)
      Value(where + "[" + std::to_string(a) + "]", ours[a], ref[a]);
  }
  double max_rel() const { return max_rel_; }
  const std::string& worst() const { return worst_; }
  int count() const { return count_; }

 private:
  double max_rel_ = 0;
  std::string worst_;
  int count_ = 0;
};

void CheckHota(Checker* c, const std::string& w, const eval::HotaMetrics& m, const json& ref) {
  const std::vector<std::pair<const char*, const eval::PerAlpha*>> fields = {
      {"HOTA", &m.hota},    {"DetA", &m.det_a},   {"AssA", &m.ass_a},   {"DetRe", &m.det_re},
      {"DetPr", &m.det_pr}, {"AssRe", &m.ass_re}, {"AssPr", &m.ass_pr}, {"LocA", &m.loc_a},
      {"OWTA", &m.owta},    {"HOTA_TP", &m.tp},   {"HOTA_FN", &m.fn},   {"HOTA_FP", &m.fp}};
  for (const auto& [name, values] : fields) {
    c->Value(w + ".HOTA." + name, eval::AlphaMean(*values), ref.at(name));
    c->Array(w + ".HOTA.per_alpha." + name, *values, ref.at("per_alpha").at(name));
  }
  c->Value(w + ".HOTA(0)", m.hota0, ref.at("HOTA(0)"));
  c->Value(w + ".LocA(0)", m.loc_a0, ref.at("LocA(0)"));
  c->Value(w + ".HOTALocA(0)", m.hota_loc_a0, ref.at("HOTALocA(0)"));
}

void CheckClear(Checker* c, const std::string& w, const eval::ClearMetrics& m, const json& ref) {
  const std::vector<std::pair<const char*, double>> floats = {{"MOTA", m.mota},
                                                              {"MOTP", m.motp},
                                                              {"MODA", m.moda},
                                                              {"CLR_Re", m.recall},
                                                              {"CLR_Pr", m.precision},
                                                              {"MTR", m.mtr},
                                                              {"PTR", m.ptr},
                                                              {"MLR", m.mlr},
                                                              {"sMOTA", m.smota},
                                                              {"CLR_F1", m.f1},
                                                              {"FP_per_frame", m.fp_per_frame},
                                                              {"MOTAL", m.motal},
                                                              {"MOTP_sum", m.motp_sum}};
  for (const auto& [name, v] : floats) c->Value(w + ".CLEAR." + name, v, ref.at(name));
  const std::vector<std::pair<const char*, int64_t>> counts = {
      {"CLR_TP", m.tp}, {"CLR_FN", m.fn}, {"CLR_FP", m.fp}, {"IDSW", m.idsw},        {"MT", m.mt},
      {"PT", m.pt},     {"ML", m.ml},     {"Frag", m.frag}, {"CLR_Frames", m.frames}};
  for (const auto& [name, v] : counts) c->Count(w + ".CLEAR." + name, v, ref.at(name));
}

void CheckIdentity(Checker* c, const std::string& w, const eval::IdentityMetrics& m,
                   const json& ref) {
  c->Value(w + ".Identity.IDF1", m.idf1, ref.at("IDF1"));
  c->Value(w + ".Identity.IDR", m.idr, ref.at("IDR"));
  c->Value(w + ".Identity.IDP", m.idp, ref.at("IDP"));
  c->Count(w + ".Identity.IDTP", m.idtp, ref.at("IDTP"));
  c->Count(w + ".Identity.IDFN", m.idfn, ref.at("IDFN"));
  c->Count(w + ".Identity.IDFP", m.idfp, ref.at("IDFP"));
}

void CheckRun(const std::string& run) {
  REQUIRE_FIXTURE(paths);
  const json ref = ReadJson(paths.fixture + "/metrics_" + run + ".json");
  const std::vector<eval::SequenceData> seqs = LoadRun(paths, run);
  ASSERT_EQ(seqs.size(), 7u);

  Checker c;
  // The alpha grid, bit for bit.
  const eval::PerAlpha alphas = eval::HotaAlphas();
  ASSERT_EQ(ref.at("alpha").size(), static_cast<size_t>(eval::kNumAlphas));
  for (int a = 0; a < eval::kNumAlphas; ++a) EXPECT_EQ(alphas[a], ref["alpha"][a].get<double>());

  // The similarities: the statistics the fixture records per sequence.
  for (const auto& s : seqs) {
    auto data = eval::BuildSimilarity(s, "car");
    ASSERT_TRUE(data.ok()) << data.status().ToString();
    const json& in = ref.at("inputs").at("sequences").at(s.name);
    int64_t pairs = 0, gt0 = 0, ge25 = 0, ge50 = 0;
    double max = 0, sum = 0;
    for (const auto& t : data->timesteps) {
      pairs += static_cast<int64_t>(t.gt_ids.size() * t.tracker_ids.size());
      for (const auto& e : t.similarities) {
        ++gt0;
        ge25 += e.similarity >= 0.25;
        ge50 += e.similarity >= 0.5;
        max = std::max(max, e.similarity);
        sum += e.similarity;
      }
    }
    const std::string w = run + "." + s.name + ".inputs";
    c.Count(w + ".num_timesteps", static_cast<int64_t>(data->timesteps.size()),
            in.at("num_timesteps"));
    c.Count(w + ".num_gt_dets", data->num_gt_dets, in.at("num_gt_dets"));
    c.Count(w + ".num_tracker_dets", data->num_tracker_dets, in.at("num_tracker_dets"));
    c.Count(w + ".num_gt_ids", data->num_gt_ids, in.at("num_gt_ids"));
    c.Count(w + ".num_tracker_ids", data->num_tracker_ids, in.at("num_tracker_ids"));
    c.Count(w + ".similarity_pairs", pairs, in.at("similarity_pairs"));
    c.Count(w + ".similarity_pairs_gt0", gt0, in.at("similarity_pairs_gt0"));
    c.Count(w + ".similarity_pairs_ge_0.25", ge25, in.at("similarity_pairs_ge_0.25"));
    c.Count(w + ".similarity_pairs_ge_0.5", ge50, in.at("similarity_pairs_ge_0.5"));
    c.Value(w + ".similarity_max", max, in.at("similarity_max"));
    c.Value(w + ".similarity_sum", sum, in.at("similarity_sum"));
  }

  for (double threshold : {0.5, 0.25}) {
    eval::TrackEvalOptions options;
    options.clear_threshold = options.identity_threshold = threshold;
    auto split = eval::EvaluateTrackEval(seqs, options);
    ASSERT_TRUE(split.ok()) << split.status().ToString();
    const json& sequences = threshold == 0.5
                                ? ref.at("sequences")
                                : ref.at("CLEAR_Identity_threshold_0.25").at("sequences");
    ASSERT_EQ(sequences.size(), seqs.size() + 1);
    for (size_t i = 0; i <= seqs.size(); ++i) {
      const bool combined = i == seqs.size();
      const std::string name = combined ? "COMBINED" : seqs[i].name;
      const eval::TrackEvalSummary& r = combined ? split->overall : split->per_sequence[i];
      const json& s = sequences.at(name);
      const std::string w = run + "@" + std::to_string(threshold).substr(0, 4) + "." + name;
      CheckClear(&c, w, r.clear, s.at("CLEAR"));
      CheckIdentity(&c, w, r.identity, s.at("Identity"));
      if (threshold != 0.5) continue;
      CheckHota(&c, w, r.hota, s.at("HOTA"));
      const json& count = s.at("Count");
      int64_t dets = 0, gt_dets = 0, ids = 0, gt_ids = 0;
      for (size_t k = 0; k < seqs.size(); ++k) {
        if (!combined && k != i) continue;
        auto data = eval::BuildSimilarity(seqs[k], "car");
        ASSERT_TRUE(data.ok());
        dets += data->num_tracker_dets;
        gt_dets += data->num_gt_dets;
        ids += data->num_tracker_ids;
        gt_ids += data->num_gt_ids;
      }
      c.Count(w + ".Count.Dets", dets, count.at("Dets"));
      c.Count(w + ".Count.GT_Dets", gt_dets, count.at("GT_Dets"));
      c.Count(w + ".Count.IDs", ids, count.at("IDs"));
      c.Count(w + ".Count.GT_IDs", gt_ids, count.at("GT_IDs"));
    }
  }
  std::printf("[ TrackEval ] run %s: %d values, max relative error %.3g (%s)\n", run.c_str(),
              c.count(), c.max_rel(), c.worst().c_str());
}

TEST(TrackEvalConformanceTest, AggregatedRunMatchesEveryValue) { CheckRun("aggregated"); }

TEST(TrackEvalConformanceTest, EgoRunMatchesEveryValue) { CheckRun("ego"); }

// ---- the fixture's sanity checks (sanity_checks.json) ---------------------------------------

// The relative difference of `ours` from the fixture's value `ref`.
void ExpectNear(const std::string& where, double ours, const json& ref) {
  const double r = ref.get<double>();
  EXPECT_LE(std::abs(ours - r), kRelTol * std::max(std::abs(r), 1e-300))
      << where << ": ours " << ours << ", fixture " << r;
}

eval::TrackEvalSummary EvaluateOne(const eval::SequenceData& s) {
  auto split = eval::EvaluateTrackEval({s}, eval::TrackEvalOptions());
  EXPECT_TRUE(split.ok()) << split.status().ToString();
  return split.ok() ? split->overall : eval::TrackEvalSummary();
}

// Sequence 0000 of the labels with the result `ids` changed by `change(frame, id)`.
eval::SequenceData RelabelledGt(const Paths& p, int (*change)(int frame, int id, int nth)) {
  eval::SequenceData s = LoadRun(p, "ego").front();
  s.results = s.ground_truth;
  std::map<int, int> nth;  // boxes of each id seen so far
  for (auto& o : s.results) o.track_id = change(o.frame, o.track_id, nth[o.track_id]++);
  return s;
}

TEST(TrackEvalConformanceTest, GroundTruthAgainstItselfIsOneEverywhere) {
  REQUIRE_FIXTURE(paths);
  const json ref = ReadJson(paths.fixture + "/sanity_checks.json").at("gt_vs_gt");
  std::vector<eval::SequenceData> seqs = LoadRun(paths, "ego");
  for (auto& s : seqs) s.results = s.ground_truth;
  auto split = eval::EvaluateTrackEval(seqs, eval::TrackEvalOptions());
  ASSERT_TRUE(split.ok()) << split.status().ToString();
  std::vector<eval::TrackEvalSummary> all = split->per_sequence;
  all.push_back(split->overall);
  for (const auto& r : all)
    for (int a = 0; a < eval::kNumAlphas; ++a) {
      EXPECT_EQ(r.hota.hota[a], 1.0) << a;
      EXPECT_EQ(r.hota.det_a[a], 1.0) << a;
      EXPECT_EQ(r.hota.ass_a[a], 1.0) << a;
      EXPECT_EQ(r.hota.loc_a[a], 1.0) << a;
    }
  const json& c = ref.at("combined");
  const eval::TrackEvalSummary& o = split->overall;
  EXPECT_EQ(o.clear.mota, c.at("MOTA").get<double>());
  EXPECT_EQ(o.clear.motp, c.at("MOTP").get<double>());
  EXPECT_EQ(o.clear.idsw, c.at("IDSW").get<int64_t>());
  EXPECT_EQ(o.clear.frag, c.at("Frag").get<int64_t>());
  EXPECT_EQ(o.clear.tp, c.at("CLR_TP").get<int64_t>());
  EXPECT_EQ(o.clear.fp, c.at("CLR_FP").get<int64_t>());
  EXPECT_EQ(o.clear.fn, c.at("CLR_FN").get<int64_t>());
  EXPECT_EQ(o.identity.idf1, c.at("IDF1").get<double>());
  EXPECT_EQ(o.identity.idtp, c.at("IDTP").get<int64_t>());
  for (size_t i = 0; i < seqs.size(); ++i)
    EXPECT_EQ(split->per_sequence[i].clear.frag,
              ref.at("per_seq_Frag").at(seqs[i].name).get<int64_t>())
        << seqs[i].name;
}

void ExpectClosedForm(const json& expected, const eval::TrackEvalSummary& r) {
  for (int a = 0; a < eval::kNumAlphas; ++a) {
    ExpectNear("AssA[" + std::to_string(a) + "]", r.hota.ass_a[a], expected.at("AssA"));
    EXPECT_EQ(r.hota.det_a[a], 1.0);
    EXPECT_EQ(r.hota.loc_a[a], 1.0);
  }
  ExpectNear("HOTA", eval::AlphaMean(r.hota.hota), expected.at("HOTA"));
  EXPECT_EQ(r.clear.idsw, expected.at("IDSW").get<int64_t>());
  EXPECT_EQ(r.clear.frag, expected.at("Frag").get<int64_t>());
  ExpectNear("MOTA", r.clear.mota, expected.at("MOTA"));
  ExpectNear("IDF1", r.identity.idf1, expected.at("IDF1"));
}

TEST(TrackEvalConformanceTest, GroundTruthWithOneIdSplitGivesTheClosedForms) {
  REQUIRE_FIXTURE(paths);
  const json ref = ReadJson(paths.fixture + "/sanity_checks.json").at("gt_split");
  ASSERT_EQ(ref.at("gt_id").get<int>(), 1);
  ASSERT_EQ(ref.at("k").get<int>(), 73);
  const eval::SequenceData s =
      RelabelledGt(paths, [](int, int id, int nth) { return id == 1 && nth >= 73 ? 1000000 : id; });
  ExpectClosedForm(ref.at("expected"), EvaluateOne(s));
}

TEST(TrackEvalConformanceTest, GroundTruthWithTwoIdsSwappedGivesTheClosedForms) {
  REQUIRE_FIXTURE(paths);
  const json ref = ReadJson(paths.fixture + "/sanity_checks.json").at("gt_swap");
  ASSERT_EQ(ref.at("swap_from_timestep").get<int>(), 74);
  const eval::SequenceData s = RelabelledGt(paths, [](int frame, int id, int) {
    if (frame < 74 || (id != 1 && id != 2)) return id;
    return 3 - id;
  });
  ExpectClosedForm(ref.at("expected"), EvaluateOne(s));
}

TEST(TrackEvalConformanceTest, SwappingTwoTrackerIdsLowersAssociationOnly) {
  REQUIRE_FIXTURE(paths);
  const json ref = ReadJson(paths.fixture + "/sanity_checks.json").at("tracker_swap");
  ASSERT_EQ(ref.at("swap_from_timestep").get<int>(), 79);
  eval::SequenceData s = LoadRun(paths, "aggregated").front();
  ASSERT_EQ(s.name, "0000");
  const eval::TrackEvalSummary before = EvaluateOne(s);
  for (auto& o : s.results)
    if (o.frame >= 79 && (o.track_id == 1 || o.track_id == 54))
      o.track_id = o.track_id == 1 ? 54 : 1;
  const eval::TrackEvalSummary after = EvaluateOne(s);
  for (const auto& [r, j] :
       {std::pair{&before, ref.at("baseline")}, std::pair{&after, ref.at("swapped")}}) {
    ExpectNear("HOTA", eval::AlphaMean(r->hota.hota), j.at("HOTA"));
    ExpectNear("AssA", eval::AlphaMean(r->hota.ass_a), j.at("AssA"));
    ExpectNear("IDF1", r->identity.idf1, j.at("IDF1"));
    EXPECT_EQ(r->clear.idsw, j.at("IDSW").get<int64_t>());
    EXPECT_EQ(r->identity.idtp, j.at("IDTP").get<int64_t>());
  }
  int lower = 0;
  for (int a = 0; a < eval::kNumAlphas; ++a) {
    EXPECT_EQ(after.hota.det_a[a], before.hota.det_a[a]) << a;
    EXPECT_EQ(after.hota.loc_a[a], before.hota.loc_a[a]) << a;
    EXPECT_LE(after.hota.ass_a[a], before.hota.ass_a[a]) << a;
    lower += after.hota.ass_a[a] < before.hota.ass_a[a];
  }
  EXPECT_EQ(lower, ref.at("AssA_alphas_lower").get<int>());
  EXPECT_LT(after.identity.idf1, before.identity.idf1);
  EXPECT_EQ(after.clear.tp, before.clear.tp);
  EXPECT_EQ(after.clear.fp, before.clear.fp);
  EXPECT_EQ(after.clear.motp, before.clear.motp);
}

}  // namespace
}  // namespace cdkf
