// Request/reply over Cyclone DDS for the cdkf client: a Session joins DDS, correlates replies by
// (client_id, request_id), retries a request that is not answered within the timeout, and
// streams frame batches with a window of batches in flight, resending any batch whose
// acknowledgement does not come in time. Not thread-safe: one Session per thread.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cdkf/status.h"
#include "cdkf/transport/dds.h"

namespace cdkf::client {

// Exit codes of the service commands.
enum ExitCode { kExitOk = 0, kExitUsage = 2, kExitNoServer = 3, kExitServerError = 4 };

struct RpcError {
  int exit_code = kExitServerError;
  std::string message;
};

class Session {
 public:
  static Result<std::unique_ptr<Session>> Create(const transport::DdsConfig& config,
                                                 std::chrono::milliseconds timeout, int retries);

  // Sends the request and waits for its reply. On failure `error` says why (no server within
  // the timeout -> kExitNoServer; an error reply -> kExitServerError with its message).
  bool Call(transport::Request request, transport::Reply* reply, RpcError* error);

  // Streams batches (their batch numbers are used as given) with up to `window` in flight.
  // `on_ack` is called for every acknowledgement as it arrives, with the batches still in flight.
  bool Stream(std::vector<transport::FrameBatch> batches, int window,
              const std::function<void(const transport::Reply&, size_t in_flight)>& on_ack,
              RpcError* error);

 private:
  Session() = default;
  bool WaitForServer(RpcError* error);

  std::string client_id_;
  int64_t next_request_ = 1;
  std::chrono::milliseconds timeout_{5000};
  int retries_ = 2;
  bool server_seen_ = false;
  std::unique_ptr<transport::Participant> participant_;
  std::unique_ptr<transport::Writer<transport::Request>> requests_;
  std::unique_ptr<transport::Writer<transport::FrameBatch>> batches_;
  std::unique_ptr<transport::Reader<transport::Reply>> replies_;
};

}  // namespace cdkf::client
