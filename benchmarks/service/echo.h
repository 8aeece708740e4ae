// The echo peer of cdkf_service_bench's dds phase (this program with --echo): answers every
// Request with an OK Reply (BeginRun with a new run id) and every FrameBatch with the ack the
// server would send, straight from the reading thread, so that the dds phase measures the
// transport with the client's code, QoS and sizes and no server work.
#pragma once

#include "options.h"

namespace cdkf::bench {

// Serves on o.domain / o.partition until SIGTERM or SIGINT; logs "echo ready" once it reads.
int RunEcho(const Options& o);

}  // namespace cdkf::bench
