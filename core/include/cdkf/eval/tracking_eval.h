// AB3DMOT's 3D multi-object tracking evaluation (scripts/KITTI/evaluate.py, as DMSTrack ships it
// for V2V4Real), re-implemented so that on the same inputs it gives the same numbers.
//
// What one evaluation does (EvaluateTracking):
//  1. A first pass over all tracker boxes matches ground truth to tracker boxes per frame
//     (Munkres on cost 1 - IoU3D, a pair kept when cost <= 1 - min_iou) and collects the scores
//     of the true positives.
//  2. Up to num_sample_points - 1 recall points r = 1/40, 2/40, ... get a score threshold from the
//     sorted TP scores (AB3DMOT's getThresholds). At each, whole tracks whose mean score is below
//     the threshold are dropped and the CLEAR MOT metrics and sMOTA(r) are recomputed.
//     sAMOTA, AMOTA and AMOTP are the sums over the sweep divided by num_sample_points - 1.
//  3. A final pass at the threshold of the sweep row with the largest MOTA gives MOTA, MOTP,
//     MT, ML, IDS, FRAG, TP, FP and FN.
//
// Bookkeeping quirks of the original that the published numbers carry, reproduced by default:
//  * Sticky valid flag: a tracker box matched in any pass stays "valid" in every later pass, and
//    a valid box is never ignored by the tracker-side ignore rules, so in Protocol::kAb3dmot it
//    counts as a false positive when it is unmatched later.
//  * Re-averaged scores: every pass overwrites each box's score with the mean of its track's
//    current scores (plain left-to-right double sum in frame order, then file order, divided by
//    the count), so later passes average averages and a track whose mean drifts down by an ulp
//    falls below a threshold that its own first-pass mean set.
// `sticky_valid` and `reaverage_scores` switch each quirk; `--fixed` (Fixed()) turns both off, so
// every pass starts from cleared flags and averages the raw scores.
//
// Deviation: a result set without any track of the evaluated class is evaluated (all ground
// truth missed) instead of being skipped.
//
// Pure computation on in-memory data; no I/O. Thread-compatible.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cdkf/geometry/box.h"
#include "cdkf/status.h"

namespace cdkf::eval {

// One object of a KITTI tracking label file or a tracker result file.
struct TrackingObject {
  int frame = 0;
  int track_id = -1;
  std::string type;    // lower-case object type: "car", "van", "pedestrian", "dontcare", ...
  int truncation = 0;  // KITTI tracking truncation level (0, 1, 2)
  int occlusion = 0;   // KITTI occlusion level (0, 1, 2, 3)
  double alpha = -10;  // [rad] observation angle
  double x1 = -1, y1 = -1, x2 = -1, y2 = -1;  // [px] 2D image box
  Box3D box;                                  // not validated for DontCare rows
  double score = -1;  // result files only; -1 when the file has no score column
};

struct SequenceData {
  std::string name;
  int num_frames = 0;  // seqmap LAST - FIRST + 1; frames are indexed by their absolute number
  std::vector<TrackingObject> ground_truth;  // in file order
  std::vector<TrackingObject> results;       // in file order
};

enum class Protocol {
  kAb3dmot,  // evaluate.py as shipped
  k3d,       // no 2D-height or DontCare rules for tracker boxes: every unmatched box is an FP
};

// The protocols' names on the command line, the wire and in stored evaluations ("ab3dmot",
// "3d"), and the protocols in the order the server's evaluation and `cdkf summary` list them.
constexpr const char* ProtocolName(Protocol p) { return p == Protocol::k3d ? "3d" : "ab3dmot"; }
inline constexpr Protocol kReportedProtocols[] = {Protocol::k3d, Protocol::kAb3dmot};
// The protocol of a name; InvalidArgument "protocol must be 3d or ab3dmot, got '<name>'".
Result<Protocol> ParseProtocol(const std::string& name);

struct EvalOptions {
  std::string object_class = "car";  // car | pedestrian | cyclist
  Protocol protocol = Protocol::kAb3dmot;
  double min_iou = 0.25;         // a match needs 1 - IoU3D <= 1 - min_iou
  int max_truncation = 0;        // ground truth truncated more than this is ignored
  int max_occlusion = 2;         // ground truth occluded more than this is ignored
  double min_height = 25.0;      // [px] unmatched tracker boxes this short or shorter are ignored
  bool sticky_valid = true;      // quirk 1: a box matched in any pass stays valid
  bool reaverage_scores = true;  // quirk 2: each pass averages the previous pass's means
  int num_sample_points = 41;    // 41 points -> 40 recall thresholds
  // A pass reuses a frame's outcome from the previous pass when the same tracker boxes of the
  // frame survive its threshold (the result is identical; most frames keep their boxes from one
  // recall point to the next). Off recomputes every frame in every pass (tests compare the two).
  bool reuse_frames = true;
  // Asked every 64 frames while the frames' IoUs are prepared and while a pass runs: once it
  // returns true the evaluation stops (a server's time limit). EvaluateTracking, PrepareSplit and
  // EvaluateSplit then return kStopped's error; EvaluatePrepared marks its result stopped.
  // Null: never stops.
  std::function<bool()> stop;
  // Runs work(i) for every i in [0, n), possibly several at once on other threads, and returns
  // once all have returned: the preparation and each pass hand it their sequences, whose results
  // are then joined in order, so the evaluation is the serial one bit for bit. Null: one after
  // another, here. With it, `stop` may be called from several threads at once.
  std::function<void(size_t n, const std::function<void(size_t)>& work)> parallel_for;

  // Both quirks off (`cdkf eval --fixed`).
  EvalOptions& Fixed() {
    sticky_valid = false;
    reaverage_scores = false;
    return *this;
  }
};

// The metrics of one matching pass (one compute3rdPartyMetrics call).
struct PassMetrics {
  double threshold = -10000;  // track score threshold of this pass
  double recall_point = 1.0;  // recall r used in sMOTA(r)
  double smota = 0, mota = 0, motp = 0, moda = 0, modp = 0, motal = 0;
  double recall = 0, precision = 0, f1 = 0, far = 0;
  double mt = 0, pt = 0, ml = 0;  // fractions of the non-ignored ground-truth trajectories
  int64_t tp = 0, fp = 0, fn = 0, ids = 0, frag = 0;
  int64_t itp = 0, ifn = 0;     // ignored true positives / false negatives
  int64_t n_gt = 0, n_igt = 0;  // considered / ignored ground-truth boxes
  int64_t n_tr = 0, n_itr = 0;  // tracker boxes (all) / ignored tracker boxes
  int64_t n_gt_trajectories = 0, n_tr_trajectories = 0;
};

struct EvalSummary {
  double samota = 0, amota = 0, amotp = 0;
  PassMetrics best;                  // final pass at the best threshold
  std::vector<PassMetrics> sweep;    // one row per recall point reached, high threshold first
  int64_t num_gt = 0;                // TP + FN of the first pass
  int64_t dropped_result_boxes = 0;  // result boxes in frames past the last evaluated frame
};

// Which objects take part in an evaluation, as evaluate.py loads and ignores them. The
// evaluator's preparation and EvaluateCoverage (coverage.h) both decide through this, so that
// they see the same boxes.
class ObjectRules {
 public:
  explicit ObjectRules(const EvalOptions& options);

  // Loaded: the type contains the evaluated class, its neighbouring class (van for car,
  // person_sitting for pedestrian) or "dontcare" (substrings, as evaluate.py tests them), and
  // the object has a track id (not -1) unless it is DontCare. For ground truth and results.
  bool Loaded(const TrackingObject& o) const;
  // Of the neighbouring class (exactly "van" for car, "person_sitting" for pedestrian).
  bool Neighbour(const TrackingObject& o) const;
  // For a loaded ground-truth object other than DontCare: ignored (neither a TP nor an FN)
  // when truncated or occluded more than the options allow, or of the neighbouring class.
  bool IgnoredGroundTruth(const TrackingObject& o) const;

 private:
  std::vector<std::string> loaded_classes_;
  std::string object_class_;
  int max_truncation_ = 0, max_occlusion_ = 0;
};

// InvalidArgument naming the option when one is out of range (iou threshold, sample points,
// object class).
Status CheckEvalOptions(const EvalOptions& options);

// Returns the evaluation, or InvalidArgument when a sequence's results repeat a track id within
// one frame, or an option is out of range.
Result<EvalSummary> EvaluateTracking(const std::vector<SequenceData>& sequences,
                                     const EvalOptions& options);

// What the evaluator's final pass (at EvalSummary::best's threshold) decided of each box: the
// matching behind its TP, FP, FN and IDS, so that a report can draw where a tracker fails.
enum class BoxMark : uint8_t {
  kNotEvaluated,    // not loaded (another class, DontCare) or past the last evaluated frame
  kTruePositive,    // matched, and the ground truth is considered
  kFalsePositive,   // a result box neither matched nor ignored
  kMissed,          // a considered ground-truth box left unmatched (a false negative)
  kIgnored,         // counted as neither: ignored ground truth, its match, an ignored result box
  kBelowThreshold,  // a result box whose track's mean score is below the final threshold
};

// Per box of one SequenceData, in its file order.
struct SequenceMarks {
  std::vector<BoxMark> results;
  std::vector<int> matched_gt;  // per result: the track id of the ground truth it matched, or -1
  // Per result: its match is one the evaluator counts as an ID switch of that ground truth's
  // trajectory (one per counted IDS).
  std::vector<char> id_switch;
  std::vector<BoxMark> ground_truth;
  std::vector<int> matched_track;  // per ground-truth box: the matched result's track id, or -1
};

struct MarkedEvaluation {
  EvalSummary summary;                   // EvaluateTracking's, the same numbers
  std::vector<SequenceMarks> sequences;  // in the order of the input
};

// EvaluateTracking of all `sequences` together, with the marks of its final pass. The marks
// count exactly summary.best's FP (kFalsePositive results), FN (kMissed ground truth) and IDS
// (id_switch), and its TP: the kTruePositive results plus the kIgnored ones that matched ground
// truth (evaluate.py counts a match of ignored ground truth as a TP: summary.best.itp of them).
// The same errors as EvaluateTracking.
Result<MarkedEvaluation> EvaluateWithMarks(const std::vector<SequenceData>& sequences,
                                           const EvalOptions& options);

// One data set evaluated as a whole and sequence by sequence.
struct SplitEvaluation {
  EvalSummary overall;
  std::vector<EvalSummary> per_sequence;  // in the order of the input
  bool stopped = false;  // EvalOptions::stop stopped it: the numbers are incomplete
};

// The message of the InvalidArgument an evaluation stopped by EvalOptions::stop returns.
inline constexpr const char* kStopped = "the evaluation was stopped before it finished";

// For each protocol (options.protocol is ignored), the evaluation of all sequences together and
// of each alone: the same numbers as EvaluateTracking on all sequences and on each one, from one
// preparation (each frame's IoUs are computed once for all of them). PrepareSplit and
// EvaluatePrepared below, one protocol after the other.
Result<std::vector<SplitEvaluation>> EvaluateSplit(const std::vector<SequenceData>& sequences,
                                                   const EvalOptions& options,
                                                   const std::vector<Protocol>& protocols);

// A data set made ready for evaluation: boxes filtered by class, every frame's gated 3D IoUs
// computed, trajectories laid out. A copy is a separate state, so the protocols can be evaluated
// on two threads from one preparation (a copy costs a fraction of preparing again). It points
// into the SequenceData it was prepared from, which must outlive it and stay unchanged.
class PreparedSplit {
 public:
  PreparedSplit(const PreparedSplit& other);
  PreparedSplit(PreparedSplit&&) noexcept;
  PreparedSplit& operator=(PreparedSplit&&) noexcept;
  PreparedSplit& operator=(const PreparedSplit&) = delete;
  ~PreparedSplit();

  struct Impl;

 private:
  explicit PreparedSplit(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  friend Result<PreparedSplit> PrepareSplit(const std::vector<SequenceData>&, const EvalOptions&);
  friend SplitEvaluation EvaluatePrepared(PreparedSplit&, Protocol);
};

// InvalidArgument as EvaluateTracking (a repeated track id in a frame, an option out of range).
// options.protocol is ignored: EvaluatePrepared names it.
Result<PreparedSplit> PrepareSplit(const std::vector<SequenceData>& sequences,
                                   const EvalOptions& options);

// EvaluateSplit's result for one protocol with the options `split` was prepared with. Changes
// `split`'s pass state only; it can be evaluated again, with either protocol.
SplitEvaluation EvaluatePrepared(PreparedSplit& split, Protocol protocol);

// AB3DMOT's getThresholds: from the TP scores and the number of ground-truth boxes, the score
// thresholds and their recall points (the recall-0 point dropped). Exposed for tests.
void RecallThresholds(std::vector<double> scores, int64_t num_gt, int num_sample_points,
                      std::vector<double>* thresholds, std::vector<double>* recalls);

}  // namespace cdkf::eval
