// Localization coverage (eval/coverage.h) on hand-made frames whose coverage and mean best IoU
// can be computed by hand, and its relation to the evaluator on random scenes.
#include "cdkf/eval/coverage.h"

#include <gtest/gtest.h>

#include <random>

#include "cdkf/eval/tracking_eval.h"

namespace cdkf::eval {
namespace {

// A 4 x 2 x 1.5 m box along x; two of them shifted by d <= 4 m along x overlap (4 - d) / 4 of
// their volume, so IoU = (4 - d) / (4 + d).
TrackingObject Obj(int frame, int id, double x, double z = 0.0, std::string type = "car") {
  TrackingObject o;
  o.frame = frame;
  o.track_id = id;
  o.type = std::move(type);
  o.x1 = o.y1 = o.x2 = o.y2 = 0;
  o.box = Box3D{x, -1.0, z, 4.0, 2.0, 1.5, 0.0};
  return o;
}

TrackingObject Res(int frame, int id, double x, double score, double z = 0.0) {
  TrackingObject o = Obj(frame, id, x, z);
  o.score = score;
  return o;
}

SequenceData Seq(int frames, std::string name = "0000") {
  SequenceData s;
  s.name = std::move(name);
  s.num_frames = frames;
  return s;
}

CoverageSummary Coverage(const std::vector<SequenceData>& s, EvalOptions opt = EvalOptions()) {
  Result<CoverageSummary> r = EvaluateCoverage(s, opt);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r.ok() ? *r : CoverageSummary{};
}

TEST(CoverageTest, CoveredMissedAndIgnoredGroundTruthByHand) {
  SequenceData s = Seq(2);
  s.ground_truth.push_back(Obj(0, 1, 0));  // result 1 m along: IoU 3/5, covered
  s.results.push_back(Res(0, 7, 1.0, 0.9));
  s.ground_truth.push_back(Obj(0, 2, 20));  // result 3 m along: IoU 1/7 < 0.25, not covered
  s.results.push_back(Res(0, 8, 23.0, 0.9));
  s.ground_truth.push_back(Obj(1, 3, 40));  // no result box near it: best IoU 0
  s.results.push_back(Res(1, 9, 60.0, 0.9));
  // Ignored ground truth, each with an exact result box that must not count.
  TrackingObject occluded = Obj(1, 4, 80);
  occluded.occlusion = 3;
  TrackingObject truncated = Obj(1, 5, 90);
  truncated.truncation = 1;
  const TrackingObject van = Obj(1, 6, 100, 0, "van");
  const TrackingObject dontcare = Obj(1, -1, 110, 0, "dontcare");
  const TrackingObject pedestrian = Obj(1, 7, 120, 0, "pedestrian");
  for (const TrackingObject& o : {occluded, truncated, van, dontcare, pedestrian}) {
    s.ground_truth.push_back(o);
    s.results.push_back(Res(1, 20 + static_cast<int>(s.results.size()), o.box.x, 0.9));
  }
  const CoverageSummary c = Coverage({s});
  EXPECT_EQ(c.num_gt, 3);
  EXPECT_EQ(c.covered, 1);
  EXPECT_DOUBLE_EQ(c.coverage, 1.0 / 3.0);
  EXPECT_NEAR(c.mean_best_iou, (3.0 / 5.0 + 1.0 / 7.0 + 0.0) / 3.0, 1e-12);
}

TEST(CoverageTest, BestBoxOfTheFrameCountsWhateverItsIdOrScore) {
  SequenceData s = Seq(2);
  s.ground_truth.push_back(Obj(0, 1, 0));
  s.results.push_back(Res(0, 5, 3.0, 0.9));   // IoU 1/7
  s.results.push_back(Res(0, 5, 0.5, -1.0));  // IoU 7/9: same id in the frame, no score
  s.results.push_back(Res(1, 6, 0.0, 0.9));   // exact, but in another frame
  const CoverageSummary c = Coverage({s});
  EXPECT_EQ(c.num_gt, 1);
  EXPECT_EQ(c.covered, 1);
  EXPECT_DOUBLE_EQ(c.coverage, 1.0);
  EXPECT_NEAR(c.mean_best_iou, 7.0 / 9.0, 1e-12);
}

TEST(CoverageTest, IdenticalBoxesGiveFullCoverageAndIouOne) {
  SequenceData s = Seq(3);
  for (int f = 0; f < 3; ++f) {
    s.ground_truth.push_back(Obj(f, 1, f));
    s.results.push_back(Res(f, 1, f, 0.5));
  }
  const CoverageSummary c = Coverage({s});
  EXPECT_EQ(c.num_gt, 3);
  EXPECT_EQ(c.coverage, 1.0);
  EXPECT_EQ(c.mean_best_iou, 1.0);
}

TEST(CoverageTest, ThresholdIsTheEvaluatorsIouOption) {
  SequenceData s = Seq(1);
  s.ground_truth.push_back(Obj(0, 1, 0));
  s.results.push_back(Res(0, 5, 1.0, 0.9));  // IoU 3/5
  EvalOptions opt;
  opt.min_iou = 0.59;
  EXPECT_EQ(Coverage({s}, opt).covered, 1);
  opt.min_iou = 0.61;
  const CoverageSummary c = Coverage({s}, opt);
  EXPECT_EQ(c.covered, 0);
  EXPECT_NEAR(c.mean_best_iou, 0.6, 1e-12);  // the mean best IoU does not depend on it
}

TEST(CoverageTest, SequencesArePooledAndEmptyInputIsZero) {
  SequenceData a = Seq(1, "0000"), b = Seq(1, "0001");
  a.ground_truth.push_back(Obj(0, 1, 0));
  a.results.push_back(Res(0, 1, 0, 0.9));
  b.ground_truth.push_back(Obj(0, 1, 0));
  b.ground_truth.push_back(Obj(0, 2, 10));
  b.results.push_back(Res(0, 1, 10, 0.9));  // covers b's second box only: not a's
  const CoverageSummary c = Coverage({a, b});
  EXPECT_EQ(c.num_gt, 3);
  EXPECT_EQ(c.covered, 2);
  EXPECT_NEAR(c.mean_best_iou, 2.0 / 3.0, 1e-12);

  const CoverageSummary none = Coverage({});
  EXPECT_EQ(none.num_gt, 0);
  EXPECT_EQ(none.coverage, 0.0);
  EXPECT_EQ(none.mean_best_iou, 0.0);
}

TEST(CoverageTest, BadOptionsAndNegativeFramesAreRejected) {
  EvalOptions opt;
  opt.min_iou = 0;
  EXPECT_FALSE(EvaluateCoverage({}, opt).ok());
  opt = EvalOptions();
  opt.object_class = "truck";
  EXPECT_FALSE(EvaluateCoverage({}, opt).ok());
  SequenceData s = Seq(1);
  s.ground_truth.push_back(Obj(-1, 1, 0));
  Result<CoverageSummary> r = EvaluateCoverage({s}, EvalOptions());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("0000"), std::string::npos) << r.status().message();
}

// On random scenes with vans, occluded, truncated and DontCare ground truth: the same evaluated
// ground truth as the evaluator, and no evaluator pass has more true positives of evaluated
// ground truth than covered boxes (a true positive is a one-to-one pair with IoU above the same
// threshold). The evaluator's TP also counts matched ignored ground truth (ITP, as AB3DMOT
// does), and its num_gt is TP + FN of the first pass: those are left out here.
TEST(CoverageTest, BoundsTheEvaluatorsTruePositivesOnRandomScenes) {
  for (uint32_t seed = 1; seed <= 5; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<SequenceData> seqs;
    for (int q = 0; q < 2; ++q) {
      SequenceData seq = Seq(20, "000" + std::to_string(q));
      for (int k = 0; k < 8; ++k) {
        for (int f = 0; f < 20; ++f) {
          const double x = 8.0 * k + 0.3 * f, z = (k % 3) * 5.0;
          TrackingObject gt = Obj(f, k, x, z, u(rng) < 0.1 ? "van" : "car");
          gt.occlusion = u(rng) < 0.1 ? 3 : 0;
          gt.truncation = u(rng) < 0.05 ? 1 : 0;
          seq.ground_truth.push_back(gt);
          if (u(rng) < 0.2) continue;
          seq.results.push_back(Res(f, 100 * k + (u(rng) < 0.1 ? 50 : 0), x + 3.0 * (u(rng) - 0.5),
                                    u(rng), z + (u(rng) - 0.5)));
        }
      }
      for (int f = 0; f < 20; f += 4) {
        TrackingObject d = Obj(f, -1, 200, 40, "dontcare");
        seq.ground_truth.push_back(d);
      }
      seqs.push_back(std::move(seq));
    }
    for (Protocol protocol : {Protocol::kAb3dmot, Protocol::k3d}) {
      EvalOptions opt;
      opt.protocol = protocol;
      const CoverageSummary c = Coverage(seqs, opt);
      Result<EvalSummary> e = EvaluateTracking(seqs, opt);
      ASSERT_TRUE(e.ok()) << e.status().ToString();
      EXPECT_EQ(c.num_gt, e->best.n_gt) << "seed " << seed;
      EXPECT_GE(c.covered, e->best.tp - e->best.itp) << "seed " << seed;
      for (const PassMetrics& m : e->sweep) {
        EXPECT_EQ(c.num_gt, m.n_gt) << "seed " << seed;
        EXPECT_GE(c.covered, m.tp - m.itp) << "seed " << seed;
      }
      EXPECT_GT(c.covered, 0);
      EXPECT_LT(c.covered, c.num_gt);
      EXPECT_GT(c.mean_best_iou, 0.0);
      EXPECT_LT(c.mean_best_iou, 1.0);
    }
  }
}

}  // namespace
}  // namespace cdkf::eval
