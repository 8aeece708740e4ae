// The state of AB3DMOT's evaluation (tracking_eval.h) between its passes, and the passes that
// read and change it: preparation (tracking_eval_prepare.cpp), one pass at a score threshold and
// one frame of it (tracking_eval_pass.cpp), a pass's trajectory counts
// (tracking_eval_trajectories.cpp) and the marks of the final pass (tracking_eval_marks.cpp).
// Internal to core/.
#pragma once

#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "cdkf/assoc/munkres.h"
#include "cdkf/eval/tracking_eval.h"

namespace cdkf::eval::internal {

// A tracker box with its per-pass mutable state. The fields every pass reads are copied out of
// the TrackingObject in Prepare: following `obj` into the input (objects with strings, spread
// over the heap) for them was the passes' largest cost.
struct TrackerBox {
  const TrackingObject* obj = nullptr;
  int track = 0;           // index into Sequence::tracks
  double score = 0;        // current (possibly re-averaged) score
  bool valid = false;      // matched in some pass (sticky unless !options.sticky_valid)
  bool neighbour = false;  // of a class next to the evaluated one (IsNeighbourClass)
  bool short_2d = false;   // 2D box height |y1 - y2| <= options.min_height
  int track_id = 0;        // obj->track_id
  double own_score = 0;    // obj->score
};

// Box counts of one pass over a frame or a sequence; the PassMetrics fields of the same names.
struct BoxCounts {
  int64_t n_gt = 0, n_tr = 0, tp = 0, fn = 0, fp = 0, itp = 0, ifn = 0, n_igt = 0, n_itr = 0;
};

// Adds `b` to the same-named fields of `to` (BoxCounts or PassMetrics).
template <typename To>
void AddBoxCounts(const BoxCounts& b, To* to) {
  to->n_gt += b.n_gt;
  to->n_tr += b.n_tr;
  to->tp += b.tp;
  to->fn += b.fn;
  to->fp += b.fp;
  to->itp += b.itp;
  to->ifn += b.ifn;
  to->n_igt += b.n_igt;
  to->n_itr += b.n_itr;
}

struct Frame {
  std::vector<const TrackingObject*> gt;        // non-DontCare ground truth, file order
  std::vector<const TrackingObject*> dontcare;  // DontCare regions
  std::vector<int> trackers;                    // indices into Sequence::boxes, file order
  std::vector<int> gt_slot;                     // trajectory slot of each gt box
  std::vector<int> gt_pos;  // position of each gt box in Sequence::traj_start's flat layout
  // Per gt box: ignored (of a class next to the evaluated one, or truncated or occluded more
  // than the options allow), decided in Prepare.
  std::vector<char> gt_ignored;
  // Pairs (gt g, tracker k into `trackers`) with cost 1 - IoU3D <= 1 - min_iou, computed once
  // for all passes; every other pair is gated out.
  std::vector<GatedEdge> allowed;
  // The frame's outcome in the last pass and which of its tracker boxes survived that pass's
  // threshold. A pass whose survivors are the same reuses the outcome (see RunPass). Null before
  // the first pass, and always for a frame without boxes (its outcome is a MODP term of 1): a
  // sequence may have up to a million frames, most of them empty.
  struct Outcome : BoxCounts {
    std::vector<double> overlaps;  // 1 - cost of each matched pair, in the order summed
    double modp = 0;               // the frame's MODP term
    std::vector<int> traj_id;      // per gt box: the matched tracker id, or -1
    std::vector<char> traj_ignored;
    std::vector<int> matched_boxes;  // indices into Sequence::boxes of the matched tracker boxes
  };
  struct Cache {
    std::vector<char> alive;
    Outcome outcome;
  };
  // Owns the cache. A copy (of a frame of a prepared split, PreparedSplit) starts without one: a
  // cache belongs to the passes of one evaluation, and every evaluation starts by clearing it.
  // Every other member of Frame is copied as it is.
  struct CacheSlot : std::unique_ptr<Cache> {
    CacheSlot() = default;
    CacheSlot(const CacheSlot&) : std::unique_ptr<Cache>() {}
    CacheSlot(CacheSlot&&) = default;
    CacheSlot& operator=(CacheSlot&&) = default;
    CacheSlot& operator=(std::unique_ptr<Cache> p) {
      std::unique_ptr<Cache>::operator=(std::move(p));
      return *this;
    }
  };
  CacheSlot cache;
  bool empty() const { return gt.empty() && trackers.empty(); }
};

struct Sequence {
  std::vector<Frame> frames;  // evaluated frames: max(num_frames, last gt frame + 1)
  std::vector<TrackerBox> boxes;
  // Track id -> box indices in frame order, then file order (the order evaluate.py sums in).
  std::vector<std::pair<int, std::vector<int>>> tracks;
  int num_gt_trajectories = 0;  // trajectory slots, by gt id in order of first appearance
  // This sequence's share of Prepared's totals.
  int64_t n_tr_trajectories = 0, seqmap_frames = 0, dropped = 0;
  // Ground-truth trajectories laid out flat: trajectory k's frames are positions
  // [traj_start[k], traj_start[k + 1]).
  std::vector<int> traj_start;
  // The tracks deleted in the last pass and that pass's counts over this sequence: a pass that
  // deletes the same tracks has the same outcome in every frame, hence the same counts.
  std::vector<char> deleted;
  struct Counts : BoxCounts {
    int64_t ids = 0, frag = 0, mt = 0, pt = 0, ml = 0, ignored_trajectories = 0;
  } counts;
  bool has_counts = false;
};

struct Prepared {
  std::vector<Sequence> sequences;
  int64_t n_gt_trajectories = 0;
  int64_t n_tr_trajectories = 0;
  int64_t total_frames = 0;  // sum of seqmap frame counts
  int64_t dropped = 0;
  bool stopped = false;  // EvalOptions::stop said so during a pass
};

// EvalOptions::stop, asked on the first call and every 64th after it.
inline bool ShouldStop(const EvalOptions& options, uint32_t* calls) {
  return options.stop && ((*calls)++ & 63) == 0 && options.stop();
}

// Prepared's totals from its sequences.
void SumTotals(Prepared* p);

// The evaluation's state before its first pass: per sequence its evaluated frames, their ground
// truth (trajectory slots, ignore flags), the tracker boxes and tracks, and each frame's gated
// pairs. InvalidArgument for a negative frame or a track id twice in a frame; kStopped's error
// when EvalOptions::stop said so.
Result<Prepared> Prepare(const std::vector<SequenceData>& input, const EvalOptions& options);

// Per-frame working vectors, kept across the frames of a pass.
struct FrameScratch {
  GatedMunkresWorkspace munkres;
  std::vector<int> chosen;  // the chosen pairs, indices into `edges`
  std::vector<int> t;       // surviving tracker boxes, indices into Frame::trackers
  std::vector<int> local;   // tracker index -> column among the survivors, or -1
  std::vector<GatedEdge> edges;
  std::vector<double> tmpcs;
  std::vector<int> gt_col;
  std::vector<char> ignored_col;
};

// One frame of a compute3rdPartyMetrics pass, with the surviving tracker boxes `alive`: writes
// f.cache->outcome, sets the valid flag of the matched boxes and appends the true positives'
// scores.
void ComputeFrame(Sequence& seq, Frame& f, const std::vector<char>& alive,
                  const EvalOptions& options, std::vector<double>* tp_scores, FrameScratch* s);

// MT / PT / ML, ID switches and fragmentations per ground-truth trajectory of a pass.
// `switches`, when given, receives the flat position of the box of each counted ID switch.
void TrajectoryCounts(const Sequence& seq, const std::vector<int>& traj,
                      const std::vector<char>& traj_ignored, Sequence::Counts* c,
                      std::vector<int>* switches = nullptr);

// One compute3rdPartyMetrics pass. `tp_scores` receives the scores of all true positives.
PassMetrics RunPass(Prepared& p, const EvalOptions& options, double threshold, double recall_point,
                    std::vector<double>* tp_scores);

// Back to the state Prepare left: every box's own score, no valid flags, no reused outcomes.
void ResetPasses(Prepared* p);

// The marks of the final pass Evaluate ran on `p`, prepared from `input`: each non-empty frame
// is computed once more with that pass's surviving boxes and valid flags, which gives the pass's
// own outcome (the matching does not depend on the flags, and the pass already set those of its
// matched boxes).
std::vector<SequenceMarks> MarksOfLastPass(Prepared& p, const std::vector<SequenceData>& input,
                                           const EvalOptions& options);

}  // namespace cdkf::eval::internal
