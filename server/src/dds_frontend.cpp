#include "cdkf/server/dds_frontend.h"

#include <pthread.h>

#include <algorithm>
#include <memory>
#include <optional>
#include <thread>

#include "dds_frontend_impl.h"

namespace cdkf::server {

namespace {

using transport::FrameBatch;
using transport::Reply;
using transport::Request;
using Clock = std::chrono::steady_clock;

constexpr auto kPoll = std::chrono::milliseconds(200);
constexpr int kQueryThreads = 2;

// The threads of an executor that takes heavy work: at least two, so that heavy jobs, which may
// take all but one, leave one to light jobs.
int LaneThreads(int workers) { return std::max(2, workers); }

// What tracking a batch costs, estimated from its frames: per frame, the detections of all
// agents squared (associating them across agents and with the tracks) plus detections times
// ground-truth boxes (counting the frame) [pairs].
int64_t BatchCost(const FrameBatch& b) {
  int64_t cost = 0;
  for (const transport::Frame& f : b.frames) {
    int64_t detections = 0;
    for (const transport::AgentFrame& a : f.agents) {
      detections += static_cast<int64_t>(a.detections.size());
    }
    cost += detections * detections + detections * static_cast<int64_t>(f.ground_truth.size());
  }
  return cost;
}

// The queries executor's key of a client: one client's queries in order, clients in parallel.
int64_t ClientKey(const transport::Sender& s) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  for (const unsigned char c : s.participant + "/" + s.partition) h = (h ^ c) * 1099511628211ull;
  return static_cast<int64_t>(h >> 1);
}

// Names the calling thread (as top -H, ps -L, gdb and perf show it); at most 15 characters.
void NameThread(const std::string& name) {
  (void)pthread_setname_np(pthread_self(), name.substr(0, 15).c_str());
}

}  // namespace

DdsFrontend::Impl::Impl(Options o, TrackingService* s, std::unique_ptr<transport::Participant> p,
                        transport::Wakeup w, transport::Reader<Request> rq,
                        transport::Reader<FrameBatch> rb, transport::SubscriptionWatcher d,
                        std::optional<transport::Writer<Reply>> shared)
    : options(std::move(o)),
      service(s),
      participant(std::move(p)),
      wakeup(std::move(w)),
      requests(std::move(rq)),
      batches(std::move(rb)),
      discovery(std::move(d)),
      replies(participant.get(), options.client_partitions, std::move(shared)),
      handlers(RequestHandlers::Context{s, options.version, options.workers, &stages,
                                        options.private_runs}),
      me(participant->Guid()),
      prober("cdkf-server-" + me, std::chrono::milliseconds(500), std::chrono::seconds(30)),
      queries(kQueryThreads, "cdkf-query"),
      evaluations(LaneThreads(options.workers), "cdkf-evaluate", LaneThreads(options.workers) - 1),
      runs(LaneThreads(options.workers), "cdkf-track", LaneThreads(options.workers) - 1) {}

void DdsFrontend::Impl::Send(const Reply& r, const transport::Sender& to) {
  if (options.drop_first_replies_for_testing > 0) {
    MutexLock l(&dropped_mu);
    if (dropped[to.participant]++ < options.drop_first_replies_for_testing) return;
  }
  replies.Send(r, to);
}

std::optional<Caller> DdsFrontend::Impl::CallerOf(const transport::Sender& s) const {
  Caller c;
  c.client_id = s.participant;
  if (options.client_partitions) {
    c.identity = transport::IdentityOfPartition(options.dds.partition, s.partition);
    if (c.identity.empty()) return std::nullopt;
  }
  return c;
}

void DdsFrontend::Impl::OnRequest(const Request& req, const transport::Sender& sender) {
  const std::optional<Caller> from = CallerOf(sender);
  if (!from) return;
  const protocol::KindInfo* kind = protocol::FindKind(req.kind);
  if (options.shared && !Answers(req, kind ? kind->holder : protocol::RunHolder::kNone, sender)) {
    return;
  }
  switch (kind ? kind->lane : protocol::Lane::kRequestThread) {
    case protocol::Lane::kEndRun: {
      const Clock::time_point received = Clock::now();
      // Queued behind the run's batches on its worker executor, then evaluated on the
      // evaluation executor, keyed by run as well: a long run's evaluation holds up neither its
      // worker nor other runs' batches (benchmarks/README.md, "Server: measurements behind the
      // design"). A large run's evaluation is heavy work: it cannot take every evaluation
      // thread, so a small run's EndRun is evaluated at once (its cost is known once its
      // batches are tracked).
      runs.Submit(req.run_id, [this, req, sender, from, received] {
        const SerialExecutor::Weight weight =
            service->EvaluationCost(req.run_id) > options.heavy_eval_cost
                ? SerialExecutor::Weight::kHeavy
                : SerialExecutor::Weight::kLight;
        evaluations.Submit(
            req.run_id,
            [this, req, sender, from, received] { EvaluateEnd(req, sender, *from, received); },
            weight);
      });
      return;
    }
    case protocol::Lane::kRunJobs:
      // A replay of a long run takes up to a second: not on this thread. An abort goes behind
      // the run's jobs too, so that it cannot pass a resume of the same run, and so does a
      // delete (of a long run: a tenth of a second of cascading deletes).
      runs.Submit(req.run_id,
                  [this, req, sender, from] { Send(handlers.Handle(req, *from), sender); });
      return;
    case protocol::Lane::kQueries:
      // A listing of many runs, the tracks of a long run, or its stored inputs (decoded from
      // every batch) read much of the store: not on this thread, which answers status,
      // BeginRun and the other short requests meanwhile.
      queries.Submit(ClientKey(sender),
                     [this, req, sender, from] { Send(handlers.Handle(req, *from), sender); });
      return;
    case protocol::Lane::kRequestThread:
      Send(handlers.Handle(req, *from), sender);
      return;
  }
}

void DdsFrontend::Impl::TrackBatch(const FrameBatch& b, const transport::Sender& sender,
                                   const Caller& from, Clock::time_point received) {
  Reply r;
  r.client_id = b.client_id;
  r.request_id = b.request_id;
  r.run_id = b.run_id;
  try {
    const Clock::time_point started = Clock::now();
    stages.queue.Add(started - received);
    Result<ValidFrames> frames = FramesFromWire(b);
    if (!frames.ok()) {
      Fail(&r, frames.status(), "batch " + std::to_string(b.batch) + ": ");
      return Send(r, sender);
    }
    Result<TrackedBatch> t = service->TrackBatch(b.run_id, b.batch, *frames, from);
    if (!t.ok()) {
      Fail(&r, t.status());
      return Send(r, sender);
    }
    const Clock::time_point handed = Clock::now();
    stages.track.Add(handed - started);
    commits.Push(Commit{r, sender, std::move(*t), std::nullopt, received, handed});
  } catch (const std::exception& e) {  // e.g. bad_alloc: answer, and keep serving
    Fail(&r, Status::Internal(std::string("internal error: ") + e.what()));
    Send(r, sender);
  }
}

void DdsFrontend::Impl::EvaluateEnd(const Request& req, const transport::Sender& sender,
                                    Caller from, Clock::time_point received) {
  Reply r = ReplyTo(req);
  try {
    Result<protocol::EndRunRequest> end = protocol::DecodeRequest<protocol::EndRunRequest>(req);
    if (!end.ok()) {
      Fail(&r, end.status());
      return Send(r, sender);
    }
    const Clock::time_point started = Clock::now();
    from.credential = end->credential;
    Result<TrackingService::Ending> e = service->EvaluateEnd(r.run_id, from);
    const Clock::time_point handed = Clock::now();
    stages.evaluate.Add(handed - started);
    if (e.ok()) {
      commits.Push(Commit{r, sender, std::nullopt, std::move(*e), received, handed});
      return;
    }
    Fail(&r, e.status());
  } catch (const std::exception& e) {
    Fail(&r, Status::Internal(std::string("internal error: ") + e.what()));
  }
  Send(r, sender);
}

void DdsFrontend::Impl::Committer() {
  while (std::optional<Commit> next = commits.Pop()) {
    Commit& c = *next;
    Reply& r = c.reply;
    const Clock::time_point taken = Clock::now();
    const bool is_batch = c.tracked.has_value();
    if (is_batch) stages.commit_queue.Add(taken - c.handed);
    try {
      if (is_batch) {
        const int64_t batch = c.tracked->batch;
        Result<BatchAck> ack = service->CommitTracked(std::move(*c.tracked));
        if (ack.ok()) {
          protocol::EncodeReply(protocol::BatchAck{batch, ack->duplicate, ack->frames_committed},
                                &r);
        } else {
          Fail(&r, ack.status());
        }
      } else {
        Result<std::string> e = service->FinishEnd(std::move(*c.ending));
        if (e.ok()) {
          Result<storage::RunRow> row = service->GetRun(r.run_id);
          protocol::EncodeReply(protocol::EndRunReply{std::move(*e), row.ok() ? row->frames : 0},
                                &r);
        } else {
          Fail(&r, e.status());
        }
      }
    } catch (const std::exception& e) {
      Fail(&r, Status::Internal(std::string("internal error: ") + e.what()));
    }
    Send(r, c.to);
    const Clock::time_point done = Clock::now();
    if (is_batch) {
      stages.commit.Add(done - taken);
      stages.batch.Add(done - c.received);
    } else {
      stages.end_run.Add(done - c.received);
    }
  }
}

void DdsFrontend::Impl::BatchLoop() {
  while (!stop) {
    Result<transport::TakeResult<FrameBatch>> got = batches.Take(4, kPoll);
    if (!got.ok()) continue;
    const Clock::time_point received = Clock::now();
    for (size_t i = 0; i < got->samples.size(); ++i) {
      const std::optional<Caller> from = CallerOf(got->senders[i]);
      if (!from) continue;
      const int64_t run = got->samples[i].run_id;
      if (options.shared && !service->HoldsRun(run)) continue;  // its holder's
      const SerialExecutor::Weight weight = BatchCost(got->samples[i]) > options.heavy_batch_cost
                                                ? SerialExecutor::Weight::kHeavy
                                                : SerialExecutor::Weight::kLight;
      runs.Submit(
          run,
          [this, batch = std::move(got->samples[i]), sender = got->senders[i], from = *from,
           received] { TrackBatch(batch, sender, from, received); },
          weight);
    }
  }
}

void DdsFrontend::Impl::DiscoveryLoop() {
  while (!stop) {
    Result<std::vector<transport::Subscription>> got = discovery.Take(kPoll);
    if (got.ok()) replies.Discovered(*got);
  }
}

DdsFrontend::DdsFrontend(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DdsFrontend::~DdsFrontend() = default;

Result<std::unique_ptr<DdsFrontend>> DdsFrontend::Create(const Options& options,
                                                         TrackingService* service) {
  CDKF_ASSIGN_OR_RETURN(transport::Participant created,
                        transport::Participant::Create(options.dds));
  auto p = std::make_unique<transport::Participant>(std::move(created));
  CDKF_ASSIGN_OR_RETURN(transport::Wakeup w, transport::Wakeup::Create(*p));
  // With client partitions requests and batches come from every "<partition>/<identity>".
  const std::string in =
      options.client_partitions ? transport::ClientPartition(options.dds.partition, "*") : "";
  CDKF_ASSIGN_OR_RETURN(transport::Reader<Request> rq,
                        transport::Reader<Request>::Create(*p, &w, "", in));
  CDKF_ASSIGN_OR_RETURN(transport::Reader<FrameBatch> rb,
                        transport::Reader<FrameBatch>::Create(*p, &w, "", in));
  CDKF_ASSIGN_OR_RETURN(transport::SubscriptionWatcher d,
                        transport::SubscriptionWatcher::Create(*p, &w));
  std::optional<transport::Writer<Reply>> shared;
  if (!options.client_partitions) {
    CDKF_ASSIGN_OR_RETURN(shared, transport::Writer<Reply>::Create(*p));
  }
  auto impl = std::make_unique<Impl>(options, service, std::move(p), std::move(w), std::move(rq),
                                     std::move(rb), std::move(d), std::move(shared));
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
  std::thread discovery_thread;
  if (s.options.client_partitions) {
    discovery_thread = std::thread([&] {
      NameThread("cdkf-discovery");
      s.DiscoveryLoop();
    });
  }
  auto next_reap = Clock::now();
  while (!s.stop) {
    Result<transport::TakeResult<Request>> got = s.requests.Take(16, kPoll);
    if (got.ok())
      for (size_t i = 0; i < got->samples.size(); ++i)
        s.OnRequest(got->samples[i], got->senders[i]);
    if (Clock::now() >= next_reap) {  // clients that died mid-run
      s.service->AbandonIdleRuns(s.options.abandon_after);
      s.service->RecordPendingFailures();  // failed runs a full disk kept from being marked
      s.replies.Reap();                    // reply writers of clients gone
      s.WarnOfOtherServers();
      if (s.options.shared) s.RefreshServers();
      (void)s.service->Heartbeat();  // a shared store's leases
      next_reap = Clock::now() + std::chrono::seconds(1);
    }
  }
  batch_thread.join();
  if (discovery_thread.joinable()) discovery_thread.join();
  s.queries.Shutdown();      // answers the queries in hand
  s.runs.Shutdown();         // workers finish the jobs in hand (batches, EndRuns), then exit
  s.evaluations.Shutdown();  // then the evaluations those EndRuns handed over
  s.commits.Close();
  committer.join();  // commits what the workers handed over
  return Status::Ok();
}

void DdsFrontend::Stop() {
  impl_->stop = true;
  (void)impl_->wakeup.Trigger();
}

}  // namespace cdkf::server
