#include "cdkf/server/tracking_service.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>
#include <tuple>
#include <cstdio>
#include <cstdlib>
#include <future>

#include <nlohmann/json.hpp>

#include "cdkf/assoc/hungarian.h"
#include "cdkf/dataset/config.h"
#include "cdkf/dataset/eval_json.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/server/frame_codec.h"
#include "cdkf/geometry/iou.h"

namespace cdkf::server {

// One run in memory: its pipeline (one per sequence, ids carried across sequences), the inputs
// the final evaluation needs, and the batch counters. `mu` guards the tracking state, `commit_mu`
// the commit state (a batch commits while the next one is tracked).
struct TrackingService::Run {
  std::mutex mu;
  int64_t id = 0;
  RunSpec spec;
  tracker::CdkfParams params;
  std::unique_ptr<tracker::CdkfPipeline> pipeline;
  std::string sequence;  // sequence of the pipeline
  int last_frame = -1;   // last frame tracked in that sequence
  std::set<std::string> finished_sequences;
  int next_track_id = 1;
  int64_t next_batch = 0;        // the next batch to track
  std::mutex commit_mu;
  int64_t batches_committed = 0;
  int64_t frames_committed = 0;  // frames of the run in the database
  bool failed = false;           // a commit failed: the tracker is ahead of the database
  std::string failure;           // that commit's error
  std::string committed_sequence;  // the last committed frame ("" and -1 when none)
  int committed_frame = -1;
  bool ended = false;              // completed or aborted
  std::chrono::steady_clock::time_point last_activity = std::chrono::steady_clock::now();
  std::map<int, int> last_match;  // per-frame ID-switch state of the current sequence
  std::vector<eval::SequenceData> eval_input;  // per sequence, in arrival order
};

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

TrackingService::TrackingService(storage::RunStore store, std::string software_version,
                                 ServiceLimits limits)
    : limits_(limits), store_(std::move(store)), software_version_(std::move(software_version)) {}

Result<int64_t> TrackingService::BeginRun(const RunSpec& spec) {
  if (spec.name.empty()) return Status::InvalidArgument("begin run: the run needs a name");
  if (Result<eval::Protocol> p = eval::ParseProtocol(spec.protocol); !p.ok()) {
    return p.status().WithPrefix("begin run");
  }
  if (!(spec.iou > 0 && spec.iou <= 1)) {
    return Status::InvalidArgument("begin run: iou must be in (0, 1]");
  }
  // A configuration comes from a client: the server must not open files a client names (a
  // "weights" path could be /dev/zero, a pipe or a probe for other files), so only the compiled-in
  // weights are accepted.
  if (!spec.config_json.empty()) {
    const nlohmann::json doc = nlohmann::json::parse(spec.config_json, nullptr, false);
    if (doc.is_object() && doc.contains("tracker") && doc["tracker"].is_object() &&
        doc["tracker"].contains("weights") &&
        !(doc["tracker"]["weights"].is_string() && doc["tracker"]["weights"] == "builtin")) {
      return Status::InvalidArgument(
          "begin run: run configuration: tracker.weights: " + doc["tracker"]["weights"].dump() +
          ": the server loads only its built-in weights (\"builtin\"), not files named by a "
          "client");
    }
  }
  Result<tracker::CdkfParams> params =
      spec.config_json.empty() ? dataset::PresetByName(spec.preset)
                               : dataset::ParseConfig(spec.config_json, "run configuration");
  if (!params.ok()) return params.status().WithPrefix("begin run");
  {
    std::lock_guard<std::mutex> lock(runs_mu_);
    if (static_cast<int>(runs_.size()) >= limits_.max_runs_in_flight) {
      return Status::InvalidArgument("begin run: " + std::to_string(runs_.size()) +
                                     " runs are in progress, the limit is " +
                                     std::to_string(limits_.max_runs_in_flight));
    }
  }
  auto run = std::make_shared<Run>();
  run->spec = spec;
  run->params = *params;
  storage::RunInfo info;
  info.name = spec.name;
  info.preset = spec.config_json.empty() ? spec.preset : "";
  info.config_json = dataset::ConfigToJson(*params);
  info.dataset = spec.dataset;
  info.protocol = spec.protocol;
  info.iou = spec.iou;
  info.software_version = software_version_;
  Result<int64_t> id = [&] {
    std::lock_guard<std::mutex> lock(store_mu_);
    return store_.BeginRun(info);
  }();
  if (!id.ok()) return id.status();
  run->id = *id;
  std::lock_guard<std::mutex> lock(runs_mu_);
  runs_[*id] = run;
  return *id;
}

Result<std::shared_ptr<TrackingService::Run>> TrackingService::FindRun(int64_t run) {
  std::lock_guard<std::mutex> lock(runs_mu_);
  auto it = runs_.find(run);
  if (it == runs_.end()) {
    return Status::NotFound("run " + std::to_string(run) + " is not in progress on this server");
  }
  return it->second;
}

Status TrackingService::ValidateBatch(const Run& run, const std::string& what,
                                     const std::vector<FrameInput>& frames) const {
  if (static_cast<int>(frames.size()) > limits_.max_frames_per_batch) {
    return Status::InvalidArgument(what + ": " + std::to_string(frames.size()) +
                                   " frames, the limit is " +
                                   std::to_string(limits_.max_frames_per_batch));
  }
  std::string seq = run.sequence;
  int last = run.last_frame;
  std::set<std::string> finished = run.finished_sequences;
  for (size_t i = 0; i < frames.size(); ++i) {
    const FrameInput& f = frames[i];
    // The field names of errors, built only for an error.
    const auto frame_at = [&] { return what + ": frames[" + std::to_string(i) + "]"; };
    const auto det_at = [&](size_t a, size_t d) {
      return frame_at() + ".agents[" + std::to_string(a) + "].detections[" + std::to_string(d) + "]";
    };
    if (f.sequence.empty()) return Status::InvalidArgument(frame_at() + ".sequence: empty");
    if (f.agents.empty()) return Status::InvalidArgument(frame_at() + ".agents: no agent");
    if (static_cast<int>(f.agents.size()) > limits_.max_agents_per_frame) {
      return Status::InvalidArgument(frame_at() + ".agents: " + std::to_string(f.agents.size()) +
                                     " agents, the limit is " +
                                     std::to_string(limits_.max_agents_per_frame));
    }
    if (!std::isfinite(f.timestamp)) return Status::InvalidArgument(frame_at() + ".timestamp: not finite");
    if (f.sequence != seq) {
      if (finished.count(f.sequence)) {
        return Status::InvalidArgument(frame_at() + ".sequence: '" + f.sequence +
                                       "' already ended in this run");
      }
      if (!seq.empty()) finished.insert(seq);
      seq = f.sequence;
      last = -1;
    }
    if (f.frame < 0 || (last >= 0 && f.frame != last + 1)) {
      return Status::InvalidArgument(
          frame_at() + ".frame: " + std::to_string(f.frame) +
          (last >= 0 ? " follows frame " + std::to_string(last) + " of sequence " + f.sequence +
                           " (frames must be consecutive: no duplicates, gaps or reordering)"
                     : " is negative"));
    }
    last = f.frame;
    int boxes = 0;
    for (size_t a = 0; a < f.agents.size(); ++a) {
      const tracker::PlanarTransform& t = f.agents[a].ego_T_agent;
      if (!std::isfinite(t.tx) || !std::isfinite(t.tz) || !std::isfinite(t.yaw)) {
        return Status::InvalidArgument(frame_at() + ".agents[" + std::to_string(a) +
                                       "].ego_T_agent: not finite");
      }
      for (size_t d = 0; d < f.agents[a].detections.size(); ++d) {
        const tracker::Detection& det = f.agents[a].detections[d];
        Result<Box3D> box = Box3D::Make(det.box.x, det.box.y, det.box.z, det.box.l, det.box.w,
                                        det.box.h, det.box.yaw);
        if (!box.ok()) return Status::InvalidArgument(det_at(a, d) + ".box: " + box.status().message());
        if (!(det.score >= 0 && det.score <= 1)) {
          return Status::InvalidArgument(det_at(a, d) + ".score: " + std::to_string(det.score) +
                                         " is outside [0, 1]");
        }
      }
      boxes += static_cast<int>(f.agents[a].detections.size());
    }
    if (boxes > limits_.max_boxes_per_frame) {
      return Status::InvalidArgument(frame_at() + ": " + std::to_string(boxes) +
                                     " detections, the limit is " +
                                     std::to_string(limits_.max_boxes_per_frame));
    }
    for (size_t g = 0; g < f.ground_truth.size(); ++g) {
      const Box3D& b = f.ground_truth[g].box;
      if (!Box3D::Make(b.x, b.y, b.z, b.l, b.w, b.h, b.yaw).ok()) {
        return Status::InvalidArgument(frame_at() + ".ground_truth[" + std::to_string(g) +
                                       "].box: invalid box");
      }
    }
  }
  return Status::Ok();
}

std::vector<storage::FrameRow> TrackingService::TrackFrames(Run& run,
                                                            const std::vector<FrameInput>& frames) {
  std::vector<storage::FrameRow> rows;
  for (const FrameInput& f : frames) {
    if (!run.pipeline || f.sequence != run.sequence) {
      if (run.pipeline) {
        run.next_track_id = run.pipeline->next_id();
        run.finished_sequences.insert(run.sequence);
      }
      run.pipeline = std::make_unique<tracker::CdkfPipeline>(run.params, run.next_track_id);
      run.sequence = f.sequence;
      run.last_match.clear();
      run.eval_input.push_back({f.sequence, 0, {}, {}});
    }
    run.last_frame = f.frame;
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<tracker::TrackOutput> tracks = run.pipeline->Step(f.agents);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    storage::FrameRow row;
    row.sequence = f.sequence;
    row.frame = f.frame;
    for (const auto& a : f.agents) row.detections += static_cast<int>(a.detections.size());
    row.fused = static_cast<int>(run.pipeline->last_measurements().size());
    row.tracks = static_cast<int>(tracks.size());
    row.processing_ms = ms;
    eval::SequenceData& seq = run.eval_input.back();
    seq.num_frames = std::max(seq.num_frames, f.frame + 1);
    if (f.has_ground_truth) {
      const FrameCounts c = CountFrame(tracks, f.ground_truth, run.spec.iou, &run.last_match);
      row.tp = c.tp;
      row.fp = c.fp;
      row.fn = c.fn;
      row.ids = c.ids;
      for (eval::TrackingObject o : f.ground_truth) {
        o.frame = f.frame;
        seq.ground_truth.push_back(std::move(o));
      }
    }
    for (const tracker::TrackOutput& t : tracks) {
      row.track_rows.push_back({f.sequence, f.frame, t.id, t.box, t.info.score});
      // The evaluation sees the values a result file carries (as cdkf track writes and cdkf
      // export re-creates), so the stored evaluation equals cdkf eval on the exported files.
      eval::TrackingObject o = dataset::ToResultObject(f.frame, t);
      seq.results.push_back(o);
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

Result<TrackingService::Tracked> TrackingService::TrackBatch(
    int64_t run_id, int64_t batch, const std::vector<FrameInput>& frames) {
  Result<std::shared_ptr<Run>> found = FindRun(run_id);
  if (!found.ok()) return found.status();
  Run& run = **found;
  std::lock_guard<std::mutex> lock(run.mu);
  run.last_activity = std::chrono::steady_clock::now();
  const std::string what = "batch " + std::to_string(batch) + " of run " + std::to_string(run_id);
  {
    std::lock_guard<std::mutex> l(run.commit_mu);
    if (run.failed) return Status::InvalidArgument(what + ": the run has failed (" + run.failure + ")");
  }
  Tracked t;
  t.run_id = run_id;
  t.batch = batch;
  t.run = *found;
  if (batch < run.next_batch) {  // a resend: acknowledged once the batches before it commit
    t.resend = true;
    return t;
  }
  if (batch > run.next_batch) {
    return Status::InvalidArgument(what + ": expected batch " + std::to_string(run.next_batch) +
                                   " first (batches are processed in order)");
  }
  // Validate before tracking anything (the input policy in the header).
  CDKF_RETURN_IF_ERROR(ValidateBatch(run, what, frames));
  t.rows = TrackFrames(run, frames);
  t.input = EncodeFrames(frames);
  run.next_batch = batch + 1;
  return t;
}

Result<BatchAck> TrackingService::CommitTracked(Tracked t) {
  Run& run = *t.run;
  std::lock_guard<std::mutex> lock(run.commit_mu);
  const std::string what = "batch " + std::to_string(t.batch) + " of run " + std::to_string(t.run_id);
  if (run.failed) return Status::InvalidArgument(what + ": the run has failed (" + run.failure + ")");
  if (run.ended) return Status::InvalidArgument(what + ": the run has ended");
  if (t.resend) return BatchAck{t.run_id, t.batch, true, run.frames_committed};
  Result<storage::RunStore::CommitResult> r = [&] {
    std::lock_guard<std::mutex> l(store_mu_);
    return store_.CommitBatch(t.run_id, t.batch, t.rows, t.input);
  }();
  if (!r.ok()) {
    // The tracker has moved past frames that are not stored: fail the run loudly. It can be
    // resumed (ResumeRun) once the cause, e.g. a full disk, is removed.
    run.failed = true;
    run.failure = r.status().WithPrefix(what).message();
    {
      std::lock_guard<std::mutex> fl(failures_mu_);
      pending_failures_[t.run_id] = nlohmann::json{{"error", r.status().message()}}.dump();
    }
    (void)RecordFailure(t.run_id);  // else kept pending: a full disk refuses this write too
    return r.status().WithPrefix(what);
  }
  run.batches_committed = t.batch + 1;
  if (!t.rows.empty()) {
    run.committed_sequence = t.rows.back().sequence;
    run.committed_frame = t.rows.back().frame;
  }
  const bool duplicate = *r == storage::RunStore::CommitResult::kAlreadyCommitted;
  if (duplicate) {  // stored before (not by this server process): ask the database
    std::lock_guard<std::mutex> l(store_mu_);
    Result<storage::RunRow> row = store_.GetRun(t.run_id);
    if (row.ok()) run.frames_committed = row->frames;
  } else {
    run.frames_committed += static_cast<int64_t>(t.rows.size());  // one row per frame
  }
  return BatchAck{t.run_id, t.batch, duplicate, run.frames_committed};
}

Result<BatchAck> TrackingService::SubmitBatch(int64_t run_id, int64_t batch,
                                              const std::vector<FrameInput>& frames) {
  Result<Tracked> t = TrackBatch(run_id, batch, frames);
  if (!t.ok()) return t.status();
  return CommitTracked(std::move(*t));
}

Result<std::shared_ptr<TrackingService::Run>> TrackingService::Replay(int64_t run_id) {
  const std::string what = "resume run " + std::to_string(run_id);
  storage::RunRow row;
  std::vector<storage::StoredBatch> batches;
  {
    std::lock_guard<std::mutex> l(store_mu_);
    Result<storage::RunRow> r = store_.GetRun(run_id);
    if (!r.ok()) return r.status().WithPrefix(what);
    row = *r;
    if (row.status == storage::RunStatus::kComplete) {
      return Status::InvalidArgument(what + ": the run is complete; there is nothing to resume");
    }
    if (row.status == storage::RunStatus::kRunning) {
      return Status::InvalidArgument(what + ": the run is marked running but is not in progress "
                                     "on this server (is another server writing this database?)");
    }
    Result<std::vector<storage::StoredBatch>> b = store_.GetBatches(run_id);
    if (!b.ok()) return b.status().WithPrefix(what);
    batches = std::move(*b);
  }
  Result<tracker::CdkfParams> params =
      dataset::ParseConfig(row.info.config_json, "the stored configuration of run " +
                                                     std::to_string(run_id));
  if (!params.ok()) return params.status().WithPrefix(what);
  auto run = std::make_shared<Run>();
  run->id = run_id;
  run->spec.name = row.info.name;
  run->spec.preset = row.info.preset;
  run->spec.config_json = row.info.config_json;
  run->spec.dataset = row.info.dataset;
  run->spec.protocol = row.info.protocol;
  run->spec.iou = row.info.iou;
  run->params = *params;
  std::map<std::string, std::vector<storage::TrackRow>> replayed_tracks;
  std::map<std::string, std::vector<storage::FrameRow>> replayed_frames;
  for (size_t i = 0; i < batches.size(); ++i) {
    const storage::StoredBatch& b = batches[i];
    const std::string at = what + ": batch " + std::to_string(b.batch);
    if (b.batch != static_cast<int64_t>(i)) {
      return Status::Corruption(at + ": batches are not numbered 0, 1, 2, ... (batch " +
                                std::to_string(i) + " is missing)");
    }
    if (!b.has_input) {
      return Status::InvalidArgument(at + ": has no stored input frames (committed by a version "
                                     "before schema 2), so the run cannot be replayed");
    }
    Result<std::vector<FrameInput>> frames = DecodeFrames(b.input);
    if (!frames.ok()) return frames.status().WithPrefix(at);
    if (static_cast<int64_t>(frames->size()) != b.frames) {
      return Status::Corruption(at + ": stores " + std::to_string(frames->size()) +
                                " input frames but committed " + std::to_string(b.frames));
    }
    for (storage::FrameRow& f : TrackFrames(*run, *frames)) {
      for (storage::TrackRow& t : f.track_rows) replayed_tracks[t.sequence].push_back(t);
      f.track_rows.clear();
      replayed_frames[f.sequence].push_back(std::move(f));
    }
  }
  run->next_batch = static_cast<int64_t>(batches.size());
  run->batches_committed = run->next_batch;
  run->committed_sequence = run->sequence;
  run->committed_frame = run->sequence.empty() ? -1 : run->last_frame;
  run->frames_committed = row.frames;
  // The replay must reproduce what was stored, or the continued run would not equal an
  // uninterrupted one.
  std::lock_guard<std::mutex> l(store_mu_);
  for (auto& [seq, rows] : replayed_tracks) {
    std::sort(rows.begin(), rows.end(), [](const storage::TrackRow& a, const storage::TrackRow& b) {
      return std::tie(a.frame, a.track_id) < std::tie(b.frame, b.track_id);
    });
    Result<std::vector<storage::TrackRow>> stored = store_.GetTracks(run_id, seq);
    if (!stored.ok()) return stored.status().WithPrefix(what);
    if (*stored != rows) {
      return Status::Corruption(what + ": replaying the stored frames of sequence " + seq +
                                " does not reproduce its stored tracks (" +
                                std::to_string(rows.size()) + " replayed, " +
                                std::to_string(stored->size()) +
                                " stored); was the run made by another software version or "
                                "with other weights?");
    }
  }
  for (const auto& [seq, rows] : replayed_frames) {
    Result<std::vector<storage::FrameRow>> stored = store_.GetFrames(run_id, seq);
    if (!stored.ok()) return stored.status().WithPrefix(what);
    bool same = stored->size() == rows.size();
    for (size_t i = 0; same && i < rows.size(); ++i) {
      const storage::FrameRow &a = rows[i], &b = (*stored)[i];
      same = a.frame == b.frame && a.detections == b.detections && a.fused == b.fused &&
             a.tracks == b.tracks && a.tp == b.tp && a.fp == b.fp && a.fn == b.fn &&
             a.ids == b.ids;
    }
    if (!same) {
      return Status::Corruption(what + ": replaying the stored frames of sequence " + seq +
                                " does not reproduce its stored per-frame counts");
    }
  }
  CDKF_RETURN_IF_ERROR(store_.ReopenRun(run_id).WithPrefix(what));
  return run;
}

Result<ResumePoint> TrackingService::ResumeRun(int64_t run_id) {
  std::shared_ptr<Run> active;
  {
    std::lock_guard<std::mutex> l(runs_mu_);
    auto it = runs_.find(run_id);
    if (it != runs_.end()) active = it->second;
  }
  if (active) {
    std::lock_guard<std::mutex> rl(active->mu);
    std::lock_guard<std::mutex> cl(active->commit_mu);
    if (!active->failed) {  // still in progress here: report where it stands
      // The committed position: batches tracked but not yet committed are resent and then
      // acknowledged as duplicates once they commit.
      active->last_activity = std::chrono::steady_clock::now();
      std::lock_guard<std::mutex> sl(store_mu_);
      Result<storage::RunRow> row = store_.GetRun(run_id);
      return ResumePoint{run_id, active->batches_committed, row.ok() ? row->frames : 0,
                         active->committed_sequence, active->committed_frame, false};
    }
  }
  // A failure not stored yet is stored first: the replay starts from the stored state.
  if (Status recorded = RecordFailure(run_id); !recorded.ok()) {
    return recorded.WithPrefix("resume run " + std::to_string(run_id) +
                               ": store its failed status first");
  }
  {
    std::lock_guard<std::mutex> l(runs_mu_);
    auto it = runs_.find(run_id);
    if (it != runs_.end() && it->second == active) runs_.erase(it);  // failed: rebuilt below
    if (static_cast<int>(runs_.size()) >= limits_.max_runs_in_flight) {
      return Status::InvalidArgument("resume run " + std::to_string(run_id) + ": " +
                                     std::to_string(runs_.size()) +
                                     " runs are in progress, the limit is " +
                                     std::to_string(limits_.max_runs_in_flight));
    }
  }
  Result<std::shared_ptr<Run>> run = Replay(run_id);
  if (!run.ok()) return run.status();
  ResumePoint p;
  p.run = run_id;
  p.next_batch = (*run)->next_batch;
  {
    std::lock_guard<std::mutex> sl(store_mu_);
    Result<storage::RunRow> row = store_.GetRun(run_id);
    p.frames_committed = row.ok() ? row->frames : 0;
  }
  p.sequence = (*run)->sequence;
  p.frame = p.sequence.empty() ? -1 : (*run)->last_frame;
  p.replayed = true;
  std::lock_guard<std::mutex> l(runs_mu_);
  runs_[run_id] = *run;
  return p;
}

Result<std::string> EvaluationJson(const std::vector<eval::SequenceData>& sequences, double iou) {
  eval::EvalOptions opt;
  opt.min_iou = iou;
  // Prepared once (the frames' IoUs), then the two protocols, independent evaluations, run on a
  // copy each: the ab3dmot one on a second thread, so that ending a run takes about half as long
  // on an otherwise idle core.
  Result<eval::PreparedSplit> prepared = eval::PrepareSplit(sequences, opt);
  if (!prepared.ok()) return prepared.status();
  eval::PreparedSplit copy = *prepared;
  std::future<eval::SplitEvaluation> ab3dmot = std::async(std::launch::async, [&copy] {
    return eval::EvaluatePrepared(copy, eval::Protocol::kAb3dmot);
  });
  const eval::SplitEvaluation k3d = eval::EvaluatePrepared(*prepared, eval::Protocol::k3d);
  const eval::SplitEvaluation kab = ab3dmot.get();
  nlohmann::json out = {{"iou", iou}};
  nlohmann::json per = nlohmann::json::object();
  for (const auto& [name, e] : {std::pair<const char*, const eval::SplitEvaluation&>{"3d", k3d},
                                {"ab3dmot", kab}}) {
    out["overall"][name] = dataset::SummaryToJson(e.overall, false);
    for (size_t s = 0; s < sequences.size(); ++s)
      per[sequences[s].name][name] = dataset::SummaryToJson(e.per_sequence[s], false);
  }
  out["per_sequence"] = per;
  return out.dump();
}

Result<TrackingService::Ending> TrackingService::EvaluateEnd(int64_t run_id) {
  Result<std::shared_ptr<Run>> found = FindRun(run_id);
  if (!found.ok()) return found.status();
  Run& run = **found;
  std::lock_guard<std::mutex> lock(run.mu);
  run.last_activity = std::chrono::steady_clock::now();
  Result<std::string> evaluation = EvaluationJson(run.eval_input, run.spec.iou);
  if (!evaluation.ok()) return evaluation.status().WithPrefix("end run " + std::to_string(run_id));
  Ending e;
  e.run_id = run_id;
  e.run = *found;
  e.evaluation = std::move(*evaluation);
  return e;
}

Result<std::string> TrackingService::FinishEnd(Ending e) {
  Run& run = *e.run;
  const std::string what = "end run " + std::to_string(e.run_id);
  {
    std::lock_guard<std::mutex> lock(run.commit_mu);
    if (run.failed) {
      return Status::InvalidArgument(what + ": the run has failed (" + run.failure +
                                     "); resume it to complete it");
    }
    if (run.ended) return Status::InvalidArgument(what + ": the run has ended");
    std::lock_guard<std::mutex> l(store_mu_);
    CDKF_RETURN_IF_ERROR(store_.FinishRun(e.run_id, storage::RunStatus::kComplete, e.evaluation));
    run.ended = true;
  }
  std::lock_guard<std::mutex> l(runs_mu_);
  auto it = runs_.find(e.run_id);
  if (it != runs_.end() && it->second == e.run) runs_.erase(it);
  return std::move(e.evaluation);
}

Result<std::string> TrackingService::EndRun(int64_t run_id) {
  Result<Ending> e = EvaluateEnd(run_id);
  if (!e.ok()) return e.status();
  return FinishEnd(std::move(*e));
}

Status TrackingService::AbortRun(int64_t run_id, const std::string& reason) {
  Result<std::shared_ptr<Run>> found = FindRun(run_id);
  if (!found.ok()) return found.status();
  {
    std::lock_guard<std::mutex> lock((*found)->mu);
    std::lock_guard<std::mutex> cl((*found)->commit_mu);
    std::lock_guard<std::mutex> l(store_mu_);
    const nlohmann::json j = reason.rfind("abandoned", 0) == 0 ? nlohmann::json{{"abandoned", reason}}
                                                               : nlohmann::json{{"aborted", reason}};
    Status st = store_.FinishRun(run_id, storage::RunStatus::kFailed, j.dump());
    if (!st.ok() && !(*found)->failed) return st;
    (*found)->ended = true;
  }
  std::lock_guard<std::mutex> l(runs_mu_);
  auto it = runs_.find(run_id);
  if (it != runs_.end() && it->second == *found) runs_.erase(it);
  return Status::Ok();
}

Status TrackingService::RecordFailure(int64_t run) {
  std::lock_guard<std::mutex> fl(failures_mu_);
  auto it = pending_failures_.find(run);
  if (it == pending_failures_.end()) return Status::Ok();
  Status s = [&] {
    std::lock_guard<std::mutex> l(store_mu_);
    return store_.FinishRun(run, storage::RunStatus::kFailed, it->second);
  }();
  // Stored, or no longer running (aborted since, say): nothing left to store.
  if (s.ok() || s.code() == Status::Code::kInvalidArgument || s.code() == Status::Code::kNotFound) {
    pending_failures_.erase(it);
    return Status::Ok();
  }
  return s;
}

int TrackingService::RecordPendingFailures() {
  std::vector<int64_t> runs;
  {
    std::lock_guard<std::mutex> fl(failures_mu_);
    for (const auto& [id, why] : pending_failures_) runs.push_back(id);
  }
  int left = 0;
  for (int64_t id : runs) left += RecordFailure(id).ok() ? 0 : 1;
  return left;
}

void TrackingService::ApplyPendingFailure(storage::RunRow* row) {
  std::lock_guard<std::mutex> fl(failures_mu_);
  if (pending_failures_.count(row->id)) row->status = storage::RunStatus::kFailed;
}

Result<std::vector<storage::RunRow>> TrackingService::ListRuns(
    const std::string& name, const std::string& preset, std::optional<storage::RunStatus> status) {
  bool pending = false;
  {
    std::lock_guard<std::mutex> fl(failures_mu_);
    pending = !pending_failures_.empty();
  }
  Result<std::vector<storage::RunRow>> rows = [&] {
    std::lock_guard<std::mutex> l(store_mu_);
    // A pending failure is stored as running: then filter by status after applying it.
    return store_.ListRuns(name, preset, pending ? std::nullopt : status);
  }();
  if (!rows.ok()) return rows;
  std::vector<storage::RunRow> out;
  for (storage::RunRow& r : *rows) {
    ApplyPendingFailure(&r);
    if (!status || r.status == *status) out.push_back(std::move(r));
  }
  return out;
}

Result<storage::RunRow> TrackingService::GetRun(int64_t run) {
  Result<storage::RunRow> row = [&] {
    std::lock_guard<std::mutex> l(store_mu_);
    return store_.GetRun(run);
  }();
  if (row.ok()) ApplyPendingFailure(&*row);
  return row;
}

Result<std::string> TrackingService::GetEvaluation(int64_t run) {
  {
    std::lock_guard<std::mutex> fl(failures_mu_);
    if (auto it = pending_failures_.find(run); it != pending_failures_.end()) return it->second;
  }
  std::lock_guard<std::mutex> l(store_mu_);
  return store_.GetEvaluation(run);
}

Result<std::vector<storage::TrackRow>> TrackingService::GetTracks(int64_t run,
                                                                  const std::string& sequence) {
  std::lock_guard<std::mutex> l(store_mu_);
  return store_.GetTracks(run, sequence);
}

std::vector<int64_t> TrackingService::AbandonIdleRuns(std::chrono::steady_clock::duration max_idle) {
  std::vector<std::shared_ptr<Run>> idle;
  {
    std::lock_guard<std::mutex> l(runs_mu_);
    const auto now = std::chrono::steady_clock::now();
    for (const auto& [id, r] : runs_) {
      std::unique_lock<std::mutex> rl(r->mu, std::try_to_lock);  // a busy run is not idle
      if (rl.owns_lock() && now - r->last_activity > max_idle) idle.push_back(r);
    }
  }
  std::vector<int64_t> out;
  for (const auto& r : idle) {
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                                      r->last_activity).count();
    if (AbortRun(r->id, "abandoned: no batch for " + std::to_string(static_cast<int>(secs)) + " s").ok()) {
      out.push_back(r->id);
    }
  }
  return out;
}

std::vector<int64_t> TrackingService::ActiveRuns() {
  std::lock_guard<std::mutex> l(runs_mu_);
  std::vector<int64_t> ids;
  for (const auto& [id, r] : runs_) ids.push_back(id);
  return ids;
}

}  // namespace cdkf::server
