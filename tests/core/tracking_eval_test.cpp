// The AB3DMOT evaluator's counts on tiny hand-made sequences: each test builds one scene whose
// metrics can be counted by hand. Conformance with the original on real data is in
// tests/conformance.
#include "cdkf/eval/tracking_eval.h"

#include <gtest/gtest.h>

#include <atomic>
#include <functional>
#include <initializer_list>
#include <random>
#include <thread>

namespace cdkf::eval {
namespace {

TrackingObject Obj(int frame, int id, double x, double z = 0.0, std::string type = "car") {
  TrackingObject o;
  o.frame = frame;
  o.track_id = id;
  o.type = std::move(type);
  o.x1 = o.y1 = o.x2 = o.y2 = 0;  // V2V4Real style: no 2D boxes
  o.box = Box3D{x, -1.0, z, 4.0, 2.0, 1.5, 0.0};
  return o;
}

TrackingObject Res(int frame, int id, double x, double score, double z = 0.0) {
  TrackingObject o = Obj(frame, id, x, z);
  o.score = score;
  return o;
}

SequenceData Seq(int frames) {
  SequenceData s;
  s.name = "0000";
  s.num_frames = frames;
  return s;
}

EvalSummary Evaluate(const SequenceData& s, Protocol protocol = Protocol::k3d,
                     EvalOptions opt = EvalOptions()) {
  opt.protocol = protocol;
  Result<EvalSummary> r = EvaluateTracking({s}, opt);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r.ok() ? *r : EvalSummary{};
}

TEST(TrackingEvalTest, PerfectTrackingOfOneObject) {
  SequenceData s = Seq(5);
  for (int f = 0; f < 5; ++f) {
    s.ground_truth.push_back(Obj(f, 1, f));
    s.results.push_back(Res(f, 7, f, 0.9));
  }
  const EvalSummary e = Evaluate(s);
  EXPECT_EQ(e.best.tp, 5);
  EXPECT_EQ(e.best.fp, 0);
  EXPECT_EQ(e.best.fn, 0);
  EXPECT_EQ(e.best.ids, 0);
  EXPECT_EQ(e.best.frag, 0);
  EXPECT_EQ(e.best.mota, 1.0);
  EXPECT_EQ(e.best.motp, 1.0);
  EXPECT_EQ(e.best.mt, 1.0);
  EXPECT_EQ(e.best.ml, 0.0);
  // 5 TPs reach recall points 1/40 .. 4/40 only (one point per TP after the dropped 0 point):
  // each row has sMOTA 1 and MOTA 1, and the averages divide by 40.
  ASSERT_EQ(e.sweep.size(), 4u);
  for (const auto& m : e.sweep) {
    EXPECT_EQ(m.smota, 1.0);
    EXPECT_EQ(m.threshold, 0.9);
  }
  EXPECT_DOUBLE_EQ(e.samota, 4.0 / 40.0);
  EXPECT_DOUBLE_EQ(e.amota, 4.0 / 40.0);
}

TEST(TrackingEvalTest, IdSwitchWhileTrackedCountsOneSwitchAndOneFragment) {
  SequenceData s = Seq(6);
  for (int f = 0; f < 6; ++f) {
    s.ground_truth.push_back(Obj(f, 1, f));
    s.results.push_back(Res(f, f < 3 ? 10 : 11, f, 0.8));
  }
  const EvalSummary e = Evaluate(s);
  EXPECT_EQ(e.best.ids, 1);
  EXPECT_EQ(e.best.frag, 1);
  EXPECT_EQ(e.best.tp, 6);
  EXPECT_DOUBLE_EQ(e.best.mota, 1.0 - 1.0 / 6.0);
}

TEST(TrackingEvalTest, GapWithSameIdIsAFragmentNotASwitch) {
  SequenceData s = Seq(6);
  for (int f = 0; f < 6; ++f) {
    s.ground_truth.push_back(Obj(f, 1, f));
    if (f != 2) s.results.push_back(Res(f, 10, f, 0.8));
  }
  const EvalSummary e = Evaluate(s);
  EXPECT_EQ(e.best.ids, 0);
  EXPECT_EQ(e.best.frag, 1);
  EXPECT_EQ(e.best.tp, 5);
  EXPECT_EQ(e.best.fn, 1);
}

TEST(TrackingEvalTest, SwitchAfterAGapIsNotCountedAsIdSwitch) {
  // AB3DMOT counts an ID switch only when the previous frame of the gt track was matched too.
  SequenceData s = Seq(6);
  for (int f = 0; f < 6; ++f) {
    s.ground_truth.push_back(Obj(f, 1, f));
    if (f != 2) s.results.push_back(Res(f, f < 2 ? 10 : 11, f, 0.8));
  }
  const EvalSummary e = Evaluate(s);
  EXPECT_EQ(e.best.ids, 0);
  EXPECT_EQ(e.best.frag, 1);
}

TEST(TrackingEvalTest, FalsePositiveAndFalseNegative) {
  SequenceData s = Seq(1);
  s.ground_truth.push_back(Obj(0, 1, 0));
  s.ground_truth.push_back(Obj(0, 2, 0, 10));    // missed
  s.results.push_back(Res(0, 5, 0.3, 0.9));      // matches gt 1
  s.results.push_back(Res(0, 6, 50, 0.9, -10));  // nowhere near any gt
  const EvalSummary e3d = Evaluate(s, Protocol::k3d);
  EXPECT_EQ(e3d.best.tp, 1);
  EXPECT_EQ(e3d.best.fp, 1);
  EXPECT_EQ(e3d.best.fn, 1);
  // Shipped protocol: the unmatched box's 2D height is 0 <= 25 px, so it is ignored.
  const EvalSummary shipped = Evaluate(s, Protocol::kAb3dmot);
  EXPECT_EQ(shipped.best.fp, 0);
  EXPECT_EQ(shipped.best.n_itr, 1);
  // With a tall 2D box the shipped protocol counts it too.
  s.results[1].y1 = 100;
  s.results[1].y2 = 200;
  EXPECT_EQ(Evaluate(s, Protocol::kAb3dmot).best.fp, 1);
}

TEST(TrackingEvalTest, IouThresholdGatesMatchesInclusively) {
  // Same-size boxes shifted by 1 m along their length overlap 3/5 in volume.
  SequenceData s = Seq(1);
  s.ground_truth.push_back(Obj(0, 1, 0));
  s.results.push_back(Res(0, 5, 1.0, 0.9));
  EvalOptions opt;
  opt.min_iou = 0.59;
  EXPECT_EQ(Evaluate(s, Protocol::k3d, opt).best.tp, 1);
  opt.min_iou = 0.61;
  EXPECT_EQ(Evaluate(s, Protocol::k3d, opt).best.tp, 0);
  // Identical boxes have IoU exactly 1, so a threshold of 1 still matches (cost 0 <= 1 - 1).
  s.results[0].box = s.ground_truth[0].box;
  opt.min_iou = 1.0;
  EXPECT_EQ(Evaluate(s, Protocol::k3d, opt).best.tp, 1);
}

TEST(TrackingEvalTest, IgnoredGroundTruthIsNeitherTpNorFn) {
  SequenceData s = Seq(1);
  TrackingObject occluded = Obj(0, 1, 0);
  occluded.occlusion = 3;
  TrackingObject truncated = Obj(0, 2, 0, 10);
  truncated.truncation = 1;
  TrackingObject van = Obj(0, 3, 0, 20, "van");
  s.ground_truth = {occluded, truncated, van, Obj(0, 4, 0, 30)};
  s.results.push_back(Res(0, 9, 0, 0.9));      // matches the occluded one
  s.results.push_back(Res(0, 8, 0, 0.9, 30));  // matches gt 4
  const EvalSummary e = Evaluate(s);
  EXPECT_EQ(e.best.fn, 0);
  EXPECT_EQ(e.best.fp, 0);
  EXPECT_EQ(e.best.itp, 1);
  EXPECT_EQ(e.best.ifn, 2);
  EXPECT_EQ(e.best.n_gt, 1);
  EXPECT_EQ(e.best.mota, 1.0);
}

TEST(TrackingEvalTest, NeighbourClassTrackerBoxIsIgnored) {
  SequenceData s = Seq(1);
  s.ground_truth.push_back(Obj(0, 1, 0));
  s.results.push_back(Res(0, 5, 0, 0.9));
  TrackingObject van = Res(0, 6, 40, 0.9);
  van.type = "van";
  s.results.push_back(van);
  EXPECT_EQ(Evaluate(s, Protocol::k3d).best.fp, 0);
  EXPECT_EQ(Evaluate(s, Protocol::k3d).best.n_itr, 1);
}

TEST(TrackingEvalTest, DontCareRegionIgnoresTrackerBoxOnlyInShippedProtocol) {
  SequenceData s = Seq(1);
  s.ground_truth.push_back(Obj(0, 1, 0));
  TrackingObject dc = Obj(0, -1, 0, 0, "dontcare");
  dc.x1 = 0;
  dc.y1 = 0;
  dc.x2 = 200;
  dc.y2 = 200;
  s.ground_truth.push_back(dc);
  TrackingObject fp = Res(0, 6, 40, 0.9);
  fp.x1 = 10;
  fp.y1 = 10;
  fp.x2 = 110;
  fp.y2 = 110;  // 100 px tall, entirely inside the DontCare region
  s.results.push_back(fp);
  EXPECT_EQ(Evaluate(s, Protocol::kAb3dmot).best.fp, 0);
  EXPECT_EQ(Evaluate(s, Protocol::k3d).best.fp, 1);
  EXPECT_EQ(Evaluate(s, Protocol::k3d).best.fn, 1);
}

TEST(TrackingEvalTest, MostlyTrackedPartlyTrackedMostlyLost) {
  SequenceData s = Seq(10);
  for (int f = 0; f < 10; ++f) {
    s.ground_truth.push_back(Obj(f, 1, 0));
    s.ground_truth.push_back(Obj(f, 2, 0, 10));
    s.ground_truth.push_back(Obj(f, 3, 0, 20));
    if (f < 9) s.results.push_back(Res(f, 11, 0, 0.9));      // 9/10 -> MT
    if (f < 5) s.results.push_back(Res(f, 12, 0, 0.9, 10));  // 5/10 -> PT
    if (f < 1) s.results.push_back(Res(f, 13, 0, 0.9, 20));  // 1/10 -> ML
  }
  const EvalSummary e = Evaluate(s);
  EXPECT_DOUBLE_EQ(e.best.mt, 1.0 / 3);
  EXPECT_DOUBLE_EQ(e.best.pt, 1.0 / 3);
  EXPECT_DOUBLE_EQ(e.best.ml, 1.0 / 3);
}

// Quirk 1: track A (score 0.9, offset box) is matched alone at the high thresholds, where the
// better-fitting but low-scored track B is dropped. At the low thresholds B wins again, and A's
// boxes, now "valid", count as false positives in the shipped protocol.
TEST(TrackingEvalTest, StickyValidFlagTurnsIgnoredBoxesIntoFalsePositives) {
  SequenceData s = Seq(10);
  for (int f = 0; f < 10; ++f) {
    s.ground_truth.push_back(Obj(f, 1, 0));
    s.results.push_back(Res(f, 10, 0.5, 0.9));           // A: IoU 3.5/4.5
    if (f < 5) s.results.push_back(Res(f, 11, 0, 0.5));  // B: exact
  }
  const EvalSummary sticky = Evaluate(s, Protocol::kAb3dmot);
  EvalOptions opt;
  opt.sticky_valid = false;
  const EvalSummary cleared = Evaluate(s, Protocol::kAb3dmot, opt);
  ASSERT_EQ(sticky.sweep.size(), 9u);
  ASSERT_EQ(cleared.sweep.size(), 9u);
  for (size_t i = 0; i < sticky.sweep.size(); ++i) {
    const bool low = sticky.sweep[i].threshold == 0.5;
    EXPECT_EQ(sticky.sweep[i].fp, low ? 5 : 0) << "row " << i;
    EXPECT_EQ(cleared.sweep[i].fp, 0) << "row " << i;
  }
}

TEST(TrackingEvalTest, GroundTruthAgainstItselfIsPerfect) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-30, 30), yaw(-3.1, 3.1), size(1.0, 5.0);
  SequenceData s = Seq(20);
  for (int f = 0; f < 20; ++f)
    for (int id = 0; id < 8; ++id) {
      TrackingObject o = Obj(f, id, u(rng), u(rng));
      o.box.yaw = yaw(rng);
      o.box.l = size(rng);
      o.box.w = size(rng);
      s.ground_truth.push_back(o);
      o.score = 1;
      s.results.push_back(o);
    }
  const EvalSummary e = Evaluate(s, Protocol::kAb3dmot);
  EXPECT_EQ(e.best.tp, 160);
  EXPECT_EQ(e.best.fp + e.best.fn + e.best.ids + e.best.frag, 0);
  EXPECT_EQ(e.best.motp, 1.0);
  EXPECT_EQ(e.sweep.size(), 40u);
  EXPECT_EQ(e.samota, 1.0);
}

TEST(TrackingEvalTest, DuplicateTrackIdInAFrameIsAnError) {
  SequenceData s = Seq(1);
  s.ground_truth.push_back(Obj(0, 1, 0));
  s.results.push_back(Res(0, 5, 0, 0.9));
  s.results.push_back(Res(0, 5, 10, 0.9));
  Result<EvalSummary> r = EvaluateTracking({s}, EvalOptions());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("track id 5"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("0000"), std::string::npos);
}

TEST(TrackingEvalTest, NoResultsAtAllMeansEverythingMissed) {
  SequenceData s = Seq(3);
  for (int f = 0; f < 3; ++f) s.ground_truth.push_back(Obj(f, 1, 0));
  const EvalSummary e = Evaluate(s);
  EXPECT_EQ(e.best.fn, 3);
  EXPECT_EQ(e.best.tp, 0);
  EXPECT_TRUE(e.sweep.empty());
  EXPECT_EQ(e.samota, 0.0);
  EXPECT_EQ(e.best.mota, 0.0);
}

TEST(TrackingEvalTest, BadOptionsAreRejected) {
  EvalOptions opt;
  opt.min_iou = 0;
  EXPECT_FALSE(EvaluateTracking({}, opt).ok());
  opt = EvalOptions();
  opt.object_class = "truck";
  EXPECT_FALSE(EvaluateTracking({}, opt).ok());
}

// Random scenes with every rule in play: vans, DontCare regions, occluded and truncated ground
// truth, short 2D boxes, missed and false tracks, id switches and per-track scores spread over
// the recall sweep.
std::vector<SequenceData> RandomScenes(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<SequenceData> seqs;
  for (int s = 0; s < 3; ++s) {
    SequenceData seq = Seq(30);
    seq.name = "000" + std::to_string(s);
    const int objects = 6 + s * 3;
    for (int k = 0; k < objects; ++k) {
      const double x0 = 8.0 * k, z0 = (k % 3) * 6.0, v = u(rng) * 0.6;
      const double score = 0.2 + 0.8 * u(rng);
      int id = 100 * s + k;
      for (int f = 0; f < 30; ++f) {
        const double x = x0 + v * f;
        TrackingObject gt = Obj(f, k, x, z0, u(rng) < 0.1 ? "van" : "car");
        gt.occlusion = u(rng) < 0.1 ? 3 : 0;
        gt.truncation = u(rng) < 0.05 ? 1 : 0;
        seq.ground_truth.push_back(gt);
        if (u(rng) < 0.15) continue;    // missed
        if (u(rng) < 0.03) id += 1000;  // id switch
        TrackingObject r = Res(f, id, x + 0.5 * (u(rng) - 0.5), score, z0 + 0.3 * (u(rng) - 0.5));
        r.y2 = u(rng) < 0.2 ? 10 : 60;  // short 2D boxes are ignored by evaluate.py
        r.score = std::min(1.0, score + 0.05 * (u(rng) - 0.5));
        seq.results.push_back(r);
      }
    }
    for (int f = 0; f < 30; ++f) {
      if (u(rng) < 0.3) {  // a false track
        TrackingObject r = Res(f, 5000 + f / 5, 200 + 10 * u(rng), u(rng), 40);
        r.y2 = 60;
        seq.results.push_back(r);
      }
      if (u(rng) < 0.2) {  // a DontCare region over the false tracks
        TrackingObject d = Obj(f, -1, 205, 40, "dontcare");
        d.x1 = d.y1 = 0;
        d.x2 = d.y2 = 100;
        seq.ground_truth.push_back(d);
      }
    }
    seqs.push_back(std::move(seq));
  }
  return seqs;
}

void ExpectSamePass(const PassMetrics& a, const PassMetrics& b) {
  EXPECT_EQ(a.threshold, b.threshold);
  EXPECT_EQ(a.smota, b.smota);
  EXPECT_EQ(a.mota, b.mota);
  EXPECT_EQ(a.motp, b.motp);
  EXPECT_EQ(a.modp, b.modp);
  EXPECT_EQ(a.motal, b.motal);
  EXPECT_EQ(a.mt, b.mt);
  EXPECT_EQ(a.ml, b.ml);
  EXPECT_EQ(a.tp, b.tp);
  EXPECT_EQ(a.fp, b.fp);
  EXPECT_EQ(a.fn, b.fn);
  EXPECT_EQ(a.ids, b.ids);
  EXPECT_EQ(a.frag, b.frag);
  EXPECT_EQ(a.itp, b.itp);
  EXPECT_EQ(a.ifn, b.ifn);
  EXPECT_EQ(a.n_gt, b.n_gt);
  EXPECT_EQ(a.n_igt, b.n_igt);
  EXPECT_EQ(a.n_tr, b.n_tr);
  EXPECT_EQ(a.n_itr, b.n_itr);
}

// The averages, the final pass and every pass of the sweep, exactly.
void ExpectSameSummary(const EvalSummary& a, const EvalSummary& b) {
  EXPECT_EQ(a.samota, b.samota);
  EXPECT_EQ(a.amota, b.amota);
  EXPECT_EQ(a.amotp, b.amotp);
  ExpectSamePass(a.best, b.best);
  ASSERT_EQ(a.sweep.size(), b.sweep.size());
  for (size_t i = 0; i < a.sweep.size(); ++i) ExpectSamePass(a.sweep[i], b.sweep[i]);
}

// Calls check(scenes, options) on RandomScenes of each seed under both protocols, with AB3DMOT's
// quirks and without, inside a trace that names them.
template <typename Check>
void ForEachScene(std::initializer_list<uint32_t> seeds, Check check) {
  for (uint32_t seed : seeds) {
    const std::vector<SequenceData> seqs = RandomScenes(seed);
    for (Protocol protocol : {Protocol::k3d, Protocol::kAb3dmot})
      for (bool fixed : {false, true}) {
        EvalOptions opt;
        opt.protocol = protocol;
        if (fixed) opt.Fixed();
        SCOPED_TRACE("seed " + std::to_string(seed) + (fixed ? " fixed" : " quirks") +
                     (protocol == Protocol::k3d ? " 3d" : " ab3dmot"));
        check(seqs, opt);
      }
  }
}

TEST(TrackingEvalTest, ReusingFramesAcrossPassesGivesTheSameNumbers) {
  ForEachScene({1u, 2u, 3u, 4u}, [](const std::vector<SequenceData>& seqs, EvalOptions opt) {
    Result<EvalSummary> reused = EvaluateTracking(seqs, opt);
    opt.reuse_frames = false;
    Result<EvalSummary> computed = EvaluateTracking(seqs, opt);
    ASSERT_TRUE(reused.ok() && computed.ok());
    EXPECT_GT(computed->sweep.size(), 10u);  // the scene spans the recall sweep
    EXPECT_GT(computed->best.ids, 0);
    ExpectSameSummary(*reused, *computed);
  });
}

// A parallel_for on real threads that runs the items in a shuffled order, so that a result
// depending on the order or on one thread would show.
void ShuffledThreads(size_t n, const std::function<void(size_t)>& work) {
  std::vector<size_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = n - 1 - i;
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (size_t k; (k = next.fetch_add(1)) < n;) work(order[k]);
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < 3; ++t) pool.emplace_back(worker);
  for (std::thread& t : pool) t.join();
}

TEST(TrackingEvalTest, SequencesOnSeveralThreadsGiveTheSerialNumbersBitForBit) {
  ForEachScene({1u, 2u, 3u}, [](const std::vector<SequenceData>& seqs, EvalOptions opt) {
    Result<EvalSummary> serial = EvaluateTracking(seqs, opt);
    opt.parallel_for = ShuffledThreads;
    Result<EvalSummary> parallel = EvaluateTracking(seqs, opt);
    ASSERT_TRUE(serial.ok() && parallel.ok());
    EXPECT_GT(serial->sweep.size(), 10u);
    EXPECT_EQ(parallel->num_gt, serial->num_gt);
    ExpectSameSummary(*parallel, *serial);
  });
  // With errors in two sequences, the error is the first sequence's, as the serial one is.
  std::vector<SequenceData> seqs = RandomScenes(1);
  ASSERT_GE(seqs.size(), 2u);
  for (SequenceData* q : {&seqs.front(), &seqs.back()})
    q->results.push_back(q->results.front());  // a repeated id in one frame
  EvalOptions opt;
  const Result<EvalSummary> serial = EvaluateTracking(seqs, opt);
  opt.parallel_for = ShuffledThreads;
  const Result<EvalSummary> parallel = EvaluateTracking(seqs, opt);
  ASSERT_FALSE(serial.ok());
  ASSERT_FALSE(parallel.ok());
  EXPECT_EQ(parallel.status().message(), serial.status().message());
  EXPECT_NE(serial.status().message().find("sequence " + seqs.front().name), std::string::npos)
      << serial.status().message();
}

// The options of the split tests: IoU 0.3; the two protocols, ab3dmot first.
EvalOptions SplitOptions() {
  EvalOptions opt;
  opt.min_iou = 0.3;
  return opt;
}
const std::vector<Protocol> kBothProtocols = {Protocol::kAb3dmot, Protocol::k3d};

TEST(TrackingEvalTest, SplitEvaluationEqualsEvaluatingEachPart) {
  const std::vector<SequenceData> seqs = RandomScenes(7);
  EvalOptions opt = SplitOptions();
  Result<std::vector<SplitEvaluation>> split = EvaluateSplit(seqs, opt, kBothProtocols);
  ASSERT_TRUE(split.ok()) << split.status().ToString();
  ASSERT_EQ(split->size(), 2u);
  for (int p = 0; p < 2; ++p) {
    opt.protocol = p == 0 ? Protocol::kAb3dmot : Protocol::k3d;
    const SplitEvaluation& e = (*split)[p];
    Result<EvalSummary> all = EvaluateTracking(seqs, opt);
    ASSERT_TRUE(all.ok());
    EXPECT_EQ(e.overall.samota, all->samota);
    EXPECT_EQ(e.overall.amota, all->amota);
    EXPECT_EQ(e.overall.num_gt, all->num_gt);
    EXPECT_EQ(e.overall.sweep.size(), all->sweep.size());
    ExpectSamePass(e.overall.best, all->best);
    ASSERT_EQ(e.per_sequence.size(), seqs.size());
    for (size_t s = 0; s < seqs.size(); ++s) {
      Result<EvalSummary> one = EvaluateTracking({seqs[s]}, opt);
      ASSERT_TRUE(one.ok());
      EXPECT_EQ(e.per_sequence[s].samota, one->samota);
      EXPECT_EQ(e.per_sequence[s].amotp, one->amotp);
      EXPECT_EQ(e.per_sequence[s].dropped_result_boxes, one->dropped_result_boxes);
      ExpectSamePass(e.per_sequence[s].best, one->best);
      EXPECT_EQ(e.per_sequence[s].best.n_gt_trajectories, one->best.n_gt_trajectories);
      EXPECT_EQ(e.per_sequence[s].best.far, one->best.far);
    }
  }
  opt.min_iou = 0;
  EXPECT_FALSE(EvaluateSplit(seqs, opt, {Protocol::k3d}).ok());
}

void ExpectSameSplit(const SplitEvaluation& a, const SplitEvaluation& b, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(a.overall.samota, b.overall.samota);
  EXPECT_EQ(a.overall.amota, b.overall.amota);
  EXPECT_EQ(a.overall.amotp, b.overall.amotp);
  ASSERT_EQ(a.overall.sweep.size(), b.overall.sweep.size());
  for (size_t i = 0; i < a.overall.sweep.size(); ++i)
    ExpectSamePass(a.overall.sweep[i], b.overall.sweep[i]);
  ExpectSamePass(a.overall.best, b.overall.best);
  ASSERT_EQ(a.per_sequence.size(), b.per_sequence.size());
  for (size_t s = 0; s < a.per_sequence.size(); ++s) {
    EXPECT_EQ(a.per_sequence[s].samota, b.per_sequence[s].samota);
    EXPECT_EQ(a.per_sequence[s].amotp, b.per_sequence[s].amotp);
    ExpectSamePass(a.per_sequence[s].best, b.per_sequence[s].best);
  }
}

// The server prepares a run once and evaluates the two protocols on two threads, one on a copy.
TEST(TrackingEvalTest, PreparedSplitCopiesEvaluateIndependentlyAndAgain) {
  const std::vector<SequenceData> seqs = RandomScenes(5);
  EvalOptions opt = SplitOptions();
  Result<std::vector<SplitEvaluation>> expected = EvaluateSplit(seqs, opt, kBothProtocols);
  ASSERT_TRUE(expected.ok()) << expected.status().ToString();

  Result<PreparedSplit> prepared = PrepareSplit(seqs, opt);
  ASSERT_TRUE(prepared.ok()) << prepared.status().ToString();
  PreparedSplit copy = *prepared;
  SplitEvaluation on_copy;
  std::thread other([&] { on_copy = EvaluatePrepared(copy, Protocol::kAb3dmot); });
  const SplitEvaluation k3d = EvaluatePrepared(*prepared, Protocol::k3d);
  other.join();
  ExpectSameSplit(on_copy, (*expected)[0], "ab3dmot on the copy, on a second thread");
  ExpectSameSplit(k3d, (*expected)[1], "3d on the original");
  // Evaluated before, copied after: neither the pass state nor the copy leaks into the result.
  PreparedSplit late = *prepared;
  ExpectSameSplit(EvaluatePrepared(*prepared, Protocol::kAb3dmot), (*expected)[0], "again");
  ExpectSameSplit(EvaluatePrepared(late, Protocol::k3d), (*expected)[1], "late copy");

  opt.min_iou = 1.5;
  EXPECT_FALSE(PrepareSplit(seqs, opt).ok());
}

// EvalOptions::stop (a server's time limit): asked as the evaluation goes, it stops it in the
// preparation or in any pass; a stop that never says so changes nothing.
TEST(TrackingEvalTest, StopEndsTheEvaluationWhereverItIsAsked) {
  const std::vector<SequenceData> seqs = RandomScenes(5);
  EvalOptions opt = SplitOptions();
  Result<std::vector<SplitEvaluation>> expected = EvaluateSplit(seqs, opt, kBothProtocols);
  ASSERT_TRUE(expected.ok()) << expected.status().ToString();

  int asked = 0;
  opt.stop = [&asked] {
    ++asked;
    return false;
  };
  Result<std::vector<SplitEvaluation>> unstopped = EvaluateSplit(seqs, opt, kBothProtocols);
  ASSERT_TRUE(unstopped.ok());
  ExpectSameSplit((*unstopped)[0], (*expected)[0], "a stop that never stops");
  EXPECT_FALSE((*unstopped)[0].stopped);
  const int total = asked;
  ASSERT_GT(total, 10);

  // Stopped at the 1st, a middle and the last question: in the preparation, in a pass, at the end.
  for (const int at : {1, total / 2, total}) {
    int n = 0;
    opt.stop = [&n, at] { return ++n >= at; };
    Result<std::vector<SplitEvaluation>> stopped = EvaluateSplit(seqs, opt, kBothProtocols);
    ASSERT_FALSE(stopped.ok()) << "stopped at question " << at << " of " << total;
    EXPECT_EQ(stopped.status().message(), kStopped);
  }
  // EvaluateTracking asks fewer questions (no per-sequence evaluations): stopped at its middle.
  asked = 0;
  opt.stop = [&asked] {
    ++asked;
    return false;
  };
  ASSERT_TRUE(EvaluateTracking(seqs, opt).ok());
  int n = 0;
  opt.stop = [&n, at = asked / 2] { return ++n >= at; };
  Result<EvalSummary> one = EvaluateTracking(seqs, opt);
  EXPECT_FALSE(one.ok());
  EXPECT_EQ(one.status().message(), kStopped);
  // A prepared split stopped in a pass says so, and evaluates in full once it is not stopped.
  bool stop_now = false;
  opt.stop = [&stop_now] { return stop_now; };
  Result<PreparedSplit> prepared = PrepareSplit(seqs, opt);
  ASSERT_TRUE(prepared.ok());
  stop_now = true;
  EXPECT_TRUE(EvaluatePrepared(*prepared, Protocol::kAb3dmot).stopped);
  stop_now = false;
  const SplitEvaluation again = EvaluatePrepared(*prepared, Protocol::kAb3dmot);
  EXPECT_FALSE(again.stopped);
  ExpectSameSplit(again, (*expected)[0], "after a stopped evaluation");
}

// A data set of one sequence is evaluated once: its per-sequence entry is the overall one, and
// both equal the sequence evaluated alone.
TEST(TrackingEvalTest, OneSequenceIsItsOwnSplit) {
  const EvalOptions opt = SplitOptions();
  for (const SequenceData& one : RandomScenes(4)) {
    Result<std::vector<SplitEvaluation>> split = EvaluateSplit({one}, opt, kBothProtocols);
    ASSERT_TRUE(split.ok());
    for (int p = 0; p < 2; ++p) {
      EvalOptions o = opt;
      o.protocol = kBothProtocols[p];
      Result<EvalSummary> alone = EvaluateTracking({one}, o);
      ASSERT_TRUE(alone.ok());
      const SplitEvaluation& e = (*split)[p];
      ASSERT_EQ(e.per_sequence.size(), 1u);
      for (const EvalSummary* s : {&e.overall, &e.per_sequence[0]}) {
        EXPECT_EQ(s->samota, alone->samota);
        EXPECT_EQ(s->amotp, alone->amotp);
        ExpectSamePass(s->best, alone->best);
        ASSERT_EQ(s->sweep.size(), alone->sweep.size());
      }
    }
  }
}

// The marks of a scene counted by hand: one object tracked by id 10 then 11 (an ID switch at
// frame 3), a second object never found, a false track, and a van (the neighbouring class:
// ignored ground truth) matched by a track that is therefore ignored too.
TEST(EvaluateWithMarksTest, MarksAreTheFinalPassMatchingCountedByHand) {
  SequenceData s = Seq(5);
  for (int f = 0; f < 5; ++f) {
    s.ground_truth.push_back(Obj(f, 1, f));
    s.results.push_back(Res(f, f < 3 ? 10 : 11, f, 0.9));
  }
  s.ground_truth.push_back(Obj(2, 2, 0, 30));         // missed
  s.results.push_back(Res(1, 12, 0, 0.9, -30));       // false positive
  s.ground_truth.push_back(Obj(0, 3, 0, 60, "van"));  // ignored ground truth
  s.results.push_back(Res(0, 13, 0, 0.9, 60));        // its match: ignored
  EvalOptions opt;
  opt.protocol = Protocol::k3d;
  Result<MarkedEvaluation> m = EvaluateWithMarks({s}, opt);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  ASSERT_EQ(m->sequences.size(), 1u);
  const SequenceMarks& k = m->sequences[0];
  ASSERT_EQ(k.results.size(), s.results.size());
  ASSERT_EQ(k.ground_truth.size(), s.ground_truth.size());
  for (int f = 0; f < 5; ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    EXPECT_EQ(k.results[f], BoxMark::kTruePositive);
    EXPECT_EQ(k.matched_gt[f], 1);
    EXPECT_EQ(k.id_switch[f] != 0, f == 3);
    EXPECT_EQ(k.ground_truth[f], BoxMark::kTruePositive);
    EXPECT_EQ(k.matched_track[f], f < 3 ? 10 : 11);
  }
  EXPECT_EQ(k.ground_truth[5], BoxMark::kMissed);
  EXPECT_EQ(k.matched_track[5], -1);
  EXPECT_EQ(k.results[5], BoxMark::kFalsePositive);
  EXPECT_EQ(k.matched_gt[5], -1);
  EXPECT_EQ(k.ground_truth[6], BoxMark::kIgnored);
  EXPECT_EQ(k.results[6], BoxMark::kIgnored);
  // And the summary is EvaluateTracking's.
  const EvalSummary e = Evaluate(s, Protocol::k3d);
  EXPECT_EQ(m->summary.best.tp, e.best.tp);
  EXPECT_EQ(m->summary.best.ids, 1);
  EXPECT_EQ(m->summary.samota, e.samota);
}

// A track whose mean score is under the best threshold is marked so, not as a false positive.
TEST(EvaluateWithMarksTest, TracksUnderTheBestThresholdAreMarkedBelowIt) {
  SequenceData s = Seq(4);
  for (int f = 0; f < 4; ++f) {
    s.ground_truth.push_back(Obj(f, 1, f));
    s.results.push_back(Res(f, 7, f, 0.9));
    s.results.push_back(Res(f, 8, f, 0.1, 40));  // a low-score false track
  }
  Result<MarkedEvaluation> m = EvaluateWithMarks({s}, EvalOptions());
  ASSERT_TRUE(m.ok());
  ASSERT_GT(m->summary.best.threshold, 0.1);
  for (size_t i = 0; i < s.results.size(); ++i) {
    EXPECT_EQ(m->sequences[0].results[i],
              s.results[i].track_id == 7 ? BoxMark::kTruePositive : BoxMark::kBelowThreshold);
  }
  EXPECT_EQ(m->summary.best.fp, 0);
}

// On random scenes (both protocols, with and without the quirks), the marks add up to the final
// pass's TP, FP, FN and IDS exactly.
TEST(EvaluateWithMarksTest, MarksAddUpToTheFinalPassOnRandomScenes) {
  for (uint32_t seed : {1u, 2u, 3u}) {
    const std::vector<SequenceData> seqs = RandomScenes(seed);
    for (Protocol protocol : {Protocol::k3d, Protocol::kAb3dmot})
      for (bool fixed : {false, true}) {
        EvalOptions opt;
        opt.protocol = protocol;
        if (fixed) opt.Fixed();
        SCOPED_TRACE("seed " + std::to_string(seed) + (fixed ? " fixed " : " quirks ") +
                     ProtocolName(protocol));
        Result<MarkedEvaluation> m = EvaluateWithMarks(seqs, opt);
        Result<EvalSummary> e = EvaluateTracking(seqs, opt);
        ASSERT_TRUE(m.ok() && e.ok());
        ExpectSamePass(m->summary.best, e->best);
        int64_t tp = 0, gt_tp = 0, fp = 0, fn = 0, ids = 0, ignored_matches = 0;
        for (const SequenceMarks& k : m->sequences) {
          for (size_t i = 0; i < k.results.size(); ++i) {
            tp += k.results[i] == BoxMark::kTruePositive;
            ignored_matches += k.results[i] == BoxMark::kIgnored && k.matched_gt[i] != -1;
            fp += k.results[i] == BoxMark::kFalsePositive;
            ids += k.id_switch[i];
            if (k.id_switch[i]) {
              EXPECT_EQ(k.results[i], BoxMark::kTruePositive);
            }
          }
          for (BoxMark g : k.ground_truth) {
            gt_tp += g == BoxMark::kTruePositive;
            fn += g == BoxMark::kMissed;
          }
        }
        EXPECT_GT(ids, 0);
        EXPECT_GT(ignored_matches, 0);
        EXPECT_EQ(ignored_matches, e->best.itp);
        EXPECT_EQ(tp + ignored_matches, e->best.tp);
        EXPECT_EQ(gt_tp + ignored_matches, e->best.tp);
        EXPECT_EQ(fp, e->best.fp);
        EXPECT_EQ(fn, e->best.fn);
        EXPECT_EQ(ids, e->best.ids);
      }
  }
}

TEST(RecallThresholdsTest, OnePointPerTpUntilRecallCatchesUp) {
  std::vector<double> thresholds, recalls;
  // 80 gt, 80 TPs with distinct scores: recall steps 1/80, so every second TP reaches a point.
  std::vector<double> scores;
  for (int i = 0; i < 80; ++i) scores.push_back(1.0 - i / 100.0);
  RecallThresholds(scores, 80, 41, &thresholds, &recalls);
  ASSERT_EQ(thresholds.size(), 40u);
  EXPECT_DOUBLE_EQ(recalls[0], 0.025);
  EXPECT_NEAR(recalls.back(), 1.0, 1e-12);
  // Thresholds decrease.
  for (size_t i = 1; i < thresholds.size(); ++i) EXPECT_LE(thresholds[i], thresholds[i - 1]);
  RecallThresholds({}, 10, 41, &thresholds, &recalls);
  EXPECT_TRUE(thresholds.empty());
}

}  // namespace
}  // namespace cdkf::eval

namespace cdkf::eval {
namespace {

TEST(ProtocolNameTest, NamesRoundTripAndBadNamesAreErrors) {
  for (Protocol p : kReportedProtocols) {
    Result<Protocol> back = ParseProtocol(ProtocolName(p));
    ASSERT_TRUE(back.ok()) << ProtocolName(p);
    EXPECT_EQ(*back, p);
  }
  EXPECT_STREQ(ProtocolName(Protocol::k3d), "3d");
  EXPECT_STREQ(ProtocolName(Protocol::kAb3dmot), "ab3dmot");
  Result<Protocol> bad = ParseProtocol("2d");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), "protocol must be 3d or ab3dmot, got '2d'");
}

}  // namespace
}  // namespace cdkf::eval
