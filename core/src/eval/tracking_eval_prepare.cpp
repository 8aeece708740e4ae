// The evaluation's preparation (tracking_eval_internal.h) and the object rules it applies
// (ObjectRules, tracking_eval.h).
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <unordered_map>

#include "cdkf/geometry/iou.h"
#include "eval/tracking_eval_internal.h"

namespace cdkf::eval {
namespace {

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

// Boxes of these classes are neither counted nor missed when evaluating `cls` (evaluate.py).
// Decided once per box in Prepare, not by comparing the strings in every pass
// (benchmarks/README.md, "Core, evaluation and storage: measurements behind the design").
bool IsNeighbourClass(const std::string& cls, const std::string& type) {
  return (cls == "car" && type == "van") || (cls == "pedestrian" && type == "person_sitting");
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

namespace internal {

void SumTotals(Prepared* p) {
  p->n_gt_trajectories = p->n_tr_trajectories = p->total_frames = p->dropped = 0;
  for (const Sequence& seq : p->sequences) {
    p->n_gt_trajectories += seq.num_gt_trajectories;
    p->n_tr_trajectories += seq.n_tr_trajectories;
    p->total_frames += seq.seqmap_frames;
    p->dropped += seq.dropped;
  }
}

Result<Prepared> Prepare(const std::vector<SequenceData>& input, const EvalOptions& options) {
  const ObjectRules rules(options);
  Prepared p;
  p.sequences.resize(input.size());
  // One sequence (they are independent); the first error in the input's order is returned.
  auto prepare = [&](size_t s, uint32_t* calls) -> Status {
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
      if (ShouldStop(options, calls)) return Status::InvalidArgument(kStopped);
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
    return Status::Ok();
  };
  if (!options.parallel_for) {
    uint32_t calls = 0;  // of ShouldStop, over every sequence
    for (size_t s = 0; s < input.size(); ++s) CDKF_RETURN_IF_ERROR(prepare(s, &calls));
  } else {
    std::vector<Status> status(input.size(), Status::Ok());
    options.parallel_for(input.size(), [&](size_t s) {
      uint32_t calls = 0;
      status[s] = prepare(s, &calls);
    });
    for (const Status& st : status) CDKF_RETURN_IF_ERROR(st);
  }
  SumTotals(&p);
  return p;
}

}  // namespace internal
}  // namespace cdkf::eval
