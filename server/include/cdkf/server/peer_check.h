// Before a cdkf-server changes anything, it looks for other servers on its DDS domain (their
// protocol::ServerAnnouncement in discovery): one serving the same partition, in the same mode,
// with another database would split the lab's runs between two databases and answer half of every
// client's queries. Then this one refuses to start and names the other.
#pragma once

#include <chrono>
#include <optional>
#include <vector>
#include <string>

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

// The first server among `peers` that serves `me`'s partition, in the same mode, with another
// database; nullopt when none does.
std::optional<protocol::ServerAnnouncement> ConflictingServer(
    const std::vector<transport::Peer>& peers, const protocol::ServerAnnouncement& me);
// The refusal (or warning) naming it.
std::string ConflictMessage(const protocol::ServerAnnouncement& other,
                            const protocol::ServerAnnouncement& me, uint32_t domain);

// Joins the domain as `me` (dds.user_data is set from it) for up to `look` and returns
// InvalidArgument "another cdkf-server serves partition 'P' with another database (host H, pid
// P, store S): ..." as soon as discovery shows one; OK after `look` without. The errors of
// joining DDS are returned as they are.
Status CheckNoOtherServer(transport::DdsConfig dds, const protocol::ServerAnnouncement& me,
                          std::chrono::milliseconds look);

}  // namespace cdkf::server
