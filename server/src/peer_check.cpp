#include "cdkf/server/peer_check.h"

#include <unistd.h>

#include <filesystem>
#include <thread>

#include "cdkf/protocol/server_probe.h"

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

std::vector<protocol::ServerAnnouncement> ConflictingServers(
    const std::vector<transport::Peer>& peers, const protocol::ServerAnnouncement& me) {
  std::vector<protocol::ServerAnnouncement> out;
  for (const transport::Peer& p : peers) {
    std::optional<protocol::ServerAnnouncement> other = protocol::DecodeAnnouncement(p.user_data);
    if (other && other->partition == me.partition &&
        other->client_partitions == me.client_partitions && other->store != me.store) {
      other->participant = p.participant;
      out.push_back(std::move(*other));
    }
  }
  return out;
}

std::string ConflictMessage(const protocol::ServerAnnouncement& other,
                            const protocol::ServerAnnouncement& me, uint32_t domain) {
  return "another cdkf-server serves partition '" + me.partition + "' of DDS domain " +
         std::to_string(domain) + " with another database (" + other.Describe() +
         "): two would split the runs between their databases; stop it, or start this one with "
         "another --partition (or --domain)";
}

Result<ProbeEndpoints> ProbeEndpoints::Create(const transport::Participant& participant,
                                              bool client_partitions) {
  const std::string partition =
      client_partitions ? transport::ClientPartition(participant.partition(), kProbeIdentity) : "";
  CDKF_ASSIGN_OR_RETURN(transport::Writer<transport::Request> requests,
                        transport::Writer<transport::Request>::Create(participant, "", partition));
  CDKF_ASSIGN_OR_RETURN(
      transport::Reader<transport::Reply> replies,
      // Best effort: a server killed with its probe reader matched must not make every other
      // server's reply writer hold its replies for that reader until the lease runs out (their
      // request threads then blocked in Write, and no server answered for seconds).
      transport::Reader<transport::Reply>::Create(participant, nullptr, "", partition,
                                                  /*best_effort=*/true));
  return ProbeEndpoints{std::move(requests), std::move(replies)};
}

Status CheckNoOtherServer(transport::DdsConfig dds, const protocol::ServerAnnouncement& me,
                          std::chrono::milliseconds look,
                          const std::function<void(const std::string&)>& warn) {
  using Clock = std::chrono::steady_clock;
  dds.user_data = protocol::EncodeAnnouncement(me);  // servers starting at once see each other
  CDKF_ASSIGN_OR_RETURN(transport::Participant probe, transport::Participant::Create(dds));
  CDKF_ASSIGN_OR_RETURN(ProbeEndpoints endpoints,
                        ProbeEndpoints::Create(probe, me.client_partitions));
  protocol::ServerProber prober("cdkf-server-check-" + probe.Guid(), std::chrono::milliseconds(250),
                                std::chrono::minutes(1));
  const Clock::time_point start = Clock::now();
  std::vector<protocol::ServerAnnouncement> unverified;
  do {
    CDKF_ASSIGN_OR_RETURN(std::vector<transport::Peer> peers, probe.Peers());
    const std::vector<protocol::ServerAnnouncement> others = ConflictingServers(peers, me);
    prober.Ask(others, endpoints.requests, Clock::now());
    prober.TakeAnswers(endpoints.replies, std::chrono::milliseconds(25));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));  // replies to others come too
    unverified.clear();
    const std::vector<protocol::ServerAnnouncement> verified =
        prober.VerifiedOf(others, Clock::now(), &unverified);
    if (!verified.empty()) {
      return Status::InvalidArgument(ConflictMessage(verified.front(), me, dds.domain));
    }
    // Another server's announcement waits for its answer a little longer than `look`.
  } while (Clock::now() - start < look ||
           (!unverified.empty() && Clock::now() - start < look + kProbeGrace));
  if (!unverified.empty() && warn) {
    warn("ignoring " + std::to_string(unverified.size()) +
         " announcements of a cdkf-server with another database on partition '" + me.partition +
         "' that did not answer a status request within " +
         std::to_string(
             std::chrono::duration_cast<std::chrono::milliseconds>(look + kProbeGrace).count()) +
         " ms (the first: " + unverified.front().Describe() + ", participant " +
         unverified.front().participant +
         "): not cdkf-servers, or not answering; a server that answers later is warned of");
  }
  return Status::Ok();
}

}  // namespace cdkf::server
