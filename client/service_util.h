// Helpers of the commands that talk to cdkf-server (submit, runs, summary, ..., gate --run,
// report RUN): the DDS settings of the service options, a Session, and one request/reply with
// its JSON body.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <memory>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "rpc.h"

namespace cdkf::client {

transport::DdsConfig DdsConfigOf(const ServiceArgs& a);

// A Session with the service options; nullptr after printing "cdkf <cmd>: <why>" (*code is then
// kExitUsage).
std::unique_ptr<Session> Connect(const ServiceArgs& a, std::ostream& err, const char* cmd,
                                 int* code);

// Sends one request and parses the reply body as JSON into *out (null for an empty body).
// Returns kExitOk, or the failure's exit code after printing "cdkf <cmd>: <message>".
int Ask(Session& session, transport::RequestKind kind, int64_t run, const nlohmann::json& body,
        const char* cmd, nlohmann::json* out, std::ostream& err);

}  // namespace cdkf::client
