#include "cdkf/eval/tracking_eval.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <unordered_map>
#include <utility>

#include "cdkf/assoc/munkres.h"
#include "cdkf/geometry/iou.h"

namespace cdkf::eval {

Result<Protocol> ParseProtocol(const std::string& name) {
  for (Protocol p : kReportedProtocols)
    if (name == ProtocolName(p)) return p;
  return Status::InvalidArgument("protocol must be 3d or ab3dmot, got '" + name + "'");
}

namespace {

constexpr double kMaxCost = 1e9;  // cost of a gated-out pair, as in evaluate.py

// Classes loaded for an evaluated class: the class, its neighbouring class, and DontCare.
// evaluate.py tests these as substrings of the lower-cased type.
std::vector<std::string> LoadedClasses(const std::string& cls) {
  std::vector<std::string> classes;
  if (cls.find("car") != std::string::npos) {
    classes = {"car", "van"};
  } else if (cls.find("pedestrian") != std::string::npos) {
    classes = {"pedestrian", "person_sitting"};
  } else {
    classes = {cls};
  }
  classes.push_back("dontcare");
  return classes;
}

bool IsLoaded(const std::vector<std::string>& classes, const std::string& type) {
  for (const auto& c : classes)
    if (type.find(c) != std::string::npos) return true;
  return false;
}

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
bool ShouldStop(const EvalOptions& options, uint32_t* calls) {
  return options.stop && ((*calls)++ & 63) == 0 && options.stop();
}

// Prepared's totals from its sequences.
void SumTotals(Prepared* p) {
  p->n_gt_trajectories = p->n_tr_trajectories = p->total_frames = p->dropped = 0;
  for (const Sequence& seq : p->sequences) {
    p->n_gt_trajectories += seq.num_gt_trajectories;
    p->n_tr_trajectories += seq.n_tr_trajectories;
    p->total_frames += seq.seqmap_frames;
    p->dropped += seq.dropped;
  }
}

// Boxes of these classes are neither counted nor missed when evaluating `cls` (evaluate.py).
// Decided once per box in Prepare: comparing the strings in every pass cost 3 % of the server.
bool IsNeighbourClass(const std::string& cls, const std::string& type) {
  return (cls == "car" && type == "van") || (cls == "pedestrian" && type == "person_sitting");
}

Result<Prepared> Prepare(const std::vector<SequenceData>& input, const EvalOptions& options) {
  const ObjectRules rules(options);
  Prepared p;
  p.sequences.resize(input.size());
  uint32_t calls = 0;  // of ShouldStop
  for (size_t s = 0; s < input.size(); ++s) {
    const SequenceData& in = input[s];
    Sequence& seq = p.sequences[s];
    seq.seqmap_frames = in.num_frames;

    int n_frames = std::max(in.num_frames, 0);
    std::set<int> gt_ids;
    std::vector<const TrackingObject*> gt;
    for (const TrackingObject& o : in.ground_truth) {
      if (!rules.Loaded(o)) continue;
      if (o.frame < 0) {
        return Status::InvalidArgument("sequence " + in.name + ": ground truth frame " +
                                       std::to_string(o.frame) + " is negative");
      }
      gt.push_back(&o);
      n_frames = std::max(n_frames, o.frame + 1);
      if (o.type != "dontcare") gt_ids.insert(o.track_id);
    }
    seq.frames.resize(n_frames);
    std::map<int, int> slot_of_id;
    for (const TrackingObject* o : gt) {
      Frame& f = seq.frames[o->frame];
      if (o->type == "dontcare") {
        f.dontcare.push_back(o);
      } else {
        f.gt.push_back(o);
        f.gt_ignored.push_back(rules.IgnoredGroundTruth(*o) ? 1 : 0);
      }
    }
    std::vector<int> traj_length;
    for (Frame& f : seq.frames)
      for (const TrackingObject* o : f.gt) {
        auto [it, inserted] = slot_of_id.emplace(o->track_id, seq.num_gt_trajectories);
        if (inserted) {
          ++seq.num_gt_trajectories;
          traj_length.push_back(0);
        }
        f.gt_slot.push_back(it->second);
        f.gt_pos.push_back(traj_length[it->second]++);  // offset within the trajectory for now
      }
    seq.traj_start.assign(traj_length.size() + 1, 0);
    for (size_t k = 0; k < traj_length.size(); ++k)
      seq.traj_start[k + 1] = seq.traj_start[k] + traj_length[k];
    for (Frame& f : seq.frames)
      for (size_t r = 0; r < f.gt.size(); ++r) f.gt_pos[r] += seq.traj_start[f.gt_slot[r]];

    // Tracker boxes. Boxes past the last evaluated frame still count in their track's mean
    // score (evaluate.py averages over every loaded frame) but are never matched.
    std::set<std::pair<int, int>> frame_ids;
    std::set<int> tr_ids;
    std::vector<std::pair<int, int>> order;  // (frame, file index) for frame-then-file order
    for (const TrackingObject& o : in.results) {
      if (!rules.Loaded(o)) continue;
      if (o.frame < 0) {
        return Status::InvalidArgument("sequence " + in.name + ": result frame " +
                                       std::to_string(o.frame) + " is negative");
      }
      if (!frame_ids.insert({o.frame, o.track_id}).second) {
        return Status::InvalidArgument(
            "sequence " + in.name + ": track id " + std::to_string(o.track_id) +
            " occurs more than once in frame " + std::to_string(o.frame));
      }
      if (o.type != "dontcare") tr_ids.insert(o.track_id);
      const int index = static_cast<int>(seq.boxes.size());
      seq.boxes.push_back({&o, 0, o.score, false, rules.Neighbour(o),
                           std::abs(o.y1 - o.y2) <= options.min_height, o.track_id, o.score});
      order.push_back({o.frame, index});
    }
    seq.n_tr_trajectories = static_cast<int64_t>(tr_ids.size());
    std::stable_sort(order.begin(), order.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::unordered_map<int, size_t> track_slot;
    for (const auto& [frame, index] : order) {
      const int id = seq.boxes[index].track_id;
      auto [it, inserted] = track_slot.emplace(id, seq.tracks.size());
      if (inserted) seq.tracks.push_back({id, {}});
      seq.tracks[it->second].second.push_back(index);
      seq.boxes[index].track = static_cast<int>(it->second);
      if (frame < n_frames) {
        seq.frames[frame].trackers.push_back(index);
      } else {
        ++seq.dropped;
      }
    }

    const double max_assoc_cost = 1 - options.min_iou;
    std::vector<PreparedBox> gt_boxes, tr_boxes;  // a frame's boxes, each prepared once
    for (Frame& f : seq.frames) {
      if (ShouldStop(options, &calls)) return Status::InvalidArgument(kStopped);
      if (f.gt.empty() || f.trackers.empty()) continue;
      gt_boxes.clear();
      tr_boxes.clear();
      for (const TrackingObject* o : f.gt) gt_boxes.emplace_back(o->box);
      for (int k : f.trackers) tr_boxes.emplace_back(seq.boxes[k].obj->box);
      for (size_t g = 0; g < f.gt.size(); ++g)
        for (size_t k = 0; k < f.trackers.size(); ++k) {
          const double c = 1 - Iou3d(gt_boxes[g], tr_boxes[k]);
          if (c <= max_assoc_cost) {
            f.allowed.push_back({static_cast<int>(g), static_cast<int>(k), c});
          }
        }
    }
  }
  SumTotals(&p);
  return p;
}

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

// MT / PT / ML, ID switches and fragmentations per ground-truth trajectory of a pass.
// `switches`, when given, receives the flat position of the box of each counted ID switch.
void TrajectoryCounts(const Sequence& seq, const std::vector<int>& traj,
                      const std::vector<char>& traj_ignored, Sequence::Counts* c,
                      std::vector<int>* switches = nullptr) {
  for (size_t k = 0; k + 1 < seq.traj_start.size(); ++k) {
    const int* gtr = traj.data() + seq.traj_start[k];
    const char* ign = traj_ignored.data() + seq.traj_start[k];
    const size_t n = static_cast<size_t>(seq.traj_start[k + 1] - seq.traj_start[k]);
    if (std::all_of(ign, ign + n, [](char v) { return v != 0; })) {
      ++c->ignored_trajectories;
      continue;
    }
    if (std::all_of(gtr, gtr + n, [](int id) { return id == -1; })) {
      ++c->ml;
      continue;
    }
    int last_id = gtr[0];
    int64_t tracked = gtr[0] >= 0 ? 1 : 0;
    size_t f = 0;
    for (f = 1; f < n; ++f) {
      if (ign[f]) {
        last_id = -1;
        continue;
      }
      if (last_id != gtr[f] && last_id != -1 && gtr[f] != -1 && gtr[f - 1] != -1) {
        ++c->ids;
        if (switches) switches->push_back(seq.traj_start[k] + static_cast<int>(f));
      }
      if (f < n - 1 && gtr[f - 1] != gtr[f] && last_id != -1 && gtr[f] != -1 && gtr[f + 1] != -1)
        ++c->frag;
      if (gtr[f] != -1) {
        ++tracked;
        last_id = gtr[f];
      }
    }
    // The last frame: Python's loop variable keeps its last value (n - 1).
    if (n > 1) {
      f = n - 1;
      if (gtr[f - 1] != gtr[f] && last_id != -1 && gtr[f] != -1 && !ign[f]) ++c->frag;
    }
    int64_t n_ign = 0;
    for (size_t i = 0; i < n; ++i) n_ign += ign[i];
    const double ratio = static_cast<double>(tracked) / static_cast<double>(n - n_ign);
    if (ratio > 0.8) {
      ++c->mt;
    } else if (ratio < 0.2) {
      ++c->ml;
    } else {
      ++c->pt;
    }
  }
}

// One compute3rdPartyMetrics pass. `tp_scores` receives the scores of all true positives.
PassMetrics RunPass(Prepared& p, const EvalOptions& options, double threshold, double recall_point,
                    std::vector<double>* tp_scores) {
  PassMetrics m;
  m.threshold = threshold;
  m.recall_point = recall_point;
  m.n_gt_trajectories = p.n_gt_trajectories;
  m.n_tr_trajectories = p.n_tr_trajectories;
  double total_cost = 0;
  double modp_sum = 0;
  int64_t ignored_trajectories = 0;
  int64_t mt = 0, pt = 0, ml = 0;

  FrameScratch scratch;
  std::vector<char> alive, deleted;
  std::vector<int> traj;           // per gt box in the flat layout: the matched tracker id or -1
  std::vector<char> traj_ignored;  // and whether it is ignored
  uint32_t calls = 0;              // of ShouldStop
  for (Sequence& seq : p.sequences) {
    // Replace every box's score by its track's mean score; drop tracks below the threshold.
    deleted.assign(seq.tracks.size(), 0);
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
    if (reuse && seq.has_counts && deleted == seq.deleted) {
      // The same tracks as in the last pass: every frame keeps its outcome (see below), so the
      // counts are the last pass's; the sums are re-added frame by frame in the same order.
      for (const Frame& f : seq.frames) {
        if (!f.cache) {  // no boxes
          modp_sum += 1.0;
          continue;
        }
        for (double v : f.cache->outcome.overlaps) total_cost += v;
        modp_sum += f.cache->outcome.modp;
      }
    } else {
      Sequence::Counts c;
      traj.assign(seq.traj_start.back(), -1);
      traj_ignored.assign(seq.traj_start.back(), 0);
      for (Frame& f : seq.frames) {
        if (ShouldStop(options, &calls)) {
          p.stopped = true;
          return m;
        }
        // A frame's outcome depends only on which of its tracker boxes survive the threshold
        // and on their valid flags. When the survivors are those of the previous pass, the same
        // pairs are matched, so the valid flags (set by that pass, or cleared and set again by
        // the same matches) are the same too, and the outcome is reused. The first pass, which
        // collects the true positives' scores, always computes.
        if (f.empty()) {  // what ComputeFrame gives a frame without boxes
          modp_sum += 1.0;
          continue;
        }
        alive.assign(f.trackers.size(), 0);
        for (size_t k = 0; k < f.trackers.size(); ++k)
          alive[k] = deleted[seq.boxes[f.trackers[k]].track] ? 0 : 1;
        if (!reuse || !f.cache || alive != f.cache->alive) {
          ComputeFrame(seq, f, alive, options, tp_scores, &scratch);
          f.cache->alive = alive;
        }
        const Frame::Outcome& o = f.cache->outcome;
        AddBoxCounts(o, &c);
        for (double v : o.overlaps) total_cost += v;
        modp_sum += o.modp;
        for (size_t r = 0; r < f.gt.size(); ++r) {
          traj[f.gt_pos[r]] = o.traj_id[r];
          traj_ignored[f.gt_pos[r]] = o.traj_ignored[r];
        }
        for (int i : o.matched_boxes) seq.boxes[i].valid = true;
      }
      TrajectoryCounts(seq, traj, traj_ignored, &c);
      seq.counts = c;
      seq.deleted = deleted;
      seq.has_counts = true;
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

}  // namespace

ObjectRules::ObjectRules(const EvalOptions& options)
    : loaded_classes_(LoadedClasses(options.object_class)),
      object_class_(options.object_class),
      max_truncation_(options.max_truncation),
      max_occlusion_(options.max_occlusion) {}

bool ObjectRules::Loaded(const TrackingObject& o) const {
  if (!IsLoaded(loaded_classes_, o.type)) return false;
  return o.track_id != -1 || o.type == "dontcare";
}

bool ObjectRules::Neighbour(const TrackingObject& o) const {
  return IsNeighbourClass(object_class_, o.type);
}

bool ObjectRules::IgnoredGroundTruth(const TrackingObject& o) const {
  return o.occlusion > max_occlusion_ || o.truncation > max_truncation_ || Neighbour(o);
}

void RecallThresholds(std::vector<double> scores, int64_t num_gt, int num_sample_points,
                      std::vector<double>* thresholds, std::vector<double>* recalls) {
  thresholds->clear();
  recalls->clear();
  std::sort(scores.begin(), scores.end(), std::greater<double>());
  const double n = static_cast<double>(num_gt);
  const size_t count = scores.size();
  double current_recall = 0;
  for (size_t i = 0; i < count; ++i) {
    const double l_recall = static_cast<double>(i + 1) / n;
    const double r_recall = i + 1 < count ? static_cast<double>(i + 2) / n : l_recall;
    if ((r_recall - current_recall) < (current_recall - l_recall) && i + 1 < count) continue;
    thresholds->push_back(scores[i]);
    recalls->push_back(current_recall);
    current_recall += 1 / (num_sample_points - 1.0);
  }
  if (!thresholds->empty()) {  // the recall-0 point is dropped
    thresholds->erase(thresholds->begin());
    recalls->erase(recalls->begin());
  }
}

Status CheckEvalOptions(const EvalOptions& options) {
  if (!(options.min_iou > 0 && options.min_iou <= 1)) {
    return Status::InvalidArgument("iou threshold must be in (0, 1], got " +
                                   std::to_string(options.min_iou));
  }
  if (options.num_sample_points < 2) {
    return Status::InvalidArgument("num_sample_points must be at least 2");
  }
  if (options.object_class != "car" && options.object_class != "pedestrian" &&
      options.object_class != "cyclist") {
    return Status::InvalidArgument("unknown object class '" + options.object_class +
                                   "' (expected car, pedestrian or cyclist)");
  }
  return Status::Ok();
}

namespace {

// Back to the state Prepare left: every box's own score, no valid flags, no reused outcomes.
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

// The first pass, the recall sweep and the final pass on prepared (or reset) data.
EvalSummary Evaluate(Prepared& p, const EvalOptions& options) {
  EvalSummary out;
  out.dropped_result_boxes = p.dropped;
  std::vector<double> scores;
  const PassMetrics first = RunPass(p, options, -10000, 1.0, &scores);
  if (p.stopped) return out;
  out.num_gt = first.tp + first.fn;

  std::vector<double> thresholds, recalls;
  RecallThresholds(scores, out.num_gt, options.num_sample_points, &thresholds, &recalls);
  double best_mota = 0, best_threshold = -10000;
  double smota_sum = 0, mota_sum = 0, motp_sum = 0;
  for (size_t i = 0; i < thresholds.size(); ++i) {
    PassMetrics m = RunPass(p, options, thresholds[i], recalls[i], nullptr);
    if (p.stopped) return out;
    smota_sum += m.smota;
    mota_sum += m.mota;
    motp_sum += m.motp;
    if (m.mota > best_mota) {
      best_mota = m.mota;
      best_threshold = thresholds[i];
    }
    out.sweep.push_back(m);
  }
  const double denom = options.num_sample_points - 1.0;
  out.samota = smota_sum / denom;
  out.amota = mota_sum / denom;
  out.amotp = motp_sum / denom;
  out.best = RunPass(p, options, best_threshold, 1.0, nullptr);
  return out;
}

// The marks of the final pass Evaluate ran on `p`, prepared from `input`: each non-empty frame
// is computed once more with that pass's surviving boxes and valid flags, which gives the pass's
// own outcome (the matching does not depend on the flags, and the pass already set those of its
// matched boxes).
std::vector<SequenceMarks> MarksOfLastPass(Prepared& p, const std::vector<SequenceData>& input,
                                           const EvalOptions& options) {
  std::vector<SequenceMarks> out(input.size());
  FrameScratch scratch;
  std::vector<char> alive;
  std::vector<int> traj, switches;
  std::vector<char> traj_ignored;
  for (size_t s = 0; s < input.size(); ++s) {
    const SequenceData& in = input[s];
    Sequence& seq = p.sequences[s];
    SequenceMarks& m = out[s];
    m.results.assign(in.results.size(), BoxMark::kNotEvaluated);
    m.matched_gt.assign(in.results.size(), -1);
    m.id_switch.assign(in.results.size(), 0);
    m.ground_truth.assign(in.ground_truth.size(), BoxMark::kNotEvaluated);
    m.matched_track.assign(in.ground_truth.size(), -1);
    auto result_index = [&](int box) {
      return static_cast<size_t>(seq.boxes[box].obj - in.results.data());
    };
    auto gt_index = [&](const TrackingObject* o) {
      return static_cast<size_t>(o - in.ground_truth.data());
    };
    traj.assign(seq.traj_start.back(), -1);
    traj_ignored.assign(seq.traj_start.back(), 0);
    std::vector<int> box_at(seq.traj_start.back(), -1);  // flat gt position -> matched box
    std::vector<const TrackingObject*> gt_at(seq.traj_start.back(), nullptr);
    for (Frame& f : seq.frames) {
      for (size_t r = 0; r < f.gt.size(); ++r) gt_at[f.gt_pos[r]] = f.gt[r];
      if (f.empty()) continue;
      alive.assign(f.trackers.size(), 0);
      for (size_t k = 0; k < f.trackers.size(); ++k) {
        const bool survives = !seq.deleted[seq.boxes[f.trackers[k]].track];
        alive[k] = survives ? 1 : 0;
        if (!survives) m.results[result_index(f.trackers[k])] = BoxMark::kBelowThreshold;
      }
      ComputeFrame(seq, f, alive, options, nullptr, &scratch);
      f.cache->alive = alive;
      std::vector<char> matched_col(scratch.t.size(), 0);
      for (size_t r = 0; r < f.gt.size(); ++r) {
        const bool ignored = f.gt_ignored[r] != 0;
        const int col = scratch.gt_col[r];
        const size_t g = gt_index(f.gt[r]);
        traj[f.gt_pos[r]] = col >= 0 ? seq.boxes[f.trackers[scratch.t[col]]].track_id : -1;
        traj_ignored[f.gt_pos[r]] = ignored ? 1 : 0;
        if (col < 0) {
          m.ground_truth[g] = ignored ? BoxMark::kIgnored : BoxMark::kMissed;
          continue;
        }
        matched_col[col] = 1;
        const int box = f.trackers[scratch.t[col]];
        box_at[f.gt_pos[r]] = box;
        m.ground_truth[g] = ignored ? BoxMark::kIgnored : BoxMark::kTruePositive;
        m.matched_track[g] = seq.boxes[box].track_id;
        m.results[result_index(box)] = ignored ? BoxMark::kIgnored : BoxMark::kTruePositive;
        m.matched_gt[result_index(box)] = f.gt[r]->track_id;
      }
      for (size_t col = 0; col < scratch.t.size(); ++col) {
        if (matched_col[col]) continue;
        m.results[result_index(f.trackers[scratch.t[col]])] =
            scratch.ignored_col[col] ? BoxMark::kIgnored : BoxMark::kFalsePositive;
      }
    }
    Sequence::Counts counts;
    switches.clear();
    TrajectoryCounts(seq, traj, traj_ignored, &counts, &switches);
    for (int pos : switches) m.id_switch[result_index(box_at[pos])] = 1;
  }
  return out;
}

}  // namespace

Result<MarkedEvaluation> EvaluateWithMarks(const std::vector<SequenceData>& sequences,
                                           const EvalOptions& options) {
  CDKF_RETURN_IF_ERROR(CheckEvalOptions(options));
  CDKF_ASSIGN_OR_RETURN(Prepared prepared, Prepare(sequences, options));
  MarkedEvaluation out;
  out.summary = Evaluate(prepared, options);
  if (prepared.stopped) return Status::InvalidArgument(kStopped);
  out.sequences = MarksOfLastPass(prepared, sequences, options);
  return out;
}

Result<EvalSummary> EvaluateTracking(const std::vector<SequenceData>& sequences,
                                     const EvalOptions& options) {
  CDKF_RETURN_IF_ERROR(CheckEvalOptions(options));
  CDKF_ASSIGN_OR_RETURN(Prepared prepared, Prepare(sequences, options));
  EvalSummary summary = Evaluate(prepared, options);
  if (prepared.stopped) return Status::InvalidArgument(kStopped);
  return summary;
}

struct PreparedSplit::Impl {
  Prepared prepared;
  EvalOptions options;
};

PreparedSplit::PreparedSplit(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
PreparedSplit::PreparedSplit(const PreparedSplit& o) : impl_(std::make_unique<Impl>(*o.impl_)) {}
PreparedSplit::PreparedSplit(PreparedSplit&&) noexcept = default;
PreparedSplit& PreparedSplit::operator=(PreparedSplit&&) noexcept = default;
PreparedSplit::~PreparedSplit() = default;

Result<PreparedSplit> PrepareSplit(const std::vector<SequenceData>& sequences,
                                   const EvalOptions& options) {
  CDKF_RETURN_IF_ERROR(CheckEvalOptions(options));
  CDKF_ASSIGN_OR_RETURN(Prepared prepared, Prepare(sequences, options));
  auto impl = std::make_unique<PreparedSplit::Impl>();
  impl->prepared = std::move(prepared);
  impl->options = options;
  return PreparedSplit(std::move(impl));
}

SplitEvaluation EvaluatePrepared(PreparedSplit& split, Protocol protocol) {
  Prepared& p = split.impl_->prepared;
  EvalOptions opt = split.impl_->options;
  opt.protocol = protocol;
  SplitEvaluation e;
  ResetPasses(&p);  // passes change the boxes' scores and flags: each evaluation starts afresh
  p.stopped = false;
  e.overall = Evaluate(p, opt);
  e.stopped = p.stopped;
  if (e.stopped) return e;
  if (p.sequences.size() == 1) {
    // The sequence alone is the same evaluation from the same state (Prepare's totals are its
    // own, and ResetPasses ran): the same numbers, not evaluated twice.
    e.per_sequence.push_back(e.overall);
    return e;
  }
  for (Sequence& seq : p.sequences) {
    Prepared one;  // the sequence alone, moved in and back (a sequence can be large)
    one.sequences.push_back(std::move(seq));
    SumTotals(&one);
    ResetPasses(&one);
    e.per_sequence.push_back(Evaluate(one, opt));
    seq = std::move(one.sequences.front());
    if (one.stopped) {
      e.stopped = true;
      return e;
    }
  }
  return e;
}

Result<std::vector<SplitEvaluation>> EvaluateSplit(const std::vector<SequenceData>& sequences,
                                                   const EvalOptions& options,
                                                   const std::vector<Protocol>& protocols) {
  CDKF_ASSIGN_OR_RETURN(PreparedSplit prepared, PrepareSplit(sequences, options));
  std::vector<SplitEvaluation> out;
  for (Protocol protocol : protocols) {
    out.push_back(EvaluatePrepared(prepared, protocol));
    if (out.back().stopped) return Status::InvalidArgument(kStopped);
  }
  return out;
}

}  // namespace cdkf::eval
