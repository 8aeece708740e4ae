// One pass of the evaluation at a score threshold, and one frame of it
// (tracking_eval_internal.h).
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "cdkf/geometry/iou.h"
#include "eval/tracking_eval_internal.h"

namespace cdkf::eval::internal {
namespace {

constexpr double kMaxCost = 1e9;  // cost of a gated-out pair, as in evaluate.py

}  // namespace

void ComputeFrame(Sequence& seq, Frame& f, const std::vector<char>& alive,
                  const EvalOptions& options, std::vector<double>* tp_scores, FrameScratch* s) {
  const bool shipped = options.protocol == Protocol::kAb3dmot;
  if (!f.cache) f.cache = std::make_unique<Frame::Cache>();
  Frame::Outcome& o = f.cache->outcome;
  std::vector<int>& t = s->t;
  t.clear();
  s->local.assign(f.trackers.size(), -1);
  for (size_t k = 0; k < f.trackers.size(); ++k)
    if (alive[k]) {
      s->local[k] = static_cast<int>(t.size());
      t.push_back(static_cast<int>(k));
    }
  const auto& g = f.gt;
  o.n_tr = static_cast<int64_t>(t.size());
  o.traj_id.assign(g.size(), -1);
  o.traj_ignored.assign(g.size(), 0);
  o.overlaps.clear();
  o.matched_boxes.clear();
  s->edges.clear();
  for (const GatedEdge& e : f.allowed)
    if (s->local[e.col] >= 0) s->edges.push_back({e.row, s->local[e.col], e.cost});

  // evaluate.py runs Munkres on the whole matrix (gated pairs cost 1e9) and gets
  // min(|g|, |t|) pairs, the gated ones counted as false negatives. Only the allowed pairs
  // matter, so each connected group of them is solved on its own (GatedMunkresAssignment).
  GatedMunkresAssignment(static_cast<int>(g.size()), static_cast<int>(t.size()), s->edges, kMaxCost,
                         &s->munkres, &s->chosen);
  const std::vector<int>& chosen = s->chosen;
  const int64_t n_assoc = static_cast<int64_t>(std::min(g.size(), t.size()));
  const int64_t n_gated = n_assoc - static_cast<int64_t>(chosen.size());

  int64_t tmptp = 0;
  double tmpc = 0;
  s->tmpcs.assign(g.size(), 0.0);
  s->gt_col.assign(g.size(), -1);  // matched surviving tracker column, -1 if none
  for (int k : chosen) {
    const GatedEdge& a = s->edges[k];
    const double c = a.cost;
    const int index = f.trackers[t[a.col]];
    TrackerBox& box = seq.boxes[index];
    s->gt_col[a.row] = a.col;
    box.valid = true;
    o.matched_boxes.push_back(index);
    o.overlaps.push_back(1 - c);
    tmpc += 1 - c;
    s->tmpcs[a.row] = 1 - c;
    o.traj_id[a.row] = box.track_id;
    ++tmptp;
    if (tp_scores) tp_scores->push_back(box.score);
  }
  o.tp = tmptp;

  // Tracker boxes of a neighbouring class, too short in 2D, or inside a DontCare region are
  // ignored, unless they were ever matched (the sticky flag).
  int64_t nignoredtracker = 0;
  s->ignored_col.assign(t.size(), 0);
  for (size_t col = 0; col < t.size(); ++col) {
    const TrackerBox& box = seq.boxes[f.trackers[t[col]]];
    if ((box.neighbour || (shipped && box.short_2d)) && !box.valid) {
      ++nignoredtracker;
      s->ignored_col[col] = 1;
      continue;
    }
    if (!shipped) continue;
    const TrackingObject& tt = *box.obj;
    for (const TrackingObject* d : f.dontcare) {
      const double overlap =
          ImageBoxOverlap(tt.x1, tt.y1, tt.x2, tt.y2, d->x1, d->y1, d->x2, d->y2, true);
      if (overlap > 0.5 && !box.valid) {
        ++nignoredtracker;
        s->ignored_col[col] = 1;
        break;
      }
    }
  }

  // Ground truth that is truncated, occluded or of a neighbouring class is ignored.
  int64_t ignoredfn = 0, nignoredtp = 0, nignoredpairs = 0;
  for (size_t r = 0; r < g.size(); ++r) {
    if (!f.gt_ignored[r]) continue;
    o.traj_ignored[r] = 1;
    if (s->gt_col[r] < 0) {
      ++ignoredfn;
    } else {
      ++nignoredtp;
      if (s->ignored_col[s->gt_col[r]]) ++nignoredpairs;
      tmpc -= s->tmpcs[r];
    }
  }

  tmptp -= nignoredtp;
  o.itp = nignoredtp;
  o.n_gt = static_cast<int64_t>(g.size()) - (ignoredfn + nignoredtp);
  o.n_igt = ignoredfn + nignoredtp;
  o.n_itr = nignoredtracker;
  const int64_t unassigned = static_cast<int64_t>(g.size()) - n_assoc - ignoredfn;
  o.fn = n_gated + unassigned;
  o.ifn = ignoredfn;
  o.fp = static_cast<int64_t>(t.size()) - tmptp - nignoredtracker - nignoredtp + nignoredpairs;
  o.modp = tmptp != 0 ? tmpc / static_cast<double>(tmptp) : 1.0;
}

namespace {

// One sequence's share of a pass: its tracks' mean scores and the deleted tracks, then (unless
// the last pass's outcome is reused) every frame's outcome into its cache and the sequence's
// counts. The floating-point sums are not touched here: RunPass adds them in sequence and frame
// order afterwards, so they are the serial loop's bit for bit whichever thread ran this.
// Returns false once options.stop asks to stop.
bool PassSequence(Sequence& seq, const EvalOptions& options, double threshold,
                  std::vector<double>* tp_scores, uint32_t* calls) {
  // Replace every box's score by its track's mean score; drop tracks below the threshold.
  std::vector<char> deleted(seq.tracks.size(), 0);
  for (size_t k = 0; k < seq.tracks.size(); ++k) {
    const std::vector<int>& indices = seq.tracks[k].second;
    double sum = 0;
    for (int i : indices) {
      const double s = options.reaverage_scores ? seq.boxes[i].score : seq.boxes[i].own_score;
      sum += s;
    }
    const double mean = sum / static_cast<double>(indices.size());
    for (int i : indices) seq.boxes[i].score = mean;
    deleted[k] = mean < threshold;
  }
  if (!options.sticky_valid)
    for (TrackerBox& b : seq.boxes) b.valid = false;

  const bool reuse = tp_scores == nullptr && options.reuse_frames;
  // The same tracks as in the last pass: every frame keeps its outcome (see below), so the
  // counts are the last pass's.
  if (reuse && seq.has_counts && deleted == seq.deleted) return true;
  FrameScratch scratch;
  std::vector<char> alive;
  Sequence::Counts c;
  std::vector<int> traj(seq.traj_start.back(), -1);  // per gt box: the matched tracker id or -1
  std::vector<char> traj_ignored(seq.traj_start.back(), 0);  // and whether it is ignored
  for (Frame& f : seq.frames) {
    if (ShouldStop(options, calls)) return false;
    // A frame's outcome depends only on which of its tracker boxes survive the threshold and on
    // their valid flags. When the survivors are those of the previous pass, the same pairs are
    // matched, so the valid flags (set by that pass, or cleared and set again by the same
    // matches) are the same too, and the outcome is reused. The first pass, which collects the
    // true positives' scores, always computes.
    if (f.empty()) continue;  // no outcome: RunPass counts it as ComputeFrame would (modp 1)
    alive.assign(f.trackers.size(), 0);
    for (size_t k = 0; k < f.trackers.size(); ++k)
      alive[k] = deleted[seq.boxes[f.trackers[k]].track] ? 0 : 1;
    if (!reuse || !f.cache || alive != f.cache->alive) {
      ComputeFrame(seq, f, alive, options, tp_scores, &scratch);
      f.cache->alive = alive;
    }
    const Frame::Outcome& o = f.cache->outcome;
    AddBoxCounts(o, &c);
    for (size_t r = 0; r < f.gt.size(); ++r) {
      traj[f.gt_pos[r]] = o.traj_id[r];
      traj_ignored[f.gt_pos[r]] = o.traj_ignored[r];
    }
    for (int i : o.matched_boxes) seq.boxes[i].valid = true;
  }
  TrajectoryCounts(seq, traj, traj_ignored, &c);
  seq.counts = c;
  seq.deleted = std::move(deleted);
  seq.has_counts = true;
  return true;
}

}  // namespace

PassMetrics RunPass(Prepared& p, const EvalOptions& options, double threshold, double recall_point,
                    std::vector<double>* tp_scores) {
  PassMetrics m;
  m.threshold = threshold;
  m.recall_point = recall_point;
  m.n_gt_trajectories = p.n_gt_trajectories;
  m.n_tr_trajectories = p.n_tr_trajectories;
  const size_t n = p.sequences.size();
  if (!options.parallel_for) {
    uint32_t calls = 0;  // of ShouldStop, over the whole pass
    for (Sequence& seq : p.sequences) {
      if (!PassSequence(seq, options, threshold, tp_scores, &calls)) {
        p.stopped = true;
        return m;
      }
    }
  } else {
    // Each sequence on its own (its own stop counter and true-positive scores), joined in order.
    std::vector<std::vector<double>> scores(tp_scores ? n : 0);
    std::vector<char> done(n, 0);
    options.parallel_for(n, [&](size_t q) {
      uint32_t calls = 0;
      done[q] = PassSequence(p.sequences[q], options, threshold, tp_scores ? &scores[q] : nullptr,
                             &calls);
    });
    for (size_t q = 0; q < n; ++q) {
      if (!done[q]) {
        p.stopped = true;
        return m;
      }
    }
    if (tp_scores)
      for (const std::vector<double>& s : scores)
        tp_scores->insert(tp_scores->end(), s.begin(), s.end());
  }
  double total_cost = 0;
  double modp_sum = 0;
  int64_t ignored_trajectories = 0;
  int64_t mt = 0, pt = 0, ml = 0;
  for (const Sequence& seq : p.sequences) {
    // The sums frame by frame, in order (a frame without boxes has no outcome and modp 1).
    for (const Frame& f : seq.frames) {
      if (f.empty() || !f.cache) {
        modp_sum += 1.0;
        continue;
      }
      for (double v : f.cache->outcome.overlaps) total_cost += v;
      modp_sum += f.cache->outcome.modp;
    }
    const Sequence::Counts& c = seq.counts;
    AddBoxCounts(c, &m);
    m.ids += c.ids;
    m.frag += c.frag;
    mt += c.mt;
    pt += c.pt;
    ml += c.ml;
    ignored_trajectories += c.ignored_trajectories;
  }

  const int64_t n_traj = p.n_gt_trajectories - ignored_trajectories;
  if (n_traj != 0) {
    m.mt = static_cast<double>(mt) / static_cast<double>(n_traj);
    m.pt = static_cast<double>(pt) / static_cast<double>(n_traj);
    m.ml = static_cast<double>(ml) / static_cast<double>(n_traj);
  }
  const double tp = static_cast<double>(m.tp), fp = static_cast<double>(m.fp);
  const double fn = static_cast<double>(m.fn), n_gt = static_cast<double>(m.n_gt);
  if (m.fp + m.tp != 0 && m.tp + m.fn != 0) {
    m.recall = tp / (tp + fn);
    m.precision = tp / (fp + tp);
  }
  if (m.recall + m.precision != 0) {
    m.f1 = 2. * (m.precision * m.recall) / (m.precision + m.recall);
  }
  if (p.total_frames != 0) {
    m.far = fp / static_cast<double>(p.total_frames);
    m.modp = modp_sum / static_cast<double>(p.total_frames);
  }
  if (m.n_gt == 0) {
    m.mota = m.moda = m.smota = m.motal = -std::numeric_limits<double>::infinity();
  } else {
    const double errors = static_cast<double>(m.fn + m.fp + m.ids);
    m.mota = 1 - errors / n_gt;
    m.moda = 1 - static_cast<double>(m.fn + m.fp) / n_gt;
    m.smota = std::min(
        1.0, std::max(0.0, 1 - (errors - (1 - recall_point) * n_gt) / (recall_point * n_gt)));
    m.motal = m.ids == 0 ? m.mota : 1 - (fn + fp + std::log10(static_cast<double>(m.ids))) / n_gt;
  }
  m.motp = m.tp == 0 ? 0 : total_cost / tp;
  return m;
}

void ResetPasses(Prepared* p) {
  for (Sequence& seq : p->sequences) {
    for (TrackerBox& b : seq.boxes) {
      b.score = b.own_score;
      b.valid = false;
    }
    for (Frame& f : seq.frames) f.cache.reset();
    seq.deleted.clear();
    seq.has_counts = false;
  }
}

}  // namespace cdkf::eval::internal
