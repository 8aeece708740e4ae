// The typed messages of cdkf's request/reply protocol, shared by cdkf-server and the cdkf client.
//
// On the wire (transport/dds.h, schema/README.md "Wire schema") a Request carries a kind, a run
// id and a JSON body, and a Reply echoes (client_id, request_id) with a code, a message, a run
// id, a frame count and a JSON body. Above this header nobody sees those JSON bodies: every
// request kind is a struct here with its reply struct, and EncodeRequest / DecodeRequest /
// EncodeReply / DecodeReply are the one place that turns them into wire values and back.
// A decoding error is an InvalidArgument (a bad request body) or Corruption (a bad reply body)
// whose message names the message and the field: "begin_run request: iou: expected a number,
// got string".
//
// Compatibility: the JSON bodies are those of protocol version 1 field for field (kWireVersion),
// plus the optional run credential of ownership (BeginRun's reply, EndRun, Abort, Resume), which
// a version-1 peer ignores.
// A field missing from a body takes its default below, a field nobody knows is ignored, so a
// client and a server of different versions interoperate as long as they agree on these fields;
// a new field is added with a default, never renamed. Changing the meaning of a field bumps
// kWireVersion (the status reply reports it).
//
// Adding a request kind: its number in transport::RequestKind (the wire's numbering), a struct
// pair here, and one row in the table of request kinds (request_kinds.h), which the codecs, the
// server's dispatch and routing and the client follow; then the request's fields in its
// VisitFields (protocol/src/message_fields.h: encoder and decoder both) and one handler,
// RequestHandlers::Answer (server/src/request_handlers.cpp; server/README.md).
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "cdkf/protocol/latency_histogram.h"
#include "cdkf/status.h"
#include "cdkf/storage/run_input.h"
#include "cdkf/storage/run_store.h"
#include "cdkf/transport/dds.h"

namespace cdkf::protocol {

inline constexpr int kWireVersion = 1;

using transport::RequestKind;

// Values of Reply::code.
enum ReplyCode : int32_t { kOk = 0, kBadRequest = 1, kNotFound = 2, kInternal = 3 };

// The reply code of a status (InvalidArgument -> kBadRequest, NotFound -> kNotFound, any other
// error -> kInternal), and back: the Status a client sees for an error reply.
int32_t ReplyCodeOf(const Status& status);
Status StatusOfReply(const transport::Reply& reply);

// ---- Requests and their replies ------------------------------------------------------------

struct BeginRunReply {
  int64_t run_id = 0;
  // The run's credential: another client (a `cdkf submit --resume` in a new process, `cdkf
  // abort`) presents it to change the run. "" from a server before ownership.
  std::string credential;
};
// Begins a run. A resent BeginRun (same client and request id) gets the same run.
// An agent a run ran on, as the client named it: its name, its detection folder as given and
// the folder that resolved to on the client's machine.
struct AgentSource {
  std::string name;
  std::string folder;
  std::string absolute;
  friend bool operator==(const AgentSource&, const AgentSource&) = default;
};
inline constexpr size_t kMaxAgentSources = 16;        // as the server's --max-agents default
inline constexpr size_t kMaxAgentSourceBytes = 1024;  // each string
// [{"name", "folder", "absolute"}, ...]; InvalidArgument "<what>[i].<field>: ..." for anything
// else (not an array, more than kMaxAgentSources, a missing or long field, a control character).
nlohmann::json AgentsToJson(const std::vector<AgentSource>& agents);
Result<std::vector<AgentSource>> AgentsFromJson(const nlohmann::json& j, const std::string& what);

struct BeginRunRequest {
  std::string name;
  std::string preset = "cdkf";  // used when config is empty
  std::string config;           // a JSON tracker configuration (dataset/config.h); "" = preset
  std::string dataset;          // free text
  std::string protocol = "3d";  // the protocol the run is reported in ("3d" or "ab3dmot")
  double iou = 0.25;            // [1] IoU threshold of matches
  // History metadata (storage::RunInfo): tags, a note, and where the run came from.
  std::map<std::string, std::string> tags;
  std::string note;
  std::string client_version;
  std::string source_commit;
  std::vector<AgentSource> agents;  // [] = not given (an earlier client, or in process)
  // A random key of the client's (at most kMaxRequestKeyBytes): a BeginRun sent again with the
  // same key by the same owner gets the run begun the first time, with its credential, so that
  // a lost reply does not leave a run nobody holds the credential of. "" = none.
  std::string request_key;
};
inline constexpr size_t kMaxRequestKeyBytes = 128;

struct EndRunReply {
  std::string evaluation_json;  // the evaluation document (schema/README.md)
  int64_t frames = 0;           // [count] frames of the run stored
};
// Ends a run after its batches: evaluates and completes it.
struct EndRunRequest {
  int64_t run_id = 0;
  std::string credential;  // needed unless the sender owns the run
};

struct AbortReply {};
// Stores a run as failed with {"aborted": reason} (or {"abandoned": ...}) as its evaluation.
struct AbortRequest {
  int64_t run_id = 0;
  std::string reason = "aborted by the client";
  std::string credential;  // needed unless the sender owns the run
};

struct QueryRunsReply {
  std::vector<storage::RunRow> runs;  // without their configuration (RunInfo::config_json)
  // The listing form (the request's `listing`): each run's headline metrics in its own protocol
  // (the keys of dataset::kSummaryMetrics that its stored evaluation has: protocol/run_query.h;
  // empty for a run without metrics), parallel to runs,
  // and how many runs passed the filters before offset and limit cut the page.
  bool listing = false;
  std::vector<std::map<std::string, double>> metrics;
  // With the request's `columns`: each run's value of each column key that it has one for (a
  // number, or text), parallel to runs; empty without columns, or from an earlier server.
  std::vector<std::map<std::string, std::variant<double, std::string>>> columns;
  int64_t total = 0;
  int64_t offset = 0;
};
// Lists runs: name contains `name`, exactly `preset`, in `status` ("" = any of each); with
// `listing`, also the history filters below, a sort and a page, and the reply in its listing
// form. A server of an earlier version ignores what it does not know and answers the plain form
// (a JSON array): the client then knows that it applied only the first three filters.
struct QueryRunsRequest {
  std::string name;
  std::string preset;
  std::string status;  // a storage::RunStatus name, or ""
  bool listing = false;
  std::string since;               // [UTC ISO-8601] created at or after it
  std::string dataset;             // the data set contains it
  std::vector<std::string> tags;   // "KEY" (has the tag) or "KEY=VALUE"
  std::vector<std::string> where;  // conditions "KEY OP VALUE" (protocol/run_query.h)
  std::string sort = "id";         // "KEY" or "KEY:desc"
  int64_t limit = 0;               // [count] at most this many runs; 0 = all
  int64_t offset = 0;              // [count] skip this many first
  // Keys (as `where` takes, and "tags") whose values the reply carries for each run
  // (QueryRunsReply::columns; cdkf runs --columns).
  std::vector<std::string> columns;
};

struct SummaryReply {
  storage::RunRow run;
  std::string evaluation_json;  // "" while the run has no evaluation (JSON null on the wire)
};
// A summary reply's evaluation and configuration as its wire body has them: the evaluation null
// when the run has none (or, never so from a server, one that is not JSON); the configuration
// null for none, the text for one that is not JSON (a configuration the server stored is always
// an object).
nlohmann::json SummaryEvaluation(const SummaryReply& r);
nlohmann::json SummaryConfig(const SummaryReply& r);
struct SummaryRequest {
  int64_t run_id = 0;
};

struct UpdateRunReply {
  storage::RunRow run;  // the run after the change, without its configuration
};
// Changes a run's tags and note (storage::RunMetadataChange), in any status.
struct UpdateRunRequest {
  int64_t run_id = 0;
  std::map<std::string, std::string> set_tags;
  std::vector<std::string> remove_tags;
  std::optional<std::string> note;
  std::string credential;  // needed unless the sender owns the run
};

struct DeleteRunReply {};
// Deletes a run that is not running, with everything stored of it.
struct DeleteRunRequest {
  int64_t run_id = 0;
  std::string credential;  // needed unless the sender owns the run
};

struct StatusReply {
  std::string version;               // the server's software version
  std::vector<int64_t> active_runs;  // runs begun and not ended
  int workers = 0;                   // runs tracked in parallel
  // Latency histograms of the stages of a batch and an EndRun since the server started, in the
  // order a batch passes them (server/README.md says what each spans).
  std::vector<std::pair<std::string, LatencyHistogram::Snapshot>> stages;
};
struct StatusRequest {};

struct TracksReply {
  std::vector<storage::TrackRow> tracks;  // of the requested sequence (TrackRow::sequence is
                                          // not on the wire: empty when decoded)
};
struct TracksRequest {
  int64_t run_id = 0;
  std::string sequence;
  int frame = -1;  // -1 = every frame
};

// A page of a run's stored input frames (every agent's pose and detections, the ground truth),
// as the run store keeps them for a replay: the frames of one sequence from `first` on, in frame
// order, at most max_frames of them (the server takes at most kMaxInputFramesPerReply).
inline constexpr int kMaxInputFramesPerReply = 200;
struct InputsReply {
  std::vector<storage::FrameInput> frames;
  int next = -1;  // the frame the next page starts at; -1 = this was the last page
};
struct InputsRequest {
  int64_t run_id = 0;
  std::string sequence;
  int first = 0;
  int max_frames = kMaxInputFramesPerReply;
};

struct ResumeReply {
  int64_t next_batch = 0;  // the number of the next batch to send
  int64_t frames = 0;      // [count] frames of the run stored so far
  std::string sequence;    // the last committed frame ("" and -1 when none)
  int frame = -1;
  bool replayed = false;  // false: the run was still in progress and nothing was rebuilt
};
// Continues an interrupted or failed run (or says where a run in progress stands).
struct ResumeRequest {
  int64_t run_id = 0;
  std::string credential;  // needed unless the sender owns the run; the sender becomes its owner
};

// The acknowledgement of a FrameBatch (its Reply).
struct BatchAck {
  int64_t batch = 0;
  bool duplicate = false;  // committed before; nothing was redone
  int64_t frames = 0;      // [count] frames of the run stored so far
};

// ---- Codecs ----------------------------------------------------------------------------------

// A request as a wire Request (kind, run id, body); the caller sets client and request ids. For
// every request type of the table (request_kinds.h).
template <typename T>
transport::Request EncodeRequest(const T& r);

// Addressing, where several servers share one store (cdkf-server --shared): a client names the
// server it asks in the body's optional "server" field, that server's participant GUID
// (transport::Peer::participant), and only that server answers, unless another one holds the
// request's run (server/README.md, "Several servers"). A server of one store alone ignores it,
// and so does a server of an earlier version (an unknown field).
// Sets the field, keeping the rest of the body (an empty body becomes {"server": ...}).
void AddressTo(const std::string& server, transport::Request* request);
// The addressee, or "" when the request names none (or its body is not a JSON object).
std::string AddresseeOf(const transport::Request& request);

// A wire Request's run id and body as T (REQUIRES: the request's kind is
// RequestTraits<T>::kKind); InvalidArgument naming the field for a bad body.
template <typename T>
Result<T> DecodeRequest(const transport::Request& request);

// A reply's body and envelope fields (run id, frame count) into `reply`, whose ids and code the
// caller sets. For every reply type of the table (request_kinds.h) and BatchAck.
template <typename T>
void EncodeReply(const T& r, transport::Reply* reply);

// A successful wire Reply as T; Corruption naming the field for a malformed body (a reply of
// another server version or a forged one). REQUIRES: reply.code == kOk.
template <typename T>
Result<T> DecodeReply(const transport::Reply& reply);

}  // namespace cdkf::protocol
