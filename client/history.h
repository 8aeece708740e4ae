// Where the query commands (runs, summary, show, compare, tracks, export) read a run's history:
// cdkf-server over DDS, or a database file read-only (--db FILE), since a lab copies databases
// around. Both answer in the same typed replies (protocol/messages.h), so a command prints the
// same from either: the file's answers come from the same query code as the server's
// (protocol/run_query.h, storage::GetTracksOrWhy).
#pragma once

#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "cdkf/protocol/messages.h"
#include "cdkf/status.h"
#include "cdkf/storage/run_input.h"
#include "commands.h"

namespace cdkf::client {

class History {
 public:
  virtual ~History() = default;
  // Errors as a Status whose exit code (ExitCodeOf) is the service commands': 3 when no server
  // answered, 4 for an error answer (a run that does not exist, a bad filter).
  virtual Result<protocol::QueryRunsReply> Runs(const protocol::QueryRunsRequest& request) = 0;
  virtual Result<protocol::SummaryReply> Summary(int64_t run) = 0;
  virtual Result<protocol::TracksReply> Tracks(const protocol::TracksRequest& request) = 0;
  // The frames of one sequence the run was given, as the store kept them (every agent's
  // detections and pose, the ground truth), in frame order: from a database file, or paged
  // from cdkf-server (InputsRequest).
  virtual Result<std::vector<storage::FrameInput>> Inputs(int64_t run,
                                                          const std::string& sequence) = 0;
  // Where the answers come from, for messages: "cdkf-server" or the file.
  virtual std::string Source() const = 0;
};

// The history the options name: the file of --db, else the service. nullptr after printing
// "cdkf <cmd>: <why>" (*code is then kExitUsage: a file that cannot be opened, bad options).
std::unique_ptr<History> OpenHistory(const ConnectionArgs& a, std::ostream& err, const char* cmd,
                                     int* code);

// The --db option of a query command.
void AddDbOption(CLI::App* cmd, ConnectionArgs& a);

}  // namespace cdkf::client
