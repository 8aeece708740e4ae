// What a cdkf-server tells the domain about itself in DDS discovery (the USER_DATA of its
// participant, transport::DdsConfig::user_data), so that servers and clients find every server
// of a partition without a protocol of their own: a second server with another database refuses
// to start beside the first, and a client refuses to mix the answers of two databases.
//
// The user data is a JSON object, {"cdkf_server": 1, "store": ..., "partition": ...,
// "client_partitions": ..., "shared": ..., "host": ..., "pid": ..., "version": ...}; other
// participants (clients, other programs) carry none or something else and are not servers.
//
// Any participant can write such user data: an announcement is a claim. Servers and clients act
// on one (refuse to start, refuse to mix answers, count it among the live servers, pick it for a
// failover) only once the participant answered a request (server_probe.h).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "cdkf/printable.h"  // EscapedText, as Describe() shows an announced string
#include "cdkf/transport/dds.h"

namespace cdkf::protocol {

struct ServerAnnouncement {
  // The database it serves: servers with the same store share their runs; for SQLite
  // "sqlite:<host>:<absolute path>" (one server per file: storage/database_lock.h).
  std::string store;
  std::string partition;           // its DDS partition (the base one with client partitions)
  bool client_partitions = false;  // it serves "<partition>/<identity>"
  bool shared = false;             // it shares its store with other servers (--shared)
  std::string host;
  int64_t pid = 0;
  std::string version;
  // Not announced: the GUID of the participant that announced it (transport::Peer::participant),
  // set by ServersOf.
  std::string participant;

  // Whether a client or server in DDS partition `p` talks to this server.
  bool Serves(const std::string& p) const;
  // "host H, pid P, store S" for messages; control characters, DEL, bytes above 0x7e and '\\'
  // of the announced strings as \xNN (\\), so that an announcement cannot drive a terminal.
  std::string Describe() const;
};

// Bounds of a decoded announcement [bytes]: larger user data, or a longer field, is not one.
inline constexpr size_t kMaxAnnouncementBytes = 8192;
inline constexpr size_t kMaxAnnouncedStore = 4096 + 512;  // "sqlite:<host>:" + PATH_MAX
inline constexpr size_t kMaxAnnouncedPartition = 512;
inline constexpr size_t kMaxAnnouncedHost = 255;
inline constexpr size_t kMaxAnnouncedVersion = 64;

std::string EncodeAnnouncement(const ServerAnnouncement& a);
// nullopt unless `user_data` is a server's announcement within the bounds above.
std::optional<ServerAnnouncement> DecodeAnnouncement(const std::string& user_data);

// The servers among `peers` that serve partition `partition`.
std::vector<ServerAnnouncement> ServersOf(const std::vector<transport::Peer>& peers,
                                          const std::string& partition);

}  // namespace cdkf::protocol
