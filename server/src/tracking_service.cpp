#include "cdkf/server/tracking_service.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <tuple>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/dataset/config.h"
#include "cdkf/printable.h"
#include "cdkf/storage/track_codec.h"
#include "credential.h"
#include "failure_ledger.h"
#include "rate_limiter.h"
#include "run_registry.h"
#include "run_session.h"
#include "shared_store.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace cdkf::server {

namespace {

constexpr char kIdentityPrefix[] = "identity:";

// A run that held this many ground-truth boxes and detections gives its freed heap back to the
// system when it ends (malloc_trim): glibc keeps freed memory in its arenas otherwise, and a
// million boxes are about 600 MB of it.
constexpr int64_t kTrimAfterBoxes = 100000;

RunRegistry::Limits RegistryLimits(const ServiceLimits& l) {
  RunRegistry::Limits r;
  r.max_runs = l.max_runs_in_flight;
  r.max_runs_per_client = l.max_runs_per_client;
  r.evictable_idle = l.evictable_idle;
  return r;
}

// A configuration comes from a client: the server must not open files a client names (a
// "weights", "error_model" or "confidence.model" path could be /dev/zero, a pipe or a probe for
// other files), so only the compiled-in weights and models are accepted.
Status CheckClientConfig(const std::string& config_json) {
  if (config_json.empty()) return Status::Ok();
  const nlohmann::json doc = dataset::ParseJsonOrDiscarded(config_json);
  if (doc.is_object() && doc.contains("tracker") && doc["tracker"].is_object() &&
      doc["tracker"].contains("weights") &&
      !(doc["tracker"]["weights"].is_string() && doc["tracker"]["weights"] == "builtin")) {
    return Status::InvalidArgument(
        "run configuration: tracker.weights: " + doc["tracker"]["weights"].dump() +
        ": the server loads only its built-in weights (\"builtin\"), not files named by a client");
  }
  if (doc.is_object() && doc.contains("error_model") &&
      !(doc["error_model"].is_string() &&
        (doc["error_model"] == "builtin" || doc["error_model"] == "none"))) {
    return Status::InvalidArgument(
        "run configuration: error_model: " + EscapedText(doc["error_model"].dump(), 256) +
        ": the server loads only its built-in error model (\"builtin\") or none (\"none\"), not "
        "files named by a client");
  }
  if (doc.is_object() && doc.contains("confidence") && doc["confidence"].is_object() &&
      doc["confidence"].contains("model") &&
      !(doc["confidence"]["model"].is_string() &&
        (doc["confidence"]["model"] == "builtin" || doc["confidence"]["model"] == "none"))) {
    return Status::InvalidArgument(
        "run configuration: confidence.model: " +
        EscapedText(doc["confidence"]["model"].dump(), 256) +
        ": the server loads only its built-in confidence model (\"builtin\") or none "
        "(\"none\"), not files named by a client");
  }
  return Status::Ok();
}

// A name shown in tables and terminals: bounded, and without control characters (a name with an
// escape sequence or a newline could clear a terminal or forge rows of `cdkf runs`).
Status CheckName(const std::string& field, const std::string& value, size_t max_bytes) {
  if (value.size() > max_bytes) {
    return Status::InvalidArgument(field + ": " + std::to_string(value.size()) +
                                   " bytes, the limit is " + std::to_string(max_bytes));
  }
  for (size_t i = 0; i < value.size(); ++i) {
    const auto c = static_cast<unsigned char>(value[i]);
    if (c < 0x20 || c == 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02x", c);
      return Status::InvalidArgument(field + ": control character " + hex + " at byte " +
                                     std::to_string(i));
    }
  }
  return Status::Ok();
}

}  // namespace

std::string Caller::OwnerKey() const {
  if (local) return "";
  return identity.empty() ? client_id : kIdentityPrefix + identity;
}

bool IsIdentityOwner(const std::string& owner) { return owner.rfind(kIdentityPrefix, 0) == 0; }

TrackingService::TrackingService(std::unique_ptr<storage::RunStore> store,
                                 std::string software_version, ServiceLimits limits)
    : limits_(limits),
      software_version_(std::move(software_version)),
      store_(std::make_unique<SharedStore>(std::move(store))),
      runs_(std::make_unique<RunRegistry>(RegistryLimits(limits))),
      failures_(std::make_unique<FailureLedger>()),
      begins_(std::make_unique<RateLimiter>(limits.begins_per_minute, limits.begin_burst)) {}

TrackingService::~TrackingService() = default;

Result<int64_t> TrackingService::BeginRun(const RunSpec& spec) {
  CDKF_ASSIGN_OR_RETURN(BegunRun begun, BeginRun(spec, Caller::Local()));
  return begun.run;
}

Result<BegunRun> TrackingService::BeginRun(const RunSpec& spec, const Caller& caller) {
  if (spec.name.empty()) return Status::InvalidArgument("begin run: the run needs a name");
  CDKF_RETURN_IF_ERROR(CheckName("name", spec.name, kMaxNameBytes).WithPrefix("begin run"));
  CDKF_RETURN_IF_ERROR(CheckName("preset", spec.preset, kMaxNameBytes).WithPrefix("begin run"));
  if (spec.dataset.size() > kMaxDatasetBytes) {
    return Status::InvalidArgument("begin run: dataset: " + std::to_string(spec.dataset.size()) +
                                   " bytes, the limit is " + std::to_string(kMaxDatasetBytes));
  }
  if (spec.config_json.size() > kMaxConfigBytes) {
    return Status::InvalidArgument("begin run: config: " + std::to_string(spec.config_json.size()) +
                                   " bytes, the limit is " + std::to_string(kMaxConfigBytes));
  }
  if (Result<eval::Protocol> p = eval::ParseProtocol(spec.protocol); !p.ok()) {
    return p.status().WithPrefix("begin run");
  }
  if (!(spec.iou > 0 && spec.iou <= 1)) {
    return Status::InvalidArgument("begin run: iou must be in (0, 1]");
  }
  CDKF_RETURN_IF_ERROR(CheckClientConfig(spec.config_json).WithPrefix("begin run"));
  Result<tracker::CdkfParams> params =
      spec.config_json.empty() ? dataset::PresetByName(spec.preset)
                               : dataset::ParseConfig(spec.config_json, "run configuration");
  if (!params.ok()) return params.status().WithPrefix("begin run");
  const std::string owner = caller.OwnerKey();
  if (!owner.empty()) {
    if (std::optional<std::chrono::steady_clock::duration> wait =
            begins_->Take(owner, std::chrono::steady_clock::now())) {
      char retry[32];
      std::snprintf(retry, sizeof retry, "%.1f",
                    std::ceil(std::chrono::duration<double>(*wait).count() * 10) / 10);
      return Status::InvalidArgument(
          "begin run: this client begins runs too fast: the limit is " +
          std::to_string(begins_->per_minute()) + " a minute, " + std::to_string(begins_->burst()) +
          " at once (--begins-per-minute, --begin-burst); " + "retry in " + retry + " s");
    }
  }
  CDKF_RETURN_IF_ERROR(MakeRoom("begin run", owner));
  const std::string credential = NewCredential();
  storage::RunInfo info;
  info.name = spec.name;
  // With a configuration the preset names it only as "config:<name>" (cdkf submit --config);
  // a preset name beside a configuration (an earlier client's default) would be false.
  info.preset = spec.config_json.empty() || spec.preset.rfind("config:", 0) == 0 ? spec.preset : "";
  info.config_json = dataset::ConfigToJson(*params);
  info.dataset = spec.dataset;
  info.protocol = spec.protocol;
  info.iou = spec.iou;
  info.software_version = software_version_;
  info.owner = owner;
  info.credential_sha256 = CredentialDigest(credential);
  info.tags = spec.tags;
  info.note = spec.note;
  info.client_version = spec.client_version;
  info.source_commit = spec.source_commit;
  info.agents_json = spec.agents_json;
  CDKF_RETURN_IF_ERROR(storage::ValidateRunMetadata(info, "begin run"));
  CDKF_ASSIGN_OR_RETURN(const int64_t id,
                        store_->With([&](storage::RunStore& s) { return s.BeginRun(info); }));
  runs_->Put(std::make_shared<RunSession>(id, spec, *params, owner, info.credential_sha256), owner);
  return BegunRun{id, credential};
}

Result<TrackedBatch> TrackingService::TrackBatch(int64_t run_id, int64_t batch,
                                                 const ValidFrames& frames, const Caller& caller) {
  CDKF_ASSIGN_OR_RETURN(std::shared_ptr<RunSession> run, runs_->Find(run_id));
  CDKF_ASSIGN_OR_RETURN(TrackedBatch t, run->Track(batch, frames, limits_, caller));
  t.run = std::move(run);
  return t;
}

Result<BatchAck> TrackingService::CommitTracked(TrackedBatch t) {
  std::shared_ptr<RunSession> run = t.run;
  return run->Commit(std::move(t), *store_, *failures_);
}

Result<BatchAck> TrackingService::SubmitBatch(int64_t run_id, int64_t batch,
                                              const ValidFrames& frames, const Caller& caller) {
  CDKF_ASSIGN_OR_RETURN(TrackedBatch t, TrackBatch(run_id, batch, frames, caller));
  return CommitTracked(std::move(t));
}

Result<TrackingService::Ending> TrackingService::EvaluateEnd(int64_t run_id, const Caller& caller) {
  CDKF_ASSIGN_OR_RETURN(std::shared_ptr<RunSession> run, runs_->Find(run_id));
  if (before_evaluate_) before_evaluate_(run_id);
  CDKF_ASSIGN_OR_RETURN(std::string evaluation, run->Evaluate(caller, limits_));
  return Ending{run_id, std::move(evaluation), std::move(run)};
}

Result<std::string> TrackingService::FinishEnd(Ending e) {
  CDKF_RETURN_IF_ERROR(e.run->Complete(e.evaluation, *store_));
  runs_->Remove(e.run_id, e.run.get());
  Release(*e.run);
  return std::move(e.evaluation);
}

void TrackingService::Release(RunSession& run) {
  const int64_t boxes = run.BoxesHeld();
  run.ReleaseMemory();
#if defined(__GLIBC__)
  if (boxes >= kTrimAfterBoxes) (void)malloc_trim(0);
#endif
}

Status TrackingService::MakeRoom(const std::string& what, const std::string& owner) {
  std::shared_ptr<RunSession> evict;
  std::string reason;
  CDKF_RETURN_IF_ERROR(runs_->CheckRoom(what, owner, &evict, &reason));
  if (!evict) return Status::Ok();
  // Ended as abandoned by the server; if it ended meanwhile (its owner aborted or ended it),
  // its slot is free all the same.
  if (EndInProgress(evict->id(), true, reason, Caller::Local()).ok()) {
    runs_->RecordEnded(evict->id(), reason);
  }
  runs_->Remove(evict->id(), evict.get());
  return Status::Ok();
}

Result<std::string> TrackingService::EndRun(int64_t run_id, const Caller& caller) {
  CDKF_ASSIGN_OR_RETURN(Ending e, EvaluateEnd(run_id, caller));
  return FinishEnd(std::move(e));
}

Status TrackingService::EndInProgress(int64_t run_id, bool abandoned, const std::string& reason,
                                      const Caller& caller) {
  CDKF_ASSIGN_OR_RETURN(std::shared_ptr<RunSession> run, runs_->Find(run_id));
  const nlohmann::json evaluation = {{abandoned ? "abandoned" : "aborted", reason}};
  CDKF_RETURN_IF_ERROR(
      run->End(abandoned ? RunSession::State::kAbandoned : RunSession::State::kAborted,
               evaluation.dump(), *store_, caller));
  runs_->Remove(run_id, run.get());
  Release(*run);
  return Status::Ok();
}

Status TrackingService::AbortRun(int64_t run_id, const std::string& reason, const Caller& caller) {
  if (reason.size() > kMaxNameBytes) {
    return Status::InvalidArgument("abort run " + std::to_string(run_id) +
                                   ": reason: " + std::to_string(reason.size()) +
                                   " bytes, the limit is " + std::to_string(kMaxNameBytes));
  }
  // "abandoned" is the server's word for a run it ended itself; a client's abort is an abort.
  const bool abandoned = caller.local && reason.rfind("abandoned", 0) == 0;
  if (runs_->Lookup(run_id) == nullptr) return AbortStopped(run_id, reason, caller);
  return EndInProgress(run_id, abandoned, reason, caller);
}

Status TrackingService::AbortStopped(int64_t run_id, const std::string& reason,
                                     const Caller& caller) {
  const std::string what = "abort run " + std::to_string(run_id);
  if (Status recorded = failures_->Record(run_id, *store_); !recorded.ok()) {
    return recorded.WithPrefix(what + ": store its failed status first");
  }
  return store_->With([&](storage::RunStore& s) -> Status {
    Result<storage::RunRow> row = s.GetRun(run_id);
    if (!row.ok()) return row.status().WithPrefix(what);
    switch (row->status) {
      case storage::RunStatus::kRunning:
        return Status::NotFound(
            "run " + std::to_string(run_id) + " is not in progress on this server" +
            (s.Shared() ? std::string(" (another server of the database holds it)") : ""));
      case storage::RunStatus::kComplete:
        return Status::InvalidArgument(what + ": the run is complete; there is nothing to abort");
      case storage::RunStatus::kFailed:
        if (Result<std::string> e = s.GetEvaluation(run_id); e.ok()) {
          const nlohmann::json j = dataset::ParseJsonOrDiscarded(*e);
          for (const char* ended : {"aborted", "abandoned"}) {
            if (j.is_object() && j.contains(ended)) {
              return Status::InvalidArgument(what + ": the run was " + ended + " already");
            }
          }
        }
        break;
      case storage::RunStatus::kInterrupted:
        break;
    }
    CDKF_RETURN_IF_ERROR(
        RunSession::MayTakeOver(run_id, row->info.owner, row->info.credential_sha256, caller)
            .WithPrefix(what));
    // Reopened (under a shared store: claimed by this server) and ended at once; a crash between
    // the two leaves it running, and the next start marks it interrupted again.
    CDKF_RETURN_IF_ERROR(s.ReopenRun(run_id).WithPrefix(what));
    return s.FinishRun(run_id, storage::RunStatus::kFailed,
                       nlohmann::json{{"aborted", reason}}.dump());
  });
}

bool TrackingService::RunningInStore(int64_t run) {
  Result<storage::RunRow> row = store_->With([&](storage::RunStore& s) { return s.GetRun(run); });
  return row.ok() && row->status == storage::RunStatus::kRunning && !failures_->Find(run);
}

std::vector<int64_t> TrackingService::AbandonIdleRuns(
    std::chrono::steady_clock::duration max_idle) {
  std::vector<int64_t> out;
  const auto batchless =
      std::min<std::chrono::steady_clock::duration>(max_idle, limits_.first_batch_within);
  for (const RunRegistry::Idle& idle : runs_->IdleRuns(max_idle, batchless)) {
    const std::string reason =
        idle.took_batch
            ? "abandoned: no batch for " + std::to_string(static_cast<int>(idle.idle_s)) + " s"
            : "abandoned: no first batch within " + std::to_string(static_cast<int>(idle.idle_s)) +
                  " s of its begin (--first-batch-within " +
                  std::to_string(
                      std::chrono::duration_cast<std::chrono::seconds>(batchless).count()) +
                  " s)";
    if (EndInProgress(idle.run->id(), true, reason, Caller::Local()).ok()) {
      runs_->RecordEnded(idle.run->id(), reason);
      out.push_back(idle.run->id());
    }
  }
  return out;
}

Result<std::shared_ptr<RunSession>> TrackingService::Replay(int64_t run_id, const Caller& caller,
                                                            ResumePoint* point) {
  const std::string what = "resume run " + std::to_string(run_id);
  storage::RunRow row;
  std::vector<storage::StoredBatch> batches;
  CDKF_RETURN_IF_ERROR(store_->With([&](storage::RunStore& s) -> Status {
    Result<storage::RunRow> r = s.GetRun(run_id);
    if (!r.ok()) return r.status().WithPrefix(what);
    row = *r;
    if (row.status == storage::RunStatus::kComplete) {
      return Status::InvalidArgument(what + ": the run is complete; there is nothing to resume");
    }
    // A shared store's running run is another server's until its lease runs out: ReopenRun
    // below claims it then, and refuses it before.
    if (row.status == storage::RunStatus::kRunning && !s.Shared()) {
      return Status::InvalidArgument(what +
                                     ": the run is marked running but is not in progress "
                                     "on this server (is another server writing this database?)");
    }
    CDKF_RETURN_IF_ERROR(
        RunSession::MayTakeOver(run_id, row.info.owner, row.info.credential_sha256, caller)
            .WithPrefix(what));
    Result<std::vector<storage::StoredBatch>> b = s.GetBatches(run_id);
    if (!b.ok()) return b.status().WithPrefix(what);
    batches = std::move(*b);
    return Status::Ok();
  }));
  Result<tracker::CdkfParams> params = dataset::ParseConfig(
      row.info.config_json, "the stored configuration of run " + std::to_string(run_id));
  if (!params.ok()) return params.status().WithPrefix(what);
  RunSpec spec;
  spec.name = row.info.name;
  spec.preset = row.info.preset;
  spec.config_json = row.info.config_json;
  spec.dataset = row.info.dataset;
  spec.protocol = row.info.protocol;
  spec.iou = row.info.iou;
  // The resuming caller takes the run over; an in-process one leaves it with its owner.
  auto run = std::make_shared<RunSession>(run_id, spec, *params,
                                          caller.local ? row.info.owner : caller.OwnerKey(),
                                          row.info.credential_sha256);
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
      return Status::InvalidArgument(at +
                                     ": has no stored input frames (committed by a version "
                                     "before schema 2), so the run cannot be replayed");
    }
    if (static_cast<int64_t>(b.input.size()) != b.frames) {
      return Status::Corruption(at + ": stores " + std::to_string(b.input.size()) +
                                " input frames but committed " + std::to_string(b.frames));
    }
    for (storage::FrameRow& f : run->Replay(b.input)) {
      // As the store keeps them (6 decimals, track_codec.h).
      for (storage::TrackRow& t : f.track_rows) {
        replayed_tracks[t.sequence].push_back(storage::StoredTrack(t));
      }
      f.track_rows.clear();
      replayed_frames[f.sequence].push_back(std::move(f));
    }
  }
  // The replay must reproduce what was stored, or the continued run would not equal an
  // uninterrupted one.
  CDKF_RETURN_IF_ERROR(store_->With([&](storage::RunStore& s) -> Status {
    // Compared by (frame, track id): tracks stored before the store kept their output order come
    // by track id.
    const auto by_id = [](const storage::TrackRow& a, const storage::TrackRow& b) {
      return std::tie(a.frame, a.track_id) < std::tie(b.frame, b.track_id);
    };
    for (auto& [seq, rows] : replayed_tracks) {
      std::sort(rows.begin(), rows.end(), by_id);
      Result<std::vector<storage::TrackRow>> stored = s.GetTracks(run_id, seq);
      if (!stored.ok()) return stored.status().WithPrefix(what);
      std::sort(stored->begin(), stored->end(), by_id);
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
      Result<std::vector<storage::FrameRow>> stored = s.GetFrames(run_id, seq);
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
    return s.ReopenRun(run_id).WithPrefix(what);
  }));
  *point = run->Replayed(static_cast<int64_t>(batches.size()), row.frames);
  return run;
}

Result<ResumePoint> TrackingService::ResumeRun(int64_t run_id, const Caller& caller) {
  const std::shared_ptr<RunSession> active = runs_->Lookup(run_id);
  if (active) {
    CDKF_ASSIGN_OR_RETURN(std::optional<ResumePoint> p, active->WhereItStands(*store_, caller));
    if (p) return *p;
  }
  // A failure not stored yet is stored first: the replay starts from the stored state.
  if (Status recorded = failures_->Record(run_id, *store_); !recorded.ok()) {
    return recorded.WithPrefix("resume run " + std::to_string(run_id) +
                               ": store its failed status first");
  }
  if (active) runs_->Remove(run_id, active.get());  // failed: rebuilt below
  const std::string owner = caller.OwnerKey();
  CDKF_RETURN_IF_ERROR(MakeRoom("resume run " + std::to_string(run_id), owner));
  ResumePoint point;
  CDKF_ASSIGN_OR_RETURN(std::shared_ptr<RunSession> run, Replay(run_id, caller, &point));
  runs_->Put(std::move(run), owner);
  return point;
}

int TrackingService::RecordPendingFailures() {
  int left = 0;
  for (int64_t id : failures_->Runs()) left += failures_->Record(id, *store_).ok() ? 0 : 1;
  return left;
}

Result<std::vector<storage::RunRow>> TrackingService::ListRuns(const storage::RunFilter& filter) {
  // A pending failure is stored as running: with a status filter, filter by status (and page)
  // after applying it.
  const bool pending = !failures_->empty();
  storage::RunFilter in_store = filter;
  const bool after = pending && filter.status.has_value();
  if (after) {
    in_store.status.reset();
    in_store.limit = in_store.offset = 0;
  }
  CDKF_ASSIGN_OR_RETURN(std::vector<storage::RunRow> rows,
                        store_->With([&](storage::RunStore& s) { return s.ListRuns(in_store); }));
  if (!pending) return rows;
  std::vector<storage::RunRow> out;
  int64_t skipped = 0;
  for (storage::RunRow& r : rows) {
    if (failures_->Find(r.id)) r.status = storage::RunStatus::kFailed;
    if (filter.status && r.status != *filter.status) continue;
    if (after && skipped++ < filter.offset) continue;
    if (after && filter.limit > 0 && static_cast<int64_t>(out.size()) >= filter.limit) break;
    out.push_back(std::move(r));
  }
  return out;
}

Result<int64_t> TrackingService::CountRuns(const storage::RunFilter& filter) {
  if (!failures_->empty() && filter.status) {
    storage::RunFilter all = filter;
    all.limit = all.offset = 0;
    CDKF_ASSIGN_OR_RETURN(std::vector<storage::RunRow> rows, ListRuns(all));
    return static_cast<int64_t>(rows.size());
  }
  return store_->With([&](storage::RunStore& s) { return s.CountRuns(filter); });
}

Result<std::vector<storage::RunRow>> TrackingService::ListRuns(
    const std::string& name, const std::string& preset, std::optional<storage::RunStatus> status) {
  storage::RunFilter f;
  f.name = name;
  f.preset = preset;
  f.status = status;
  return ListRuns(f);
}

Result<storage::RunRow> TrackingService::UpdateRun(int64_t run,
                                                   const storage::RunMetadataChange& change,
                                                   const Caller& caller) {
  const std::string what = "update run " + std::to_string(run);
  return store_->With([&](storage::RunStore& s) -> Result<storage::RunRow> {
    CDKF_ASSIGN_OR_RETURN(storage::RunRow row, s.GetRun(run));
    CDKF_RETURN_IF_ERROR(
        RunSession::MayTakeOver(run, row.info.owner, row.info.credential_sha256, caller)
            .WithPrefix(what));
    CDKF_RETURN_IF_ERROR(s.UpdateRun(run, change));
    CDKF_ASSIGN_OR_RETURN(row, s.GetRun(run));
    row.info.config_json.clear();
    return row;
  });
}

Status TrackingService::DeleteRun(int64_t run, const Caller& caller) {
  const std::string what = "delete run " + std::to_string(run);
  if (runs_->Lookup(run) != nullptr) {
    return Status::InvalidArgument(what + ": the run is in progress; abort it first");
  }
  if (Status recorded = failures_->Record(run, *store_); !recorded.ok()) {
    return recorded.WithPrefix(what + ": store its failed status first");
  }
  return store_->With([&](storage::RunStore& s) -> Status {
    CDKF_ASSIGN_OR_RETURN(storage::RunRow row, s.GetRun(run));
    CDKF_RETURN_IF_ERROR(
        RunSession::MayTakeOver(run, row.info.owner, row.info.credential_sha256, caller)
            .WithPrefix(what));
    return s.DeleteRun(run);
  });
}

Result<storage::RunRow> TrackingService::GetRun(int64_t run) {
  CDKF_ASSIGN_OR_RETURN(storage::RunRow row,
                        store_->With([&](storage::RunStore& s) { return s.GetRun(run); }));
  if (failures_->Find(run)) row.status = storage::RunStatus::kFailed;
  return row;
}

Result<std::string> TrackingService::GetEvaluation(int64_t run) {
  if (std::optional<std::string> pending = failures_->Find(run)) return *pending;
  return store_->With([&](storage::RunStore& s) { return s.GetEvaluation(run); });
}

Result<std::vector<storage::FrameInput>> TrackingService::GetInputs(int64_t run,
                                                                    const std::string& sequence,
                                                                    int first, int max_frames,
                                                                    int* next) {
  CDKF_ASSIGN_OR_RETURN(std::vector<storage::StoredBatch> batches,
                        store_->With([&](storage::RunStore& s) { return s.GetBatches(run); }));
  return storage::InputsOfSequence(batches, run, sequence, first, max_frames, next);
}

Result<std::vector<storage::TrackRow>> TrackingService::GetTracks(int64_t run,
                                                                  const std::string& sequence,
                                                                  std::optional<int> frame) {
  return store_->With([&](storage::RunStore& s) -> Result<std::vector<storage::TrackRow>> {
    return storage::GetTracksOrWhy(s, run, sequence, frame);
  });
}

bool TrackingService::HoldsRun(int64_t run) const { return runs_->Lookup(run) != nullptr; }

Status TrackingService::Heartbeat() {
  return store_->With([](storage::RunStore& s) { return s.Heartbeat(); });
}

std::vector<int64_t> TrackingService::ActiveRuns() { return runs_->Ids(); }

int64_t TrackingService::EvaluationCost(int64_t run) const {
  const std::shared_ptr<RunSession> s = runs_->Lookup(run);
  return s ? s->EvaluationCost() : 0;
}

}  // namespace cdkf::server
