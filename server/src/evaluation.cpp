#include "cdkf/server/evaluation.h"

#include <future>
#include <nlohmann/json.hpp>

#include "cdkf/assoc/hungarian.h"
#include "cdkf/dataset/eval_json.h"
#include "cdkf/eval/trackeval.h"
#include "cdkf/geometry/iou.h"

namespace cdkf::server {

FrameCounts CountFrame(const std::vector<tracker::TrackOutput>& tracks,
                       const std::vector<eval::TrackingObject>& gt, double min_iou,
                       std::map<int, int>* last_match) {
  FrameCounts c;
  std::vector<const eval::TrackingObject*> g;
  for (const auto& o : gt)
    if (o.type != "dontcare") g.push_back(&o);
  const int ng = static_cast<int>(g.size()), nt = static_cast<int>(tracks.size());
  std::vector<int> matched_track(ng, -1);
  if (ng > 0 && nt > 0) {
    std::vector<PreparedBox> tb;  // each track box prepared once for all its pairs
    tb.reserve(tracks.size());
    for (const auto& t : tracks) tb.emplace_back(t.box);
    Eigen::MatrixXd cost(ng, nt);
    for (int i = 0; i < ng; ++i) {
      const PreparedBox gb(g[i]->box);
      for (int j = 0; j < nt; ++j) cost(i, j) = 1 - Iou3d(gb, tb[j]);
    }
    for (const Assignment& a : LinearSumAssignment(cost))
      if (1 - cost(a.row, a.col) >= min_iou) matched_track[a.row] = a.col;
  }
  for (int i = 0; i < ng; ++i) {
    if (matched_track[i] < 0) {
      ++c.fn;
      continue;
    }
    ++c.tp;
    const int id = tracks[matched_track[i]].id;
    auto it = last_match->find(g[i]->track_id);
    if (it != last_match->end() && it->second != id) ++c.ids;
    (*last_match)[g[i]->track_id] = id;
  }
  c.fp = nt - c.tp;
  return c;
}

Result<std::string> EvaluationJson(const std::vector<eval::SequenceData>& all, double iou,
                                   const std::set<std::string>& labelled,
                                   const nlohmann::json& input, std::function<bool()> stop) {
  std::vector<eval::SequenceData> sequences;
  nlohmann::json unlabelled = nlohmann::json::array();
  for (const eval::SequenceData& s : all) {
    if (labelled.count(s.name)) {
      sequences.push_back(s);
    } else {
      unlabelled.push_back(s.name);
    }
  }
  if (sequences.empty()) {
    nlohmann::json doc = {
        {"evaluated", false},
        {"not_evaluated", "no frame of the run has ground truth: submitted without --labels"},
        {"iou", iou},
        {"overall", nlohmann::json::object()},
        {"per_sequence", nlohmann::json::object()},
        {"not_evaluated_sequences", unlabelled}};
    if (!input.is_null()) doc["input"] = input;
    return doc.dump();
  }
  // The classes: each one the tracks have (a track keeps its class: tracker::PerClassPipeline)
  // and the labels have a box of; car when the tracks have none. cdkf report chooses the same.
  const std::vector<std::string> classes = dataset::ClassesToEvaluate(sequences);
  std::vector<nlohmann::json> docs;
  for (const std::string& c : classes) {
    eval::EvalOptions opt;
    opt.min_iou = iou;
    opt.object_class = c;
    opt.stop = stop;  // called from both threads below: it must be thread-safe
    // Prepared once (the frames' IoUs), then the two protocols, independent evaluations, run on
    // a copy each: the ab3dmot one on a second thread, so that ending a run takes about half as
    // long on an otherwise idle core.
    CDKF_ASSIGN_OR_RETURN(eval::PreparedSplit prepared, eval::PrepareSplit(sequences, opt));
    static_assert(eval::kReportedProtocols[0] == eval::Protocol::k3d &&
                  eval::kReportedProtocols[1] == eval::Protocol::kAb3dmot);
    eval::PreparedSplit copy = prepared;
    std::future<eval::SplitEvaluation> ab3dmot = std::async(std::launch::async, [&copy] {
      return eval::EvaluatePrepared(copy, eval::Protocol::kAb3dmot);
    });
    std::vector<eval::SplitEvaluation> by_protocol;
    by_protocol.push_back(eval::EvaluatePrepared(prepared, eval::Protocol::k3d));
    // TrackEval's HOTA and identity (no protocol, no iou: the same in both protocols' blocks),
    // on this thread while the ab3dmot protocol finishes on the other.
    eval::TrackEvalOptions te;
    te.object_class = c;
    te.clear = false;
    Result<eval::TrackEvalSplit> trackeval = eval::TrackEvalSplit();
    if (!by_protocol[0].stopped) trackeval = eval::EvaluateTrackEval(sequences, te);
    by_protocol.push_back(ab3dmot.get());
    for (const eval::SplitEvaluation& e : by_protocol) {
      if (e.stopped) return Status::InvalidArgument(eval::kStopped);
    }
    if (!trackeval.ok()) return trackeval.status();
    if (stop && stop()) return Status::InvalidArgument(eval::kStopped);
    docs.push_back(dataset::EvaluationDocument(sequences, by_protocol, iou, &*trackeval));
  }
  nlohmann::json doc = dataset::ClassesDocument(classes, std::move(docs));
  doc["evaluated"] = true;
  if (!unlabelled.empty()) doc["not_evaluated_sequences"] = unlabelled;
  if (!input.is_null()) doc["input"] = input;
  return doc.dump();
}

}  // namespace cdkf::server
