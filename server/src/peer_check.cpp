#include "cdkf/server/peer_check.h"

#include <unistd.h>

#include <filesystem>
#include <thread>

namespace cdkf::server {

protocol::ServerAnnouncement SqliteServerAnnouncement(const std::string& db_path,
                                                      const transport::DdsConfig& dds,
                                                      bool client_partitions,
                                                      const std::string& version) {
  char host[256] = "unknown";
  (void)::gethostname(host, sizeof host - 1);
  std::error_code ec;
  std::filesystem::path path = std::filesystem::weakly_canonical(db_path, ec);
  if (ec) path = std::filesystem::absolute(db_path, ec);
  protocol::ServerAnnouncement a;
  a.store = "sqlite:" + std::string(host) + ":" + path.string();
  a.partition = dds.partition;
  a.client_partitions = client_partitions;
  a.host = host;
  a.pid = ::getpid();
  a.version = version;
  return a;
}

std::optional<protocol::ServerAnnouncement> ConflictingServer(
    const std::vector<transport::Peer>& peers, const protocol::ServerAnnouncement& me) {
  for (const transport::Peer& p : peers) {
    std::optional<protocol::ServerAnnouncement> other = protocol::DecodeAnnouncement(p.user_data);
    if (other && other->partition == me.partition &&
        other->client_partitions == me.client_partitions && other->store != me.store) {
      return other;
    }
  }
  return std::nullopt;
}

std::string ConflictMessage(const protocol::ServerAnnouncement& other,
                            const protocol::ServerAnnouncement& me, uint32_t domain) {
  return "another cdkf-server serves partition '" + me.partition + "' of DDS domain " +
         std::to_string(domain) + " with another database (" + other.Describe() +
         "): two would split the runs between their databases; stop it, or start this one with "
         "another --partition (or --domain)";
}

Status CheckNoOtherServer(transport::DdsConfig dds, const protocol::ServerAnnouncement& me,
                          std::chrono::milliseconds look) {
  dds.user_data = protocol::EncodeAnnouncement(me);  // servers starting at once see each other
  CDKF_ASSIGN_OR_RETURN(transport::Participant probe, transport::Participant::Create(dds));
  const auto deadline = std::chrono::steady_clock::now() + look;
  do {
    CDKF_ASSIGN_OR_RETURN(std::vector<transport::Peer> peers, probe.Peers());
    if (std::optional<protocol::ServerAnnouncement> other = ConflictingServer(peers, me)) {
      return Status::InvalidArgument(ConflictMessage(*other, me, dds.domain));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  } while (std::chrono::steady_clock::now() < deadline);
  return Status::Ok();
}

}  // namespace cdkf::server
