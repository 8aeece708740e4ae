// DdsFrontend::Impl: the DDS front end's state and threads (server/README.md, "The threads").
// Private to server/src: dds_frontend.cpp runs the requests, the batches and the committer,
// dds_frontend_peers.cpp decides which of several servers answers.
#pragma once

#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "cdkf/mutex.h"
#include "cdkf/protocol/request_kinds.h"
#include "cdkf/protocol/server_probe.h"
#include "cdkf/server/dds_frontend.h"
#include "cdkf/server/peer_check.h"
#include "cdkf/server/serial_executor.h"
#include "closable_queue.h"
#include "reply_writers.h"
#include "request_handlers.h"
#include "service_stages.h"

namespace cdkf::server {

struct DdsFrontend::Impl {
  // A tracked batch or evaluated run on its way to the committer.
  struct Commit {
    transport::Reply reply;
    transport::Sender to;  // whom to answer
    std::optional<TrackedBatch> tracked;
    std::optional<TrackingService::Ending> ending;
    std::chrono::steady_clock::time_point received;  // the batch or EndRun taken from DDS
    std::chrono::steady_clock::time_point handed;    // handed to the committer
  };

  Options options;
  TrackingService* service = nullptr;
  std::unique_ptr<transport::Participant> participant;
  transport::Wakeup wakeup;
  transport::Reader<transport::Request> requests;
  transport::Reader<transport::FrameBatch> batches;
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
  SerialExecutor queries;      // listings and tracks, keyed by client
  SerialExecutor evaluations;  // ending runs' evaluations, keyed by run
  SerialExecutor runs;         // the workers; last, so that it stops first (its jobs use the above)

  // The participant is on the heap: `replies` keeps its address.
  Impl(Options o, TrackingService* s, std::unique_ptr<transport::Participant> p,
       transport::Wakeup w, transport::Reader<transport::Request> rq,
       transport::Reader<transport::FrameBatch> rb, transport::SubscriptionWatcher d,
       std::optional<transport::Writer<transport::Reply>> shared);

  // Answers `to` (Options::drop_first_replies_for_testing, a fault injection, drops the first
  // replies to each participant).
  void Send(const transport::Reply& r, const transport::Sender& to) EXCLUDES(dropped_mu);

  // Who wrote a request or batch, or nullopt for a writer outside the client partitions (there
  // is no one to answer; ignored).
  std::optional<Caller> CallerOf(const transport::Sender& s) const;

  // Each request where its kind's Lane says (protocol/request_kinds.h); a kind no row has is
  // answered at once (an error).
  void OnRequest(const transport::Request& req, const transport::Sender& sender);

  // Checks and tracks a batch on a worker; failures are answered at once, tracked batches go to
  // the committer.
  void TrackBatch(const transport::FrameBatch& b, const transport::Sender& sender,
                  const Caller& from, std::chrono::steady_clock::time_point received);

  // Evaluates an ending run (on the evaluation executor) and hands it to the committer.
  void EvaluateEnd(const transport::Request& req, const transport::Sender& sender, Caller from,
                   std::chrono::steady_clock::time_point received);

  // The committer thread: commits the tracked batches and ended runs in the order they were
  // handed over (the one store writer) and answers each.
  void Committer();

  // The batch thread: takes batches from DDS and hands each to its run's worker.
  void BatchLoop();

  // With client partitions: a reply writer for each client that subscribes.
  void DiscoveryLoop();

  // ---- The other servers on the partition (dds_frontend_peers.cpp) ----

  // The announcements of the other servers on this partition (peers) that answered a probe of
  // this server (protocol/server_probe.h), probing those due; the probe's writer and reader
  // exist while another server announces itself here. Request thread only.
  std::vector<protocol::ServerAnnouncement> VerifiedServers(
      const std::vector<transport::Peer>& peers);

  // --shared: the live servers of this store and partition, this one included, by participant
  // GUID, sorted; from the announcements of those that answered a probe, refreshed once a
  // second (an announcement alone is no server: requests it were chosen for would go unanswered).
  void RefreshServers() EXCLUDES(servers_mu);

  // Whether this server answers a request of `sender` that no run in memory decides: always
  // alone; with --shared the one of the live servers the sender's GUID picks (FNV-1a, the same
  // in every server), so that a BeginRun or a query is answered once.
  bool Chosen(const transport::Sender& sender) EXCLUDES(servers_mu);

  // --shared: whether this server answers `req`, so that one server does (server/README.md,
  // "Several servers"), as its kind's RunHolder says (protocol/request_kinds.h). EndRun, Abort and
  // Resume concern a run in progress: its holder answers them; a run no server holds
  // (interrupted: its holder died and its lease ran out) is the addressee's. Every other request
  // is the addressee's. A request that names no server (a client of an earlier version) goes by
  // the sender's GUID over the live servers (Chosen), which can pick none or two while the
  // servers' lists differ.
  bool Answers(const transport::Request& req, protocol::RunHolder holder,
               const transport::Sender& sender);

  // A server with another database that joined this partition after the start check (one
  // started with --discovery-ms 0): its clients now get answers from two databases (they refuse
  // them, rpc.cpp). Said once per server, once it answered a probe (an announcement alone is
  // a claim anyone can make).
  void WarnOfOtherServers();
};

}  // namespace cdkf::server
