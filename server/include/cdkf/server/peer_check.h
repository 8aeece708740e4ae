// Before a cdkf-server changes anything, it looks for other servers on its DDS domain (their
// protocol::ServerAnnouncement in discovery): one serving the same partition, in the same mode,
// with another database would split the lab's runs between two databases and answer half of every
// client's queries. Then this one refuses to start and names the other; but only once the other
// has answered: any participant can announce a server (protocol/server_probe.h).
#pragma once

#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "cdkf/protocol/announcement.h"
#include "cdkf/status.h"
#include "cdkf/transport/dds.h"

namespace cdkf::server {

// The announcement of a server on the SQLite database `db_path` with these DDS settings (store
// "sqlite:<host>:<absolute path>").
protocol::ServerAnnouncement SqliteServerAnnouncement(const std::string& db_path,
                                                      const transport::DdsConfig& dds,
                                                      bool client_partitions,
                                                      const std::string& version);

// The servers among `peers` that serve `me`'s partition, in the same mode, with another
// database, with their participant GUIDs (announcements only: ServerProber says which are real).
std::vector<protocol::ServerAnnouncement> ConflictingServers(
    const std::vector<transport::Peer>& peers, const protocol::ServerAnnouncement& me);
// The refusal (or warning) naming it.
std::string ConflictMessage(const protocol::ServerAnnouncement& other,
                            const protocol::ServerAnnouncement& me, uint32_t domain);

// The identity of the client partition "<partition>/cdkf-server-probe" in which a server with
// client partitions probes other servers (they answer only in client partitions).
inline constexpr char kProbeIdentity[] = "cdkf-server-probe";

// A request writer and a reply reader of a server's participant to probe other servers with
// (protocol::ServerProber): in its partition, or in the client partition of kProbeIdentity.
struct ProbeEndpoints {
  static Result<ProbeEndpoints> Create(const transport::Participant& participant,
                                       bool client_partitions);
  transport::Writer<transport::Request> requests;
  transport::Reader<transport::Reply> replies;
};

// Joins the domain as `me` (dds.user_data is set from it) for up to `look` and returns
// InvalidArgument "another cdkf-server serves partition 'P' with another database (host H, pid
// P, store S): ..." as soon as such a server answers a probe from its own participant
// (protocol/server_probe.h); OK after `look` without one. An announcement of such a server that
// has not answered by then is given up to kProbeGrace more to answer, then ignored, and `warn`
// (if set) is told of it. The errors of joining DDS are returned as they are.
inline constexpr std::chrono::seconds kProbeGrace{2};
Status CheckNoOtherServer(transport::DdsConfig dds, const protocol::ServerAnnouncement& me,
                          std::chrono::milliseconds look,
                          const std::function<void(const std::string&)>& warn = nullptr);

}  // namespace cdkf::server
