// TrackEval's HOTA, CLEAR and Identity on hand-made sequences: a perfect tracker, the closed forms
// of a track split and an id swap, a swap of two tracker ids that only association sees, empty
// sides, and the alpha grid. (The comparison with TrackEval itself is in tests/conformance.)
#include "cdkf/eval/trackeval.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace cdkf::eval {
namespace {

// A car of track `id` in `frame`, 4 m long, at x = 10 * lane + dx.
TrackingObject Car(int frame, int id, int lane, double dx = 0) {
  TrackingObject o;
  o.frame = frame;
  o.track_id = id;
  o.type = "car";
  o.box = Box3D{10.0 * lane + dx, 1.5, 20.0, 4.0, 1.8, 1.5, 0.1};
  return o;
}

// `lanes` cars, one per lane, present in frames [0, frames), GT id = lane + 1.
SequenceData Lanes(int lanes, int frames) {
  SequenceData s;
  s.name = "0000";
  s.num_frames = frames;
  for (int f = 0; f < frames; ++f)
    for (int l = 0; l < lanes; ++l) s.ground_truth.push_back(Car(f, l + 1, l));
  return s;
}

TrackEvalSummary Evaluate(const SequenceData& s) {
  auto r = EvaluateTrackEval({s}, TrackEvalOptions());
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r.ok() ? r->overall : TrackEvalSummary();
}

TEST(TrackEvalTest, GroundTruthAgainstItselfIsOneEverywhere) {
  SequenceData s = Lanes(3, 12);
  // Gaps: lane 2's car is absent in frames 4 and 5 (it comes back, which TrackEval counts as a
  // fragmentation although nothing is missed).
  std::erase_if(s.ground_truth,
                [](const TrackingObject& o) { return o.track_id == 3 && (o.frame / 2) == 2; });
  s.results = s.ground_truth;
  const TrackEvalSummary r = Evaluate(s);
  for (int a = 0; a < kNumAlphas; ++a) {
    EXPECT_EQ(r.hota.hota[a], 1.0) << a;
    EXPECT_EQ(r.hota.det_a[a], 1.0) << a;
    EXPECT_EQ(r.hota.ass_a[a], 1.0) << a;
    EXPECT_EQ(r.hota.loc_a[a], 1.0) << a;
  }
  EXPECT_EQ(r.clear.mota, 1.0);
  EXPECT_EQ(r.clear.motp, 1.0);
  EXPECT_EQ(r.clear.idsw, 0);
  EXPECT_EQ(r.clear.frag, 1);
  EXPECT_EQ(r.clear.mt, 3);
  EXPECT_EQ(r.identity.idf1, 1.0);
}

TEST(TrackEvalTest, TrackSplitGivesTheClosedForm) {
  // Lane 0's track (n = 10 boxes) gets a new tracker id from its k = 4th box; lane 1 untouched.
  const int n = 10, k = 4, frames = 10;
  SequenceData s = Lanes(2, frames);
  s.results = s.ground_truth;
  for (auto& o : s.results)
    if (o.track_id == 1 && o.frame >= k) o.track_id = 7;
  const double N = 2.0 * frames;
  const TrackEvalSummary r = Evaluate(s);
  const double ass_a = (N - n + (k * k + (n - k) * (n - k)) / static_cast<double>(n)) / N;
  for (int a = 0; a < kNumAlphas; ++a) {
    EXPECT_NEAR(r.hota.ass_a[a], ass_a, 1e-15) << a;
    EXPECT_EQ(r.hota.det_a[a], 1.0);
    EXPECT_EQ(r.hota.loc_a[a], 1.0);
  }
  EXPECT_EQ(r.clear.idsw, 1);
  EXPECT_DOUBLE_EQ(r.clear.mota, (N - 1) / N);
  EXPECT_DOUBLE_EQ(r.identity.idf1, (N - std::min(k, n - k)) / N);
}

TEST(TrackEvalTest, IdSwapGivesTheClosedForm) {
  // Two tracks of 10 boxes; the tracker swaps their ids from frame 5 on: four (GT, tracker) pairs
  // of c = 5 matches each, |g| = |p| = 10.
  SequenceData s = Lanes(2, 10);
  s.results = s.ground_truth;
  for (auto& o : s.results)
    if (o.frame >= 5) o.track_id = 3 - o.track_id;
  const TrackEvalSummary r = Evaluate(s);
  const double N = 20, sum = 4 * 25.0 / 15.0;
  for (int a = 0; a < kNumAlphas; ++a) {
    EXPECT_NEAR(r.hota.ass_a[a], (N - 10 - 10 + sum) / N, 1e-15) << a;
    EXPECT_NEAR(r.hota.hota[a], std::sqrt(1.0 / 3.0), 1e-15) << a;
  }
  EXPECT_EQ(r.clear.idsw, 2);
  EXPECT_DOUBLE_EQ(r.clear.mota, (N - 2) / N);
  EXPECT_EQ(r.identity.idtp, 10);
  EXPECT_DOUBLE_EQ(r.identity.idf1, 0.5);
}

TEST(TrackEvalTest, SwappingTwoTrackerIdsLowersAssociationNotDetection) {
  // An imperfect tracker (boxes shifted along x by lane-dependent amounts, one box missing and
  // one false positive), then the same with two of its ids swapped from frame 6 on.
  SequenceData s = Lanes(3, 12);
  for (const auto& g : s.ground_truth)
    if (!(g.track_id == 2 && g.frame == 3))
      s.results.push_back(Car(g.frame, g.track_id + 10, g.track_id - 1, 0.2 * g.track_id));
  s.results.push_back(Car(8, 99, 5));
  const TrackEvalSummary before = Evaluate(s);
  for (auto& o : s.results)
    if (o.frame >= 6 && (o.track_id == 11 || o.track_id == 12)) o.track_id = 23 - o.track_id;
  const TrackEvalSummary after = Evaluate(s);
  for (int a = 0; a < kNumAlphas; ++a) {
    EXPECT_EQ(after.hota.det_a[a], before.hota.det_a[a]) << a;
    EXPECT_EQ(after.hota.loc_a[a], before.hota.loc_a[a]) << a;
    if (before.hota.tp[a] > 0) {
      EXPECT_LT(after.hota.ass_a[a], before.hota.ass_a[a]) << a;
    }
  }
  EXPECT_LT(before.hota.loc_a[0], 1.0);
  EXPECT_LT(AlphaMean(after.hota.hota), AlphaMean(before.hota.hota));
  EXPECT_LT(after.identity.idf1, before.identity.idf1);
  EXPECT_EQ(after.clear.tp, before.clear.tp);
  EXPECT_EQ(after.clear.fp, before.clear.fp);
  EXPECT_GT(after.clear.idsw, before.clear.idsw);
}

TEST(TrackEvalTest, EmptyTrackerMissesEverything) {
  const SequenceData s = Lanes(2, 5);
  const TrackEvalSummary r = Evaluate(s);
  for (int a = 0; a < kNumAlphas; ++a) {
    EXPECT_EQ(r.hota.fn[a], 10);
    EXPECT_EQ(r.hota.hota[a], 0.0);
    EXPECT_EQ(r.hota.loc_a[a], 1.0);  // TrackEval's floors
  }
  EXPECT_EQ(r.clear.fn, 10);
  EXPECT_EQ(r.clear.ml, 2);
  EXPECT_EQ(r.identity.idfn, 10);
  EXPECT_EQ(r.identity.idf1, 0.0);
}

TEST(TrackEvalTest, OtherClassesAndFramesPastTheSequenceAreLeftOut) {
  SequenceData s = Lanes(1, 4);
  s.results = s.ground_truth;
  TrackingObject van = Car(1, 5, 3);
  van.type = "van";
  s.ground_truth.push_back(van);
  s.results.push_back(Car(4, 9, 2));  // frame 4 is past num_frames
  auto data = BuildSimilarity(s, "car");
  ASSERT_TRUE(data.ok());
  EXPECT_EQ(data->timesteps.size(), 4u);
  EXPECT_EQ(data->num_gt_dets, 4);
  EXPECT_EQ(data->num_tracker_dets, 4);
  EXPECT_EQ(data->num_tracker_ids, 1);
  EXPECT_EQ(Evaluate(s).identity.idf1, 1.0);
}

TEST(TrackEvalTest, RepeatedIdInAFrameIsAnError) {
  SequenceData s = Lanes(1, 2);
  s.ground_truth.push_back(Car(1, 1, 4));
  auto r = BuildSimilarity(s, "car");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("frame 1"), std::string::npos) << r.status().ToString();
  TrackEvalOptions bad;
  bad.clear_threshold = 0;
  EXPECT_FALSE(EvaluateTrackEval({Lanes(1, 2)}, bad).ok());
}

TEST(TrackEvalTest, AlphasAreNumpysArange) {
  const PerAlpha a = HotaAlphas();
  EXPECT_EQ(a[0], 0.05);
  EXPECT_EQ(a[18], 0.9500000000000001);
  EXPECT_EQ(a[2], 0.15000000000000002);
  EXPECT_NE(a[5], 6 * 0.05);  // not (i + 1) * 0.05
  PerAlpha ones;
  ones.fill(1.0);
  EXPECT_EQ(AlphaMean(ones), 1.0);
  PerAlpha v;
  for (int i = 0; i < kNumAlphas; ++i) v[i] = 0.1 * i;
  EXPECT_NEAR(AlphaMean(v), 0.9, 1e-15);
}

}  // namespace
}  // namespace cdkf::eval
