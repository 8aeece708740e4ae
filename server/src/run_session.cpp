#include "run_session.h"

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cdkf/dataset/kitti_io.h"
#include "cdkf/server/evaluation.h"
#include "credential.h"

namespace cdkf::server {

const char* RunSession::StateName(State s) {
  switch (s) {
    case State::kRunning:
      return "running";
    case State::kEnding:
      return "ending";
    case State::kComplete:
      return "complete";
    case State::kFailed:
      return "failed";
    case State::kAborted:
      return "aborted";
    case State::kAbandoned:
      return "abandoned";
  }
  return "unknown";
}

RunSession::RunSession(int64_t id, RunSpec spec, tracker::CdkfParams params, std::string owner,
                       std::string credential_sha256)
    : id_(id),
      spec_(std::move(spec)),
      params_(std::move(params)),
      credential_sha256_(std::move(credential_sha256)),
      owner_(std::move(owner)) {}

Status RunSession::MayTakeOver(int64_t run, const std::string& owner,
                               const std::string& credential_sha256, const Caller& caller) {
  if (caller.local) return Status::Ok();
  if (const std::string key = caller.OwnerKey(); !key.empty() && key == owner) return Status::Ok();
  if (IsIdentityOwner(owner)) {
    // An authenticated identity owns it: a credential read off the wire does not stand in.
    return Status::InvalidArgument("run " + std::to_string(run) + " belongs to identity '" +
                                   owner.substr(owner.find(':') + 1) +
                                   "'; only that identity may change it");
  }
  if (credential_sha256.empty() || CredentialMatches(caller.credential, credential_sha256)) {
    return Status::Ok();
  }
  return Status::InvalidArgument(
      "run " + std::to_string(run) + " belongs to another client; " +
      (caller.credential.empty() ? std::string("only its owner, or a client with its credential,")
                                 : std::string("the credential given is not its credential; only "
                                               "its owner, or a client with its credential,")) +
      " may change it");
}

Status RunSession::Authorize(const Caller& caller, const std::string& what, bool take_over) {
  // Another client needs the credential (any client may for a run stored without one), and
  // another identity may not at all.
  CDKF_RETURN_IF_ERROR(MayTakeOver(id_, owner_, credential_sha256_, caller).WithPrefix(what));
  if (take_over && !caller.local) owner_ = caller.OwnerKey();
  return Status::Ok();
}

std::string RunSession::FailedText() const {
  return state_ == State::kFailed ? "the run has failed (" + failure_ + ")" : "the run has ended";
}

namespace {

// Ground-truth boxes and detections of a frame: what the frame adds to the evaluation input.
int64_t BoxesOf(const FrameInput& f) {
  int64_t n = static_cast<int64_t>(f.ground_truth.size());
  for (const tracker::AgentFrame& a : f.agents) n += static_cast<int64_t>(a.detections.size());
  return n;
}

}  // namespace

Status RunSession::CheckPolicy(const std::string& what, const ValidFrames& valid,
                               const ServiceLimits& limits) const {
  const std::vector<FrameInput>& frames = valid.frames();
  if (static_cast<int>(frames.size()) > limits.max_frames_per_batch) {
    return Status::InvalidArgument(what + ": " + std::to_string(frames.size()) +
                                   " frames, the limit is " +
                                   std::to_string(limits.max_frames_per_batch));
  }
  int64_t batch_boxes = 0;
  std::string seq = sequence_;
  int last = last_frame_;
  std::set<std::string> finished = finished_sequences_;
  for (size_t i = 0; i < frames.size(); ++i) {
    const FrameInput& f = frames[i];
    // The field names of errors, built only for an error.
    const auto frame_at = [&] { return what + ": frames[" + std::to_string(i) + "]"; };
    if (static_cast<int>(f.agents.size()) > limits.max_agents_per_frame) {
      return Status::InvalidArgument(frame_at() + ".agents: " + std::to_string(f.agents.size()) +
                                     " agents, the limit is " +
                                     std::to_string(limits.max_agents_per_frame));
    }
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
    size_t boxes = 0;
    for (const tracker::AgentFrame& a : f.agents) boxes += a.detections.size();
    batch_boxes += BoxesOf(f);
    if (static_cast<int64_t>(boxes) > limits.max_boxes_per_frame) {
      return Status::InvalidArgument(frame_at() + ": " + std::to_string(boxes) +
                                     " detections, the limit is " +
                                     std::to_string(limits.max_boxes_per_frame));
    }
    if (static_cast<int64_t>(f.ground_truth.size()) > limits.max_gt_boxes_per_frame) {
      return Status::InvalidArgument(
          frame_at() + ".ground_truth: " + std::to_string(f.ground_truth.size()) +
          " boxes, the limit is " + std::to_string(limits.max_gt_boxes_per_frame));
    }
  }
  if (frames_tracked_ + static_cast<int64_t>(frames.size()) > limits.max_frames_per_run) {
    return Status::InvalidArgument(
        what + ": the run would have " + std::to_string(frames_tracked_ + frames.size()) +
        " frames, the limit is " + std::to_string(limits.max_frames_per_run));
  }
  if (boxes_tracked_ + batch_boxes > limits.max_boxes_per_run) {
    return Status::InvalidArgument(
        what + ": the run would hold " + std::to_string(boxes_tracked_ + batch_boxes) +
        " ground-truth boxes and detections for its evaluation, the limit is " +
        std::to_string(limits.max_boxes_per_run));
  }
  return Status::Ok();
}

Result<TrackedBatch> RunSession::Track(int64_t batch, const ValidFrames& frames,
                                       const ServiceLimits& limits, const Caller& caller) {
  MutexLock lock(&track_mu_);
  const std::string what = "batch " + std::to_string(batch) + " of run " + std::to_string(id_);
  bool ending = false;
  {
    MutexLock l(&commit_mu_);
    CDKF_RETURN_IF_ERROR(Authorize(caller, what, false));
    ending = state_ == State::kEnding;
    if (state_ != State::kRunning && !ending) {
      return Status::InvalidArgument(what + ": " + FailedText());
    }
  }
  Touch();  // the owner's activity only: another client's refused batch does not keep it alive
  if (batch < 0) return Status::InvalidArgument(what + ": batch numbers start at 0");
  TrackedBatch t;
  t.run_id = id_;
  t.batch = batch;
  if (batch < next_batch_) {  // a resend: acknowledged once the batches before it commit
    t.resend = true;
    return t;
  }
  if (ending) return Status::InvalidArgument(what + ": the run is ending (EndRun came before it)");
  if (batch > next_batch_) {
    return Status::InvalidArgument(what + ": expected batch " + std::to_string(next_batch_) +
                                   " first (batches are processed in order)");
  }
  CDKF_RETURN_IF_ERROR(CheckPolicy(what, frames, limits));
  t.rows = TrackFrames(frames.frames());
  t.input = storage::EncodeInput(frames.frames());
  frames_tracked_ += static_cast<int64_t>(frames.size());
  next_batch_ = batch + 1;
  return t;
}

std::vector<storage::FrameRow> RunSession::TrackFrames(const std::vector<FrameInput>& frames) {
  std::vector<storage::FrameRow> rows;
  rows.reserve(frames.size());
  for (const FrameInput& f : frames) {
    boxes_tracked_ += BoxesOf(f);
    input_.Add(f);
    if (!pipeline_ || f.sequence != sequence_) {
      if (pipeline_) {
        next_track_id_ = pipeline_->next_id();
        finished_sequences_.insert(sequence_);
      }
      pipeline_ = std::make_unique<tracker::PerClassPipeline>(params_, next_track_id_);
      sequence_ = f.sequence;
      first_frame_ = f.frame;
      last_match_.clear();
      eval_input_.push_back({f.sequence, 0, {}, {}});
    }
    last_frame_ = f.frame;
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<tracker::TrackOutput> tracks = pipeline_->Step(f.agents);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    storage::FrameRow row;
    row.sequence = f.sequence;
    row.frame = f.frame;
    for (const auto& a : f.agents) row.detections += static_cast<int>(a.detections.size());
    row.fused = static_cast<int>(pipeline_->last_measurements().size());
    row.tracks = static_cast<int>(tracks.size());
    row.processing_ms = ms;
    // Relative to the sequence's first frame: the same metrics (the evaluation only compares
    // frames with each other), with memory for the frames present only.
    const int at = f.frame - first_frame_;
    eval::SequenceData& seq = eval_input_.back();
    seq.num_frames = std::max(seq.num_frames, at + 1);
    if (f.has_ground_truth) {
      labelled_sequences_.insert(f.sequence);
      const FrameCounts c = CountFrame(tracks, f.ground_truth, spec_.iou, &last_match_);
      row.tp = c.tp;
      row.fp = c.fp;
      row.fn = c.fn;
      row.ids = c.ids;
      pairs_tracked_ +=
          static_cast<int64_t>(f.ground_truth.size()) * static_cast<int64_t>(tracks.size());
      for (eval::TrackingObject o : f.ground_truth) {
        o.frame = at;
        seq.ground_truth.push_back(std::move(o));
      }
    }
    for (const tracker::TrackOutput& t : tracks) {
      row.track_rows.push_back({f.sequence, f.frame, t.id, t.box, t.info.score, t.info.type});
      // The evaluation sees the values a result file carries (as cdkf track writes and cdkf
      // export re-creates), so the stored evaluation equals cdkf eval on the exported files.
      seq.results.push_back(dataset::ToResultObject(at, t));
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

Result<BatchAck> RunSession::Commit(TrackedBatch t, SharedStore& store, FailureLedger& ledger) {
  MutexLock lock(&commit_mu_);
  const std::string what = "batch " + std::to_string(t.batch) + " of run " + std::to_string(id_);
  if (state_ != State::kRunning && state_ != State::kEnding) {
    return Status::InvalidArgument(what + ": " + FailedText());
  }
  if (t.resend) return BatchAck{id_, t.batch, true, frames_committed_};
  Result<storage::RunStore::CommitResult> r = store.With(
      [&](storage::RunStore& s) { return s.CommitBatch(id_, t.batch, t.rows, &t.input); });
  if (!r.ok()) {
    // The tracker has moved past frames that are not stored: fail the run loudly. It can be
    // resumed (ResumeRun) once the cause, e.g. a full disk, is removed.
    state_ = State::kFailed;
    failure_ = r.status().WithPrefix(what).message();
    ledger.Add(id_, nlohmann::json{{"error", r.status().message()}}.dump());
    (void)ledger.Record(id_, store);  // else kept pending: a full disk refuses this write too
    return r.status().WithPrefix(what);
  }
  batches_committed_ = t.batch + 1;
  if (!t.rows.empty()) {
    committed_sequence_ = t.rows.back().sequence;
    committed_frame_ = t.rows.back().frame;
  }
  const bool duplicate = *r == storage::RunStore::CommitResult::kAlreadyCommitted;
  if (duplicate) {  // stored before (not by this server process): ask the store
    Result<storage::RunRow> row = store.With([&](storage::RunStore& s) { return s.GetRun(id_); });
    if (row.ok()) frames_committed_ = row->frames;
  } else {
    frames_committed_ += static_cast<int64_t>(t.rows.size());  // one row per frame
  }
  return BatchAck{id_, t.batch, duplicate, frames_committed_};
}

Result<std::string> RunSession::Evaluate(const Caller& caller, const ServiceLimits& limits) {
  MutexLock lock(&track_mu_);
  {
    MutexLock l(&commit_mu_);
    CDKF_RETURN_IF_ERROR(Authorize(caller, "end run " + std::to_string(id_), false));
    if (state_ == State::kRunning) state_ = State::kEnding;
  }
  Touch();
  const auto started = std::chrono::steady_clock::now();
  const auto deadline = started + limits.max_evaluation_time;
  // With what it was computed on (input_fingerprint.h): a comparison of two runs checks it.
  Result<std::string> evaluation =
      EvaluationJson(eval_input_, spec_.iou, labelled_sequences_, input_.Document(),
                     [deadline] { return std::chrono::steady_clock::now() > deadline; });
  if (!evaluation.ok()) {
    MutexLock l(&commit_mu_);
    if (state_ == State::kEnding) state_ = State::kRunning;
    const std::string what = "end run " + std::to_string(id_);
    if (evaluation.status().message() == eval::kStopped) {
      char limit[32];
      std::snprintf(limit, sizeof limit, "%g", limits.max_evaluation_time.count() / 1000.0);
      return Status::InvalidArgument(
          what + ": the evaluation passed its time limit of " + limit +
          " s (--max-eval-seconds) and was stopped; the run is still running: abort it, or ask "
          "the server's operator for a longer limit");
    }
    return evaluation.status().WithPrefix(what);
  }
  return evaluation;
}

Status RunSession::Complete(const std::string& evaluation_json, SharedStore& store) {
  MutexLock lock(&commit_mu_);
  const std::string what = "end run " + std::to_string(id_);
  if (state_ == State::kFailed) {
    return Status::InvalidArgument(what + ": the run has failed (" + failure_ +
                                   "); resume it to complete it");
  }
  if (state_ != State::kRunning && state_ != State::kEnding) {
    return Status::InvalidArgument(what + ": the run has ended");
  }
  Status s = store.With([&](storage::RunStore& st) {
    return st.FinishRun(id_, storage::RunStatus::kComplete, evaluation_json);
  });
  state_ = s.ok() ? State::kComplete : State::kRunning;  // a refused EndRun may be sent again
  return s;
}

Status RunSession::End(State state, const std::string& evaluation_json, SharedStore& store,
                       const Caller& caller) {
  MutexLock lock(&track_mu_);
  MutexLock cl(&commit_mu_);
  CDKF_RETURN_IF_ERROR(Authorize(caller, "abort run " + std::to_string(id_), false));
  Status s = store.With([&](storage::RunStore& st) {
    return st.FinishRun(id_, storage::RunStatus::kFailed, evaluation_json);
  });
  if (!s.ok() && state_ != State::kFailed) return s;
  state_ = state;
  return Status::Ok();
}

Result<std::optional<ResumePoint>> RunSession::WhereItStands(SharedStore& store,
                                                             const Caller& caller) {
  MutexLock lock(&track_mu_);
  MutexLock cl(&commit_mu_);
  CDKF_RETURN_IF_ERROR(Authorize(caller, "resume run " + std::to_string(id_), true));
  if (state_ == State::kFailed) return std::optional<ResumePoint>();
  // The committed position: batches tracked but not yet committed are resent and then
  // acknowledged as duplicates once they commit.
  Touch();
  Result<storage::RunRow> row = store.With([&](storage::RunStore& s) { return s.GetRun(id_); });
  return std::optional<ResumePoint>(ResumePoint{id_, batches_committed_, row.ok() ? row->frames : 0,
                                                committed_sequence_, committed_frame_, false});
}

std::vector<storage::FrameRow> RunSession::Replay(const std::vector<FrameInput>& frames) {
  MutexLock lock(&track_mu_);
  frames_tracked_ += static_cast<int64_t>(frames.size());
  return TrackFrames(frames);
}

ResumePoint RunSession::Replayed(int64_t batches, int64_t frames_stored) {
  MutexLock lock(&track_mu_);
  MutexLock cl(&commit_mu_);
  next_batch_ = batches;
  batches_committed_ = batches;
  committed_sequence_ = sequence_;
  committed_frame_ = sequence_.empty() ? -1 : last_frame_;
  frames_committed_ = frames_stored;
  Touch();
  return ResumePoint{id_, batches, frames_stored, committed_sequence_, committed_frame_, true};
}

std::optional<RunSession::Activity> RunSession::CurrentActivity() {
  if (!track_mu_.try_lock()) return std::nullopt;  // busy tracking: not idle
  Activity a;
  a.idle_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - last_activity_).count();
  a.took_batch = next_batch_ > 0;
  track_mu_.unlock();
  return a;
}

int64_t RunSession::EvaluationCost() const {
  MutexLock lock(&track_mu_);
  return boxes_tracked_ + pairs_tracked_;
}

int64_t RunSession::BoxesHeld() const {
  MutexLock lock(&track_mu_);
  return boxes_tracked_;
}

void RunSession::ReleaseMemory() {
  MutexLock lock(&track_mu_);
  pipeline_.reset();
  // swap, not clear(): clear() keeps the vectors' capacity.
  std::vector<eval::SequenceData>().swap(eval_input_);
  std::map<int, int>().swap(last_match_);
}

}  // namespace cdkf::server
