// TrackEval's HOTA, CLEAR and Identity metrics (github.com/JonathonLuiten/TrackEval, metrics/
// hota.py, clear.py, identity.py), re-implemented from per-timestep similarity matrices so that on
// the same matrices they give TrackEval's numbers (to ~1e-15 relative: the sums are taken in the
// same order where it matters, e.g. numpy's pairwise mean over the alphas).
//
// The similarity of a ground-truth box and a tracker box is AB3DMOT's 3D IoU (Iou3d, GT first),
// the same function the AB3DMOT evaluator (tracking_eval.h) matches with, on the same loaded
// boxes (TrackingObject / SequenceData). Inclusion follows TrackEval on one class: every box
// whose type is exactly the evaluated class, no ignore regions, no neighbouring classes, no
// truncation, occlusion or score filter, frames 0 ... num_frames - 1 of the sequence. Ids are
// relabelled per sequence to their rank among the sorted distinct ids, as TrackEval's datasets
// do.
//
// What differs from AB3DMOT's CLEAR numbers on purpose (TrackEval's definitions):
//  * matching threshold 0.5 by default (AB3DMOT: 0.25), no score sweep;
//  * IDSW compares with the last tracker id a GT id was ever matched to;
//  * Frag counts every re-start of tracking minus one, including re-starts after frames where
//    the GT object is absent (GT against itself can give Frag > 0);
//  * MT: tracked ratio > 0.8, PT: >= 0.2 and not MT, ML: the rest.
//
// HOTA's reported scalars are means over the 19 alphas 0.05 + i * 0.05 (AlphaMean); HOTA(0) and
// LocA(0) are the values at alpha 0.05. At an alpha without any match LocA is 1 (TrackEval's
// 1e-10 floors) and that 1 enters the mean.
//
// Pure computation on in-memory data; no I/O. Thread-compatible.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "cdkf/eval/tracking_eval.h"
#include "cdkf/status.h"

namespace cdkf::eval {

inline constexpr int kNumAlphas = 19;
using PerAlpha = std::array<double, kNumAlphas>;

// HOTA's alphas, np.arange(0.05, 0.99, 0.05): 0.05 + i * 0.05 in double (not (i + 1) * 0.05,
// which differs in the last bit at i = 5, 12, 14 and 17).
PerAlpha HotaAlphas();

// np.mean of the 19 values: numpy's pairwise sum (8 partial sums of a[j] + a[j + 8], combined as
// ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7)), then a[16], a[17], a[18]) divided by 19.
double AlphaMean(const PerAlpha& values);

// One non-zero entry of a timestep's similarity matrix.
struct SimilarityEntry {
  int gt = 0;             // row: index of the GT box in the timestep
  int tracker = 0;        // column: index of the tracker box in the timestep
  double similarity = 0;  // in (0, 1]
};

struct Timestep {
  std::vector<int> gt_ids;       // relabelled GT ids of the timestep's boxes, file order
  std::vector<int> tracker_ids;  // relabelled tracker ids, file order
  // The non-zero entries of the gt_ids.size() x tracker_ids.size() similarity matrix, row-major
  // (by gt, then by tracker); every other entry is 0.
  std::vector<SimilarityEntry> similarities;
};

// TrackEval's `data` dict of one sequence.
struct SimilaritySequence {
  std::string name;
  int num_gt_ids = 0;               // distinct GT ids; relabelled ids are 0 ... num_gt_ids - 1
  int num_tracker_ids = 0;          // distinct tracker ids
  int64_t num_gt_dets = 0;          // GT boxes in all timesteps
  int64_t num_tracker_dets = 0;     // tracker boxes in all timesteps
  std::vector<Timestep> timesteps;  // one per frame 0 ... num_frames - 1, empty ones included
};

// The similarity data of one sequence for `object_class` (lower case, compared exactly with the
// loaded type). InvalidArgument naming the sequence, frame and id when an id occurs twice in one
// frame of the ground truth or the results, or a frame is negative.
Result<SimilaritySequence> BuildSimilarity(const SequenceData& sequence,
                                           const std::string& object_class);

// HOTA of one sequence or of several combined. The counts are TrackEval's float arrays.
struct HotaMetrics {
  PerAlpha hota{}, det_a{}, ass_a{}, det_re{}, det_pr{}, ass_re{}, ass_pr{}, loc_a{}, owta{};
  PerAlpha tp{}, fn{}, fp{};
  double hota0 = 0, loc_a0 = 0, hota_loc_a0 = 0;  // HOTA(0), LocA(0), HOTALocA(0): alpha 0.05
};

// CLEAR of one sequence or several combined, as clear.py defines it.
struct ClearMetrics {
  int64_t tp = 0, fn = 0, fp = 0, idsw = 0, mt = 0, pt = 0, ml = 0, frag = 0, frames = 0;
  double motp_sum = 0;  // sum of the matched similarities
  double mota = 0, motp = 0, moda = 0, recall = 0, precision = 0, mtr = 0, ptr = 0, mlr = 0;
  double smota = 0, f1 = 0, fp_per_frame = 0, motal = 0;
};

// Identity (IDF1) of one sequence or several combined, as identity.py defines it.
struct IdentityMetrics {
  int64_t idtp = 0, idfn = 0, idfp = 0;
  double idf1 = 0, idr = 0, idp = 0;
};

// The thresholds TrackEval uses by default; AB3DMOT's 3D protocol matches at 0.25.
inline constexpr double kTrackEvalThreshold = 0.5;

HotaMetrics EvaluateHota(const SimilaritySequence& sequence);
// CLEAR with pairs below threshold - 2^-52 gated out. REQUIRES: threshold in (0, 1].
ClearMetrics EvaluateClear(const SimilaritySequence& sequence,
                           double threshold = kTrackEvalThreshold);
// Identity counting pairs with similarity >= threshold. REQUIRES: threshold in (0, 1].
IdentityMetrics EvaluateIdentity(const SimilaritySequence& sequence,
                                 double threshold = kTrackEvalThreshold);

// combine_sequences: sums in the given order (TrackEval combines in sorted sequence-name order),
// then the derived fields.
HotaMetrics CombineHota(const std::vector<HotaMetrics>& sequences);
ClearMetrics CombineClear(const std::vector<ClearMetrics>& sequences);
IdentityMetrics CombineIdentity(const std::vector<IdentityMetrics>& sequences);

// All three for a data set, combined and per sequence.
struct TrackEvalOptions {
  std::string object_class = "car";
  double clear_threshold = kTrackEvalThreshold;     // in (0, 1]
  double identity_threshold = kTrackEvalThreshold;  // in (0, 1]
  bool hota = true;                                 // compute HOTA
  bool clear = true;                                // compute CLEAR
  bool identity = true;                             // compute Identity
};

struct TrackEvalSummary {
  HotaMetrics hota;  // zero when not computed, as the two below
  ClearMetrics clear;
  IdentityMetrics identity;
};

struct TrackEvalSplit {
  TrackEvalSummary overall;                    // combined over the sequences in sorted name order
  std::vector<TrackEvalSummary> per_sequence;  // in the order of the input
};

// InvalidArgument as BuildSimilarity, or naming a threshold outside (0, 1].
Result<TrackEvalSplit> EvaluateTrackEval(const std::vector<SequenceData>& sequences,
                                         const TrackEvalOptions& options);

}  // namespace cdkf::eval
