// The table of request kinds: one row per kind of request cdkf-server answers, the one place
// (besides the request and reply structs in messages.h) where a kind is declared. The row says
// the kind's number on the wire (its transport::RequestKind enumerator), its name (in decoding
// errors: "begin_run request: ..."), its request and reply types, where the server runs it
// (Lane) and which of several servers sharing a store answers it (RunHolder). The codecs
// (messages.cpp), the server's dispatch (server/src/request_handlers.cpp) and routing
// (server/src/dds_frontend.cpp), the client's typed Session::Ask (client/rpc.h) and the wire
// fuzzer all follow it.
#pragma once

#include <cstdint>
#include <type_traits>

#include "cdkf/protocol/messages.h"

namespace cdkf::protocol {

// Where the server runs a request (server/README.md, "Threads").
enum class Lane {
  kRequestThread,  // answered at once on the request thread (short)
  kQueries,        // on the queries executor, keyed by client: it reads much of the store
  kRunJobs,        // on the run's executor, behind the run's earlier jobs (a resume's replay)
  kEndRun,         // behind the run's batches, evaluated on the evaluation executor and answered
                   // by the committer after the run's last commit (not a RequestHandlers kind)
};

// Which server answers where several share a store (cdkf-server --shared; server/README.md,
// "Several servers"). The server holding the request's run in memory always answers.
enum class RunHolder {
  kNone,         // otherwise the addressee; unaddressed, the server the sender's GUID picks
  kHolderFirst,  // a run in progress: otherwise the addressee if no server runs it; unaddressed,
                 // the server the sender's GUID picks
  kHolderOnly,   // as kHolderFirst, but unaddressed only the holder answers
};

// X(enumerator of transport::RequestKind, name, request, reply, Lane, RunHolder)
#define CDKF_REQUEST_KINDS(X)                                                          \
  X(kBeginRun, "begin_run", BeginRunRequest, BeginRunReply, kRequestThread, kNone)     \
  X(kEndRun, "end_run", EndRunRequest, EndRunReply, kEndRun, kHolderOnly)              \
  X(kAbort, "abort", AbortRequest, AbortReply, kRunJobs, kHolderOnly)                  \
  X(kQueryRuns, "query_runs", QueryRunsRequest, QueryRunsReply, kQueries, kNone)       \
  X(kSummary, "summary", SummaryRequest, SummaryReply, kRequestThread, kNone)          \
  X(kStatus, "status", StatusRequest, StatusReply, kRequestThread, kNone)              \
  X(kTracks, "tracks", TracksRequest, TracksReply, kQueries, kNone)                    \
  X(kResume, "resume", ResumeRequest, ResumeReply, kRunJobs, kHolderFirst)             \
  X(kUpdateRun, "update_run", UpdateRunRequest, UpdateRunReply, kRequestThread, kNone) \
  X(kDeleteRun, "delete_run", DeleteRunRequest, DeleteRunReply, kRunJobs, kNone)       \
  X(kInputs, "inputs", InputsRequest, InputsReply, kQueries, kNone)

// A request type's row: RequestTraits<BeginRunRequest>::kKind, ::kName, ::Reply, ::kLane,
// ::kHolder.
template <typename Request>
struct RequestTraits;
#define CDKF_REQUEST_TRAITS(kind, name, Req, Rep, lane, holder) \
  template <>                                                   \
  struct RequestTraits<Req> {                                   \
    static constexpr RequestKind kKind = RequestKind::kind;     \
    static constexpr const char* kName = name;                  \
    using Reply = Rep;                                          \
    static constexpr Lane kLane = Lane::lane;                   \
    static constexpr RunHolder kHolder = RunHolder::holder;     \
  };
CDKF_REQUEST_KINDS(CDKF_REQUEST_TRAITS)
#undef CDKF_REQUEST_TRAITS

template <typename Request>
using ReplyOf = typename RequestTraits<Request>::Reply;

// A kind's row as values, for a wire Request's kind number.
struct KindInfo {
  RequestKind kind;
  const char* name;
  Lane lane;
  RunHolder holder;
};
// The row of `kind`, or nullptr for a number no row has.
inline const KindInfo* FindKind(int32_t kind) {
#define CDKF_KIND_INFO(k, name, Req, Rep, lane, holder) \
  {RequestKind::k, name, Lane::lane, RunHolder::holder},
  static constexpr KindInfo kKinds[] = {CDKF_REQUEST_KINDS(CDKF_KIND_INFO)};
#undef CDKF_KIND_INFO
  for (const KindInfo& k : kKinds) {
    if (static_cast<int32_t>(k.kind) == kind) return &k;
  }
  return nullptr;
}

// Calls f(std::type_identity<Request>{}) with the request type of `kind`; false (f not called)
// for a number no row has.
template <typename F>
bool VisitKind(int32_t kind, F&& f) {
  switch (static_cast<RequestKind>(kind)) {
#define CDKF_VISIT_KIND(k, name, Req, Rep, lane, holder) \
  case RequestKind::k:                                   \
    f(std::type_identity<Req>{});                        \
    return true;
    CDKF_REQUEST_KINDS(CDKF_VISIT_KIND)
#undef CDKF_VISIT_KIND
  }
  return false;
}

// Calls f(std::type_identity<Request>{}) for every row, in the table's order.
template <typename F>
void ForEachKind(F&& f) {
#define CDKF_EACH_KIND(k, name, Req, Rep, lane, holder) f(std::type_identity<Req>{});
  CDKF_REQUEST_KINDS(CDKF_EACH_KIND)
#undef CDKF_EACH_KIND
}

}  // namespace cdkf::protocol
