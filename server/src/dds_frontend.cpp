#include "cdkf/server/dds_frontend.h"

#include <pthread.h>

#include <algorithm>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include "cdkf/mutex.h"
#include "cdkf/protocol/request_kinds.h"
#include "cdkf/protocol/server_probe.h"
#include "cdkf/server/peer_check.h"
#include "cdkf/server/serial_executor.h"
#include "request_handlers.h"
#include "service_stages.h"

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

// A FIFO between threads that can be closed: Pop waits for an item and returns nullopt once the
// queue is closed and drained.
template <typename T>
class ClosableQueue {
 public:
  void Push(T item) EXCLUDES(mu_) {
    MutexLock l(&mu_);
    items_.push_back(std::move(item));
    cv_.NotifyOne();
  }
  std::optional<T> Pop() EXCLUDES(mu_) {
    MutexLock l(&mu_);
    while (!closed_ && items_.empty()) cv_.Wait(&mu_);
    if (items_.empty()) return std::nullopt;
    T item = std::move(items_.front());
    items_.pop_front();
    return item;
  }
  void Close() EXCLUDES(mu_) {
    MutexLock l(&mu_);
    closed_ = true;
    cv_.NotifyAll();
  }

 private:
  Mutex mu_;
  CondVar cv_;
  std::deque<T> items_ GUARDED_BY(mu_);
  bool closed_ GUARDED_BY(mu_) = false;
};

// Names the calling thread (as top -H, ps -L, gdb and perf show it); at most 15 characters.
void NameThread(const std::string& name) {
  (void)pthread_setname_np(pthread_self(), name.substr(0, 15).c_str());
}

// The writers of replies. Shared: one, in the server's partition, read by every client. With
// client partitions: one per client partition "<base>/<identity>", created when DDS discovery
// shows a reply reader there (a client waits for it before it sends a request), and deleted once
// no reader has been matched for kIdle.
//
// Any participant can make up identities: a writer is charged to the participant whose reader
// made it, and one participant gets at most kMaxPerParticipant (a client has one; later readers
// of that participant in other partitions get none). When all kMaxPartitions are taken, a new
// client partition takes the place of a writer that no reader matched at the last Reap, else of
// the one least recently used (created or written to), so that a new identity is answered.
class ReplyWriters {
 public:
  static constexpr auto kIdle = std::chrono::seconds(30);
  static constexpr size_t kMaxPartitions = 4096;  // a bound for participants that make up names
  static constexpr size_t kMaxPerParticipant = 4;

  ReplyWriters(const transport::Participant* participant, bool per_client,
               std::optional<transport::Writer<Reply>> shared)
      : participant_(participant), per_client_(per_client), shared_(std::move(shared)) {}

  // Writes `r` to the writer of the partition `to` wrote in (the shared one without client
  // partitions); a reply to a partition without a writer is dropped (no reader there).
  void Send(const Reply& r, const transport::Sender& to) EXCLUDES(mu_) {
    MutexLock l(&mu_);
    if (!per_client_) {
      (void)shared_->Write(r);  // a client that went away is not the server's problem
      return;
    }
    if (auto it = writers_.find(to.partition); it != writers_.end()) {
      it->second.used = Clock::now();
      (void)it->second.writer.Write(r);
    }
  }

  // Creates a writer for each new client partition among the discovered reply readers.
  void Discovered(const std::vector<transport::Subscription>& readers) EXCLUDES(mu_) {
    if (!per_client_) return;
    const auto now = Clock::now();
    for (const transport::Subscription& s : readers) {
      if (s.topic != transport::DefaultTopicName<Reply>()) continue;
      for (const std::string& partition : s.partitions) {
        if (transport::IdentityOfPartition(participant_->partition(), partition).empty()) continue;
        MutexLock l(&mu_);
        if (auto it = writers_.find(partition); it != writers_.end()) {
          it->second.seen = now;  // a new reader: keep it from being reaped before it matches
          continue;
        }
        if (auto n = charged_.find(s.participant);
            n != charged_.end() && n->second >= kMaxPerParticipant) {
          continue;
        }
        if (writers_.size() >= kMaxPartitions) EvictOne();
        Result<transport::Writer<Reply>> w =
            transport::Writer<Reply>::Create(*participant_, "", partition);
        if (!w.ok()) continue;
        writers_.emplace(partition, Entry{std::move(*w), s.participant, now, now, false});
        ++charged_[s.participant];
      }
    }
  }

  // Deletes the writers no reader has matched for kIdle.
  void Reap() EXCLUDES(mu_) {
    if (!per_client_) return;
    const auto now = Clock::now();
    MutexLock l(&mu_);
    for (auto it = writers_.begin(); it != writers_.end();) {
      it->second.unmatched = it->second.writer.MatchedReaders() == 0;
      if (!it->second.unmatched) it->second.seen = now;
      it = now - it->second.seen > kIdle ? Erase(it) : std::next(it);
    }
  }

 private:
  struct Entry {
    transport::Writer<Reply> writer;
    std::string charged_to;  // the participant whose reader made it
    Clock::time_point seen;  // last discovered or matched reader
    Clock::time_point used;  // created or last written to
    bool unmatched;          // no reader matched at the last Reap
  };
  using Entries = std::map<std::string, Entry>;

  Entries::iterator Erase(Entries::iterator it) REQUIRES(mu_) {
    if (auto n = charged_.find(it->second.charged_to); n != charged_.end() && --n->second == 0) {
      charged_.erase(n);
    }
    return writers_.erase(it);
  }

  // Makes room for one writer: an unmatched one first, then the least recently used.
  void EvictOne() REQUIRES(mu_) {
    if (writers_.empty()) return;
    auto victim =
        std::min_element(writers_.begin(), writers_.end(), [](const auto& a, const auto& b) {
          if (a.second.unmatched != b.second.unmatched) return a.second.unmatched;
          return a.second.used < b.second.used;
        });
    Erase(victim);
  }

  const transport::Participant* const participant_;
  const bool per_client_;
  Mutex mu_;
  std::optional<transport::Writer<Reply>> shared_ GUARDED_BY(mu_);
  Entries writers_ GUARDED_BY(mu_);                        // client partition -> its writer
  std::map<std::string, size_t> charged_ GUARDED_BY(mu_);  // participant GUID -> its writers
};

}  // namespace

struct DdsFrontend::Impl {
  // A tracked batch or evaluated run on its way to the committer.
  struct Commit {
    Reply reply;
    transport::Sender to;  // whom to answer
    std::optional<TrackedBatch> tracked;
    std::optional<TrackingService::Ending> ending;
    Clock::time_point received;  // the batch or EndRun taken from DDS
    Clock::time_point handed;    // handed to the committer
  };

  Options options;
  TrackingService* service = nullptr;
  std::unique_ptr<transport::Participant> participant;
  transport::Wakeup wakeup;
  transport::Reader<Request> requests;
  transport::Reader<FrameBatch> batches;
  transport::SubscriptionWatcher discovery;
  ReplyWriters replies;
  std::atomic<bool> stop{false};
  ServiceStages stages;
  RequestHandlers handlers;  // the request thread's, and Resume's on the executor
  ClosableQueue<Commit> commits;
  std::set<std::string> warned;  // other servers warned of (request thread only)
  std::string me;                // this server's participant GUID
  // Which other servers' announcements are real (request thread only): probed from a writer
  // and reader of this participant that exist while another server announces itself here.
  protocol::ServerProber prober;
  std::optional<ProbeEndpoints> probe;
  bool probe_failed = false;  // ProbeEndpoints::Create failed (said once)
  Mutex servers_mu;
  std::vector<std::string> servers GUARDED_BY(servers_mu);  // --shared: the live ones, sorted
  Mutex dropped_mu;
  std::map<std::string, int> dropped GUARDED_BY(dropped_mu);  // fault injection: per participant
  SerialExecutor queries;        // listings and tracks, keyed by client
  SerialExecutor evaluations;    // ending runs' evaluations, keyed by run
  SerialExecutor runs;         // the workers; last, so that it stops first (its jobs use the above)

  // The participant is on the heap: `replies` keeps its address.
  Impl(Options o, TrackingService* s, std::unique_ptr<transport::Participant> p,
       transport::Wakeup w, transport::Reader<Request> rq, transport::Reader<FrameBatch> rb,
       transport::SubscriptionWatcher d, std::optional<transport::Writer<Reply>> shared)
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
        evaluations(LaneThreads(options.workers), "cdkf-evaluate",
                    LaneThreads(options.workers) - 1),
        runs(LaneThreads(options.workers), "cdkf-track", LaneThreads(options.workers) - 1) {}

  void Send(const Reply& r, const transport::Sender& to) EXCLUDES(dropped_mu) {
    if (options.drop_first_replies_for_testing > 0) {
      MutexLock l(&dropped_mu);
      if (dropped[to.participant]++ < options.drop_first_replies_for_testing) return;
    }
    replies.Send(r, to);
  }

  // Who wrote a request or batch, or nullopt for a writer outside the client partitions (there
  // is no one to answer; ignored).
  std::optional<Caller> CallerOf(const transport::Sender& s) const {
    Caller c;
    c.client_id = s.participant;
    if (options.client_partitions) {
      c.identity = transport::IdentityOfPartition(options.dds.partition, s.partition);
      if (c.identity.empty()) return std::nullopt;
    }
    return c;
  }

  // The announcements of the other servers on this partition (peers) that answered a probe of
  // this server (protocol/server_probe.h), probing those due; the probe's writer and reader
  // exist while another server announces itself here. Request thread only.
  std::vector<protocol::ServerAnnouncement> VerifiedServers(
      const std::vector<transport::Peer>& peers) {
    std::vector<protocol::ServerAnnouncement> others;
    for (protocol::ServerAnnouncement& a : protocol::ServersOf(peers, options.dds.partition)) {
      // A server in the other mode reads other partitions: neither answers the other's probes.
      if (a.participant != me && a.client_partitions == options.client_partitions) {
        others.push_back(std::move(a));
      }
    }
    if (others.empty()) {
      probe.reset();
      return {};
    }
    if (!probe) {
      Result<ProbeEndpoints> created =
          ProbeEndpoints::Create(*participant, options.client_partitions);
      if (!created.ok()) {
        if (!probe_failed && options.warn) {
          options.warn("cannot probe the other servers' announcements, so they are ignored: " +
                       created.status().message());
        }
        probe_failed = true;
        return {};
      }
      probe.emplace(std::move(*created));
    }
    prober.TakeAnswers(probe->replies, std::chrono::nanoseconds(0));
    prober.Ask(others, probe->requests, Clock::now());
    return prober.VerifiedOf(others, Clock::now());
  }

  // --shared: the live servers of this store and partition, this one included, by participant
  // GUID, sorted; from the announcements of those that answered a probe, refreshed once a
  // second (an announcement alone is no server: requests it were chosen for would go unanswered).
  void RefreshServers() EXCLUDES(servers_mu) {
    const std::optional<protocol::ServerAnnouncement> mine =
        protocol::DecodeAnnouncement(options.dds.user_data);
    Result<std::vector<transport::Peer>> peers = participant->Peers();
    if (!mine || !peers.ok()) return;
    std::vector<std::string> live = {me};
    for (const protocol::ServerAnnouncement& a : VerifiedServers(*peers)) {
      if (a.store == mine->store && a.partition == mine->partition &&
          a.client_partitions == mine->client_partitions) {
        live.push_back(a.participant);
      }
    }
    std::sort(live.begin(), live.end());
    MutexLock l(&servers_mu);
    servers = std::move(live);
  }

  // Whether this server answers a request of `sender` that no run in memory decides: always
  // alone; with --shared the one of the live servers the sender's GUID picks (FNV-1a, the same
  // in every server), so that a BeginRun or a query is answered once.
  bool Chosen(const transport::Sender& sender) EXCLUDES(servers_mu) {
    if (!options.shared) return true;
    MutexLock l(&servers_mu);
    if (servers.size() <= 1) return true;
    uint64_t h = 1469598103934665603ull;
    for (const unsigned char c : sender.participant) h = (h ^ c) * 1099511628211ull;
    return servers[h % servers.size()] == me;
  }

  // --shared: whether this server answers `req`, so that one server does (server/README.md,
  // "Several servers"), as its kind's RunHolder says (protocol/request_kinds.h). EndRun, Abort and
  // Resume concern a run in progress: its holder answers them; a run no server holds
  // (interrupted: its holder died and its lease ran out) is the addressee's. Every other request
  // is the addressee's. A request that names no server (a client of an earlier version) goes by
  // the sender's GUID over the live servers (Chosen), which can pick none or two while the
  // servers' lists differ.
  bool Answers(const Request& req, protocol::RunHolder holder, const transport::Sender& sender) {
    const bool held = service->HoldsRun(req.run_id);
    const std::string to = protocol::AddresseeOf(req);
    if (to.empty()) {
      if (held) return true;
      return holder == protocol::RunHolder::kHolderOnly ? false : Chosen(sender);
    }
    if (holder != protocol::RunHolder::kNone) {
      if (held) return true;
      // Held by another server (its holder answers), or free: then the addressee answers.
      return to == me && !service->RunningInStore(req.run_id);
    }
    return to == me;
  }

  // Each request where its kind's Lane says (protocol/request_kinds.h); a kind no row has is
  // answered at once (an error).
  void OnRequest(const Request& req, const transport::Sender& sender) {
    const std::optional<Caller> from = CallerOf(sender);
    if (!from) return;
    const protocol::KindInfo* kind = protocol::FindKind(req.kind);
    if (options.shared &&
        !Answers(req, kind ? kind->holder : protocol::RunHolder::kNone, sender)) {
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

  // Checks and tracks a batch on a worker; failures are answered at once, tracked batches go to
  // the committer.
  void TrackBatch(const FrameBatch& b, const transport::Sender& sender, const Caller& from,
                  Clock::time_point received) {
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

  // Evaluates an ending run (on the evaluation executor) and hands it to the committer.
  void EvaluateEnd(const Request& req, const transport::Sender& sender, Caller from,
                   Clock::time_point received) {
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

  void Committer() {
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

  void BatchLoop() {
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

  // A server with another database that joined this partition after the start check (one
  // started with --discovery-ms 0): its clients now get answers from two databases (they refuse
  // them, rpc.cpp). Said once per server, once it answered a probe (an announcement alone is
  // a claim anyone can make).
  void WarnOfOtherServers() {
    if (!options.warn || options.dds.user_data.empty()) return;
    const std::optional<protocol::ServerAnnouncement> mine =
        protocol::DecodeAnnouncement(options.dds.user_data);
    Result<std::vector<transport::Peer>> peers = participant->Peers();
    if (!mine || !peers.ok()) return;
    std::vector<transport::Peer> answered;
    for (const protocol::ServerAnnouncement& a : VerifiedServers(*peers)) {
      for (const transport::Peer& p : *peers) {
        if (p.participant == a.participant) answered.push_back(p);
      }
    }
    for (const protocol::ServerAnnouncement& other : ConflictingServers(answered, *mine)) {
      if (!warned.insert(other.participant).second) continue;
      options.warn(ConflictMessage(other, *mine, options.dds.domain));
    }
  }

  // With client partitions: a reply writer for each client that subscribes.
  void DiscoveryLoop() {
    while (!stop) {
      Result<std::vector<transport::Subscription>> got = discovery.Take(kPoll);
      if (got.ok()) replies.Discovered(*got);
    }
  }
};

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
