// Helpers of the commands that talk to cdkf-server (submit, runs, summary, ..., gate --run,
// report RUN): the DDS settings of the service options, a Session, and one request/reply with
// its JSON body.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

#include "commands.h"
#include "rpc.h"

namespace cdkf::client {

// --credentials, the DDS options and --json: what every service command takes.
void AddServiceOptions(CLI::App* cmd, ConnectionArgs& a);

// The options that reach the service: --dds-config, --domain, --partition, --identity,
// --timeout.
void AddDdsOptions(CLI::App* cmd, ConnectionArgs& a);

// The DDS settings of the options: the partition is the client partition with an identity.
transport::DdsConfig DdsConfigOf(const ConnectionArgs& a);

// A Session with the service options (the options' `session` when one is given); nullptr after
// printing "cdkf <cmd>: <why>" (*code is then kExitUsage).
std::shared_ptr<Session> Connect(const ConnectionArgs& a, std::ostream& err, const char* cmd,
                                 int* code);

// Begins a run so that a lost reply cannot orphan it: the request carries a random request key
// (unless it has one), and when no server answers (IoError) it is sent again, in a new request
// with the same key, which the server answers with the run begun the first time. A refusal for
// beginning too fast ("retry in S s") is retried after S seconds, for up to a minute in all.
Result<protocol::BeginRunReply> BeginRunOnce(Session& session, protocol::BeginRunRequest begin);

// The string `key` of a JSON object from a server or a file, "" when it is absent or not a string.
inline std::string TextOf(const nlohmann::json& j, const char* key) {
  if (!j.is_object()) return "";
  const auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : "";
}

// Prints "cdkf <cmd>: <message>" and returns the failure's exit code (ExitCodeOf).
inline int Fail(std::ostream& err, const char* cmd, const Status& s) {
  err << "cdkf " << cmd << ": " << s.message() << "\n";
  return ExitCodeOf(s);
}

// Sends one typed request (protocol/messages.h) and puts its reply in *out. Returns kExitOk, or
// the failure's exit code (ExitCodeOf) after printing "cdkf <cmd>: <message>".
template <typename Request>
int Ask(Session& session, const Request& request, const char* cmd, protocol::ReplyOf<Request>* out,
        std::ostream& err) {
  Result<protocol::ReplyOf<Request>> reply = session.Ask(request);
  if (!reply.ok()) {
    err << "cdkf " << cmd << ": " << reply.status().message() << "\n";
    return ExitCodeOf(reply.status());
  }
  *out = std::move(*reply);
  return kExitOk;
}

// A typed reply as the JSON of its wire body, which is what --json prints (null for none).
template <typename Reply>
nlohmann::json ReplyJson(const Reply& r) {
  transport::Reply wire;
  protocol::EncodeReply(r, &wire);
  return wire.body.empty() ? nlohmann::json(nullptr) : nlohmann::json::parse(wire.body);
}

// Whether a stored evaluation document is of a run that was not evaluated (no frame with
// ground truth; server/include/cdkf/server/evaluation.h), with the server's reason in *why.
// A document of an earlier server (without "evaluated") is evaluated when it has metrics.
inline bool NotEvaluated(const nlohmann::json& evaluation, std::string* why) {
  if (!evaluation.is_object()) return false;
  const auto it = evaluation.find("evaluated");
  if (it == evaluation.end() || !it->is_boolean() || it->get<bool>()) return false;
  const auto reason = evaluation.find("not_evaluated");
  *why = reason != evaluation.end() && reason->is_string() ? reason->get<std::string>()
                                                           : std::string("no ground truth");
  return true;
}

// A run's stored evaluation as text: its metrics table (a row per scope and protocol: overall,
// then each sequence with `per_sequence`; CSV with `csv`) and the sequences not evaluated, or why
// it has no metrics (not finished, aborted, failed, not evaluated).
void PrintEvaluation(const nlohmann::json& evaluation, bool per_sequence, bool csv,
                     std::ostream& out);

// The summary (run and evaluation) of a run, as ReplyJson.
int FetchSummary(Session& session, int64_t run, const char* cmd, nlohmann::json* summary,
                 std::ostream& err);

}  // namespace cdkf::client
