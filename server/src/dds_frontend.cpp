#include "cdkf/server/dds_frontend.h"

#include "cdkf/server/latency_histogram.h"

#include <cctype>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <pthread.h>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

namespace cdkf::server {

namespace {

using nlohmann::json;
using transport::FrameBatch;
using transport::Reply;
using transport::Request;
using transport::RequestKind;
using Clock = std::chrono::steady_clock;

constexpr auto kPoll = std::chrono::milliseconds(200);

int32_t CodeOf(const Status& s) {
  switch (s.code()) {
    case Status::Code::kOk: return kOk;
    case Status::Code::kInvalidArgument: return kBadRequest;
    case Status::Code::kNotFound: return kNotFound;
    default: return kInternal;
  }
}

json RunJson(const storage::RunRow& r) {
  return {{"id", r.id},
          {"name", r.info.name},
          {"preset", r.info.preset},
          {"dataset", r.info.dataset},
          {"protocol", r.info.protocol},
          {"iou", r.info.iou},
          {"status", std::string(storage::RunStatusName(r.status))},
          {"created", r.created},
          {"finished", r.finished},
          {"frames", r.frames},
          {"software_version", r.info.software_version}};
}

// Sets a reply's code and message from a failed status.
void Fail(Reply* r, const Status& s, const std::string& prefix = "") {
  r->code = CodeOf(s);
  r->message = prefix + s.message();
}

// A FIFO between threads that can be closed: Pop waits for an item and returns nullopt once the
// queue is closed and drained.
template <typename T>
class ClosableQueue {
 public:
  void Push(T item) {
    std::lock_guard<std::mutex> l(mu_);
    items_.push_back(std::move(item));
    cv_.notify_one();
  }
  std::optional<T> Pop() {
    std::unique_lock<std::mutex> l(mu_);
    cv_.wait(l, [&] { return closed_ || !items_.empty(); });
    if (items_.empty()) return std::nullopt;
    T item = std::move(items_.front());
    items_.pop_front();
    return item;
  }
  void Close() {
    std::lock_guard<std::mutex> l(mu_);
    closed_ = true;
    cv_.notify_all();
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<T> items_;
  bool closed_ = false;
};

// Names the calling thread (as top -H, ps -L, gdb and perf show it); at most 15 characters.
void NameThread(const std::string& name) {
  (void)pthread_setname_np(pthread_self(), name.substr(0, 15).c_str());
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

tracker::PlanarTransform ToPlanar(const std::array<double, 16>& m) {
  // Sensor axes x forward, y left, z up; Box3D's ground plane is (x, z) with z = sensor y.
  return tracker::PlanarTransform{m[3], m[7], std::atan2(m[4], m[0])};
}

Status ValidatePoses(const FrameBatch& batch) {
  constexpr double kTol = 1e-6;
  for (size_t i = 0; i < batch.frames.size(); ++i)
    for (size_t a = 0; a < batch.frames[i].agents.size(); ++a) {
      const auto& m = batch.frames[i].agents[a].ego_T_agent;
      const double c = m[0], s = m[4];
      const bool rigid = std::abs(c * c + s * s - 1) < kTol && std::abs(m[1] + s) < kTol &&
                         std::abs(m[5] - c) < kTol && std::abs(m[2]) < kTol && std::abs(m[6]) < kTol &&
                         std::abs(m[8]) < kTol && std::abs(m[9]) < kTol &&
                         std::abs(m[10] - 1) < kTol && std::abs(m[12]) < kTol &&
                         std::abs(m[13]) < kTol && std::abs(m[14]) < kTol &&
                         std::abs(m[15] - 1) < kTol;
      if (!rigid) {
        return Status::InvalidArgument(
            "frames[" + std::to_string(i) + "].agents[" + std::to_string(a) + "] (" +
            batch.frames[i].agents[a].agent +
            ").ego_T_agent: not a rigid transform about the vertical axis");
      }
    }
  return Status::Ok();
}

std::vector<FrameInput> ToFrameInputs(const FrameBatch& batch) {
  std::vector<FrameInput> out;
  out.reserve(batch.frames.size());
  for (const transport::Frame& f : batch.frames) {
    FrameInput in;
    in.sequence = f.sequence;
    in.frame = f.frame;
    in.timestamp = f.timestamp;
    for (const transport::AgentFrame& a : f.agents) {
      tracker::AgentFrame af;
      af.ego_T_agent = ToPlanar(a.ego_T_agent);
      for (const transport::Detection& d : a.detections) {
        tracker::Detection det;
        det.box = d.box;
        det.score = d.score;
        det.type = d.type;
        af.detections.push_back(det);
      }
      in.agents.push_back(std::move(af));
    }
    in.has_ground_truth = f.has_ground_truth;
    for (const transport::GtBox& g : f.ground_truth) {
      eval::TrackingObject o;
      o.frame = f.frame;
      o.track_id = g.id;
      o.type = Lower(g.type.empty() ? "car" : g.type);
      o.box = g.box;
      in.ground_truth.push_back(o);
    }
    out.push_back(std::move(in));
  }
  return out;
}

struct DdsFrontend::Impl {
  Options options;
  TrackingService* service = nullptr;
  transport::Participant participant;
  transport::Wakeup wakeup;
  transport::Reader<Request> requests;
  transport::Reader<FrameBatch> batches;
  transport::Writer<Reply> replies;
  std::mutex reply_mu;
  std::atomic<bool> stop{false};
  // The runs begun for recent (client id, request id)s, so that a resent BeginRun gets the same
  // run (request thread only).
  static constexpr size_t kBegunMemory = 4096;
  std::map<std::pair<std::string, int64_t>, int64_t> begun;
  std::deque<std::pair<std::string, int64_t>> begun_order;
  // The work of a run, in arrival order: its batches and its EndRun. A worker tracks a batch
  // (or evaluates the run) and hands it to the committer, which commits batches and completes
  // runs in the order handed over and answers each; so a run's next batch is tracked while the
  // previous one commits.
  struct Job {
    bool end = false;  // an EndRun request, else a batch
    FrameBatch batch;
    Request request;
    Clock::time_point received;  // taken from DDS
  };
  struct Ending {
    Reply reply;
    Clock::time_point received;
  };
  struct Commit {
    Reply reply;
    std::optional<TrackingService::Tracked> tracked;
    std::optional<TrackingService::Ending> ending;
    Clock::time_point received;  // the batch or EndRun taken from DDS
    Clock::time_point handed;    // handed to the committer
  };
  // How long batches and EndRuns spend in each stage, since the server started (the status
  // reply's "stages"; benchmarks/SERVICE.md):
  //   queue         taken from DDS -> a worker starts it (behind its run's earlier batches, or
  //                 waiting for a free worker)
  //   track         validation and tracking (TrackingService::TrackBatch) on the worker
  //   commit_queue  handed over -> the committer takes it (behind other runs' commits)
  //   commit        the SQLite commit (TrackingService::CommitTracked) and the ack written
  //   batch         taken from DDS -> ack written: the server's part of a batch's latency
  //   evaluate      a run's evaluation (TrackingService::EvaluateEnd) on the evaluator thread
  //   end_run       EndRun taken from DDS -> its reply written (its run's batches first)
  struct Stages {
    LatencyHistogram queue, track, commit_queue, commit, batch, evaluate, end_run;
    nlohmann::json ToJson() const {
      return {{"queue", queue.Read().ToJson()},
              {"track", track.Read().ToJson()},
              {"commit_queue", commit_queue.Read().ToJson()},
              {"commit", commit.Read().ToJson()},
              {"batch", batch.Read().ToJson()},
              {"evaluate", evaluate.Read().ToJson()},
              {"end_run", end_run.Read().ToJson()}};
    }
  };
  Stages stages;
  // Jobs waiting per run, runs ready for a worker, runs being processed.
  std::mutex q_mu;
  std::condition_variable q_cv;
  std::map<int64_t, std::deque<Job>> pending;
  std::deque<int64_t> ready;
  std::set<int64_t> busy;
  // Ending runs waiting for the evaluator: a long run's evaluation (about 360 ms for the 7,105
  // frames of the V2V4Real train split) runs on a thread of its own, not on a worker, so that it
  // does not hold up other runs' batches.
  ClosableQueue<Ending> endings;
  // Tracked batches and evaluated runs waiting for the committer.
  ClosableQueue<Commit> commits;

  Impl(Options o, TrackingService* s, transport::Participant p, transport::Wakeup w,
       transport::Reader<Request> rq, transport::Reader<FrameBatch> rb, transport::Writer<Reply> wr)
      : options(std::move(o)), service(s), participant(std::move(p)), wakeup(std::move(w)),
        requests(std::move(rq)), batches(std::move(rb)), replies(std::move(wr)) {}

  void Send(Reply r) {
    std::lock_guard<std::mutex> l(reply_mu);
    (void)replies.Write(r);  // a client that went away is not the server's problem
  }

  Reply Handle(const Request& req) {
    Reply r;
    r.client_id = req.client_id;
    r.request_id = req.request_id;
    r.run_id = req.run_id;
    json body;
    if (!req.body.empty()) {
      try {
        body = json::parse(req.body);
      } catch (const json::exception& e) {
        r.code = kBadRequest;
        r.message = std::string("request body is not valid JSON: ") + e.what();
        return r;
      }
    }
    auto fail = [&](const Status& s) {
      Fail(&r, s);
      return r;
    };
    try {
      switch (static_cast<RequestKind>(req.kind)) {
        case RequestKind::kBeginRun: {
          // A client resends a request it got no answer to in time (same client and request id);
          // a resent BeginRun must not begin a second run.
          const auto key = std::make_pair(req.client_id, req.request_id);
          if (auto it = begun.find(key); it != begun.end()) {
            r.run_id = it->second;
            return r;
          }
          RunSpec spec;
          spec.name = body.value("name", "");
          spec.preset = body.value("preset", "cdkf");
          if (body.contains("config")) spec.config_json = body["config"].is_string() ? body["config"].get<std::string>() : body["config"].dump();
          spec.dataset = body.value("dataset", "");
          spec.protocol = body.value("protocol", "3d");
          spec.iou = body.value("iou", 0.25);
          Result<int64_t> id = service->BeginRun(spec);
          if (!id.ok()) return fail(id.status());
          r.run_id = *id;
          begun[key] = *id;
          begun_order.push_back(key);
          if (begun_order.size() > kBegunMemory) {
            begun.erase(begun_order.front());
            begun_order.pop_front();
          }
          return r;
        }
        case RequestKind::kEndRun:  // queued behind the run's batches (HandleOrQueue)
          break;
        case RequestKind::kAbort: {
          Status s = service->AbortRun(req.run_id, body.value("reason", "aborted by the client"));
          if (!s.ok()) return fail(s);
          return r;
        }
        case RequestKind::kQueryRuns: {
          std::optional<storage::RunStatus> status;
          if (!body.value("status", "").empty()) {
            Result<storage::RunStatus> st = storage::ParseRunStatus(body.value("status", ""));
            if (!st.ok()) return fail(st.status());
            status = *st;
          }
          Result<std::vector<storage::RunRow>> runs =
              service->ListRuns(body.value("name", ""), body.value("preset", ""), status);
          if (!runs.ok()) return fail(runs.status());
          json arr = json::array();
          for (const auto& row : *runs) arr.push_back(RunJson(row));
          r.body = arr.dump();
          return r;
        }
        case RequestKind::kSummary: {
          Result<storage::RunRow> row = service->GetRun(req.run_id);
          if (!row.ok()) return fail(row.status());
          json j = {{"run", RunJson(*row)}};
          Result<std::string> e = service->GetEvaluation(req.run_id);
          j["evaluation"] = e.ok() ? json::parse(*e) : json(nullptr);
          r.body = j.dump();
          return r;
        }
        case RequestKind::kTracks: {
          const std::string seq = body.value("sequence", "");
          Result<std::vector<storage::TrackRow>> rows = service->GetTracks(req.run_id, seq);
          if (!rows.ok()) return fail(rows.status());
          const int frame = body.value("frame", -1);
          json arr = json::array();
          for (const auto& t : *rows) {
            if (frame >= 0 && t.frame != frame) continue;
            arr.push_back({{"frame", t.frame}, {"id", t.track_id}, {"x", t.box.x}, {"y", t.box.y},
                           {"z", t.box.z}, {"l", t.box.l}, {"w", t.box.w}, {"h", t.box.h},
                           {"yaw", t.box.yaw}, {"score", t.score}});
          }
          r.body = arr.dump();
          return r;
        }
        case RequestKind::kResume: {
          Result<ResumePoint> p = service->ResumeRun(req.run_id);
          if (!p.ok()) return fail(p.status());
          r.last_frame_committed = p->frames_committed;
          r.body = json{{"next_batch", p->next_batch},
                        {"frames", p->frames_committed},
                        {"sequence", p->sequence},
                        {"frame", p->frame},
                        {"replayed", p->replayed}}
                       .dump();
          return r;
        }
        case RequestKind::kStatus: {
          json j = {{"version", options.version},
                    {"active_runs", service->ActiveRuns()},
                    {"workers", options.workers},
                    {"stages", stages.ToJson()}};
          r.body = j.dump();
          return r;
        }
      }
    } catch (const json::exception& e) {
      r.code = kBadRequest;
      r.message = std::string("bad request body: ") + e.what();
      return r;
    } catch (const std::exception& e) {  // e.g. bad_alloc: answer, and keep serving
      Fail(&r, Status::Internal(std::string("internal error: ") + e.what()));
      return r;
    }
    r.code = kBadRequest;
    r.message = "unknown request kind " + std::to_string(req.kind);
    return r;
  }

  // EndRun goes to its run's queue; every other request is answered here.
  void HandleOrQueue(const Request& req) {
    if (static_cast<RequestKind>(req.kind) != RequestKind::kEndRun) {
      Send(Handle(req));
      return;
    }
    Job j;
    j.end = true;
    j.request = req;
    j.received = Clock::now();
    std::lock_guard<std::mutex> l(q_mu);
    if (Enqueue(req.run_id, std::move(j))) q_cv.notify_one();
  }

  // Queues a job behind its run's; returns whether that made the run ready, i.e. whether a
  // worker must be woken (a busy run's worker takes its next job itself).
  // REQUIRES: q_mu held.
  bool Enqueue(int64_t run, Job j) {
    auto& q = pending[run];
    const bool idle = q.empty() && !busy.count(run);
    q.push_back(std::move(j));
    if (idle) ready.push_back(run);
    return idle;
  }

  // Tracks a batch (or passes an ending run to the evaluator); failures are answered at once,
  // tracked batches go to the committer.
  void Process(Job& job) {
    Reply r;
    const bool end = job.end;
    r.client_id = end ? job.request.client_id : job.batch.client_id;
    r.request_id = end ? job.request.request_id : job.batch.request_id;
    r.run_id = end ? job.request.run_id : job.batch.run_id;
    auto fail = [&](const Status& st, const std::string& prefix) {
      Fail(&r, st, prefix);
      Send(r);
    };
    try {
      if (end) {  // after the run's batches were tracked: evaluated by the evaluator thread
        endings.Push(Ending{r, job.received});
        return;
      }
      const Clock::time_point started = Clock::now();
      stages.queue.Add(started - job.received);
      const FrameBatch& b = job.batch;
      Status valid = transport::ValidateFrameBatch(b);
      if (valid.ok()) valid = ValidatePoses(b);
      if (!valid.ok()) return fail(valid, "batch " + std::to_string(b.batch) + ": ");
      Result<TrackingService::Tracked> t = service->TrackBatch(b.run_id, b.batch, ToFrameInputs(b));
      if (!t.ok()) return fail(t.status(), "");
      const Clock::time_point handed = Clock::now();
      stages.track.Add(handed - started);
      commits.Push(Commit{r, std::move(*t), std::nullopt, job.received, handed});
    } catch (const std::exception& e) {  // e.g. bad_alloc: answer, and keep serving
      Fail(&r, Status::Internal(std::string("internal error: ") + e.what()));
      Send(r);
    }
  }

  void Evaluator() {
    while (std::optional<Ending> ending = endings.Pop()) {
      Reply& r = ending->reply;
      try {
        const Clock::time_point started = Clock::now();
        Result<TrackingService::Ending> e = service->EvaluateEnd(r.run_id);
        const Clock::time_point handed = Clock::now();
        stages.evaluate.Add(handed - started);
        if (e.ok()) {
          commits.Push(Commit{r, std::nullopt, std::move(*e), ending->received, handed});
          continue;
        }
        Fail(&r, e.status());
      } catch (const std::exception& e) {
        Fail(&r, Status::Internal(std::string("internal error: ") + e.what()));
      }
      Send(r);
    }
  }

  void Committer() {
    while (std::optional<Commit> next = commits.Pop()) {
      Commit& c = *next;
      Reply& r = c.reply;
      const Clock::time_point taken = Clock::now();
      const bool is_batch = c.tracked.has_value();
      if (is_batch) stages.commit_queue.Add(taken - c.handed);
      try {
        if (c.tracked) {
          const int64_t batch = c.tracked->batch;
          Result<BatchAck> ack = service->CommitTracked(std::move(*c.tracked));
          if (!ack.ok()) {
            Fail(&r, ack.status());
          } else {
            r.last_frame_committed = ack->frames_committed;
            r.body = json{{"batch", batch}, {"duplicate", ack->duplicate}}.dump();
          }
        } else {
          Result<std::string> e = service->FinishEnd(std::move(*c.ending));
          if (!e.ok()) {
            Fail(&r, e.status());
          } else {
            r.body = std::move(*e);
            Result<storage::RunRow> row = service->GetRun(r.run_id);
            if (row.ok()) r.last_frame_committed = row->frames;
          }
        }
      } catch (const std::exception& e) {
        Fail(&r, Status::Internal(std::string("internal error: ") + e.what()));
      }
      Send(r);
      const Clock::time_point done = Clock::now();
      if (is_batch) {
        stages.commit.Add(done - taken);
        stages.batch.Add(done - c.received);
      } else {
        stages.end_run.Add(done - c.received);
      }
    }
  }

  void BatchLoop() {
    while (!stop) {
      Result<transport::TakeResult<FrameBatch>> got = batches.Take(4, kPoll);
      if (!got.ok()) continue;
      const Clock::time_point received = Clock::now();
      std::lock_guard<std::mutex> l(q_mu);
      int woken = 0;  // one worker per run made ready: waking them all costs a futex wake and
                      // a context switch per idle worker and batch, for workers that find no job
      for (FrameBatch& b : got->samples) {
        Job j;
        j.batch = std::move(b);
        j.received = received;
        const int64_t run = j.batch.run_id;
        if (Enqueue(run, std::move(j))) ++woken;
      }
      if (woken > 1) {
        q_cv.notify_all();
      } else if (woken == 1) {
        q_cv.notify_one();
      }
    }
  }

  void Worker() {
    while (true) {
      int64_t run = 0;
      Job job;
      {
        std::unique_lock<std::mutex> l(q_mu);
        q_cv.wait(l, [&] { return stop || !ready.empty(); });
        if (ready.empty()) return;  // stopping and nothing left
        run = ready.front();
        ready.pop_front();
        busy.insert(run);
        job = std::move(pending[run].front());
        pending[run].pop_front();
      }
      Process(job);
      std::lock_guard<std::mutex> l(q_mu);
      busy.erase(run);
      if (!pending[run].empty()) {
        // No wake-up: this worker checks `ready` before it waits again, so it takes a job
        // itself (this run's next one, or a run that was made ready and notified before).
        ready.push_back(run);
      } else {
        pending.erase(run);
      }
    }
  }
};

DdsFrontend::DdsFrontend(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DdsFrontend::~DdsFrontend() = default;

Result<std::unique_ptr<DdsFrontend>> DdsFrontend::Create(const Options& options,
                                                        TrackingService* service) {
  Result<transport::Participant> p = transport::Participant::Create(options.dds);
  if (!p.ok()) return p.status();
  Result<transport::Wakeup> w = transport::Wakeup::Create(*p);
  if (!w.ok()) return w.status();
  Result<transport::Reader<Request>> rq = transport::Reader<Request>::Create(*p, &*w);
  if (!rq.ok()) return rq.status();
  Result<transport::Reader<FrameBatch>> rb = transport::Reader<FrameBatch>::Create(*p, &*w);
  if (!rb.ok()) return rb.status();
  Result<transport::Writer<Reply>> wr = transport::Writer<Reply>::Create(*p);
  if (!wr.ok()) return wr.status();
  auto impl = std::make_unique<Impl>(options, service, std::move(*p), std::move(*w), std::move(*rq),
                                     std::move(*rb), std::move(*wr));
  return std::unique_ptr<DdsFrontend>(new DdsFrontend(std::move(impl)));
}

Status DdsFrontend::Run() {
  Impl& s = *impl_;
  std::thread batch_thread([&] {
    NameThread("cdkf-batches");
    s.BatchLoop();
  });
  std::thread committer([&] {
    NameThread("cdkf-commit");
    s.Committer();
  });
  std::thread evaluator([&] {
    NameThread("cdkf-evaluate");
    s.Evaluator();
  });
  std::vector<std::thread> workers;
  for (int i = 0; i < std::max(1, s.options.workers); ++i) {
    workers.emplace_back([&s, i] {
      NameThread("cdkf-track-" + std::to_string(i + 1));
      s.Worker();
    });
  }
  auto next_reap = std::chrono::steady_clock::now();
  while (!s.stop) {
    Result<transport::TakeResult<Request>> got = s.requests.Take(16, kPoll);
    if (got.ok())
      for (const Request& req : got->samples) s.HandleOrQueue(req);
    if (std::chrono::steady_clock::now() >= next_reap) {  // clients that died mid-run
      s.service->AbandonIdleRuns(s.options.abandon_after);
      s.service->RecordPendingFailures();  // failed runs a full disk kept from being marked
      next_reap = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    }
  }
  batch_thread.join();
  {
    std::lock_guard<std::mutex> l(s.q_mu);
    s.q_cv.notify_all();
  }
  for (auto& t : workers) t.join();  // workers drain the batches in hand, then exit
  s.endings.Close();
  evaluator.join();  // evaluates the runs ended so far
  s.commits.Close();
  committer.join();  // commits what the workers handed over
  return Status::Ok();
}

void DdsFrontend::Stop() {
  impl_->stop = true;
  (void)impl_->wakeup.Trigger();
  std::lock_guard<std::mutex> l(impl_->q_mu);
  impl_->q_cv.notify_all();
}

}  // namespace cdkf::server
