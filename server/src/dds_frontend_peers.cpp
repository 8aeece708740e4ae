// Which of several servers answers (cdkf-server --shared; server/README.md, "Several servers"),
// and the warning of another server with another database on the partition: from the other
// servers' announcements, once they answered a probe.
#include <algorithm>

#include "dds_frontend_impl.h"

namespace cdkf::server {

using transport::Request;
using Clock = std::chrono::steady_clock;

std::vector<protocol::ServerAnnouncement> DdsFrontend::Impl::VerifiedServers(
    const std::vector<transport::Peer>& peers) {
  std::vector<protocol::ServerAnnouncement> others;
  for (protocol::ServerAnnouncement& a : protocol::ServersOf(peers, options.dds.partition)) {
    // A server in the other mode reads other partitions: neither answers the other's probes.
    if (a.participant != me && a.client_partitions == options.client_partitions) {
      others.push_back(std::move(a));
    }
  }
  if (others.empty()) {
    probe.reset();
    return {};
  }
  if (!probe) {
    Result<ProbeEndpoints> created =
        ProbeEndpoints::Create(*participant, options.client_partitions);
    if (!created.ok()) {
      if (!probe_failed && options.warn) {
        options.warn("cannot probe the other servers' announcements, so they are ignored: " +
                     created.status().message());
      }
      probe_failed = true;
      return {};
    }
    probe.emplace(std::move(*created));
  }
  prober.TakeAnswers(probe->replies, std::chrono::nanoseconds(0));
  prober.Ask(others, probe->requests, Clock::now());
  return prober.VerifiedOf(others, Clock::now());
}

void DdsFrontend::Impl::RefreshServers() {
  const std::optional<protocol::ServerAnnouncement> mine =
      protocol::DecodeAnnouncement(options.dds.user_data);
  Result<std::vector<transport::Peer>> peers = participant->Peers();
  if (!mine || !peers.ok()) return;
  std::vector<std::string> live = {me};
  for (const protocol::ServerAnnouncement& a : VerifiedServers(*peers)) {
    if (a.store == mine->store && a.partition == mine->partition &&
        a.client_partitions == mine->client_partitions) {
      live.push_back(a.participant);
    }
  }
  std::sort(live.begin(), live.end());
  MutexLock l(&servers_mu);
  servers = std::move(live);
}

bool DdsFrontend::Impl::Chosen(const transport::Sender& sender) {
  if (!options.shared) return true;
  MutexLock l(&servers_mu);
  if (servers.size() <= 1) return true;
  uint64_t h = 1469598103934665603ull;
  for (const unsigned char c : sender.participant) h = (h ^ c) * 1099511628211ull;
  return servers[h % servers.size()] == me;
}

bool DdsFrontend::Impl::Answers(const Request& req, protocol::RunHolder holder,
                                const transport::Sender& sender) {
  const bool held = service->HoldsRun(req.run_id);
  const std::string to = protocol::AddresseeOf(req);
  if (to.empty()) {
    if (held) return true;
    return holder == protocol::RunHolder::kHolderOnly ? false : Chosen(sender);
  }
  if (holder != protocol::RunHolder::kNone) {
    if (held) return true;
    // Held by another server (its holder answers), or free: then the addressee answers.
    return to == me && !service->RunningInStore(req.run_id);
  }
  return to == me;
}

void DdsFrontend::Impl::WarnOfOtherServers() {
  if (!options.warn || options.dds.user_data.empty()) return;
  const std::optional<protocol::ServerAnnouncement> mine =
      protocol::DecodeAnnouncement(options.dds.user_data);
  Result<std::vector<transport::Peer>> peers = participant->Peers();
  if (!mine || !peers.ok()) return;
  std::vector<transport::Peer> answered;
  for (const protocol::ServerAnnouncement& a : VerifiedServers(*peers)) {
    for (const transport::Peer& p : *peers) {
      if (p.participant == a.participant) answered.push_back(p);
    }
  }
  for (const protocol::ServerAnnouncement& other : ConflictingServers(answered, *mine)) {
    if (!warned.insert(other.participant).second) continue;
    options.warn(ConflictMessage(other, *mine, options.dds.domain));
  }
}

}  // namespace cdkf::server
