#include "cdkf/protocol/announcement.h"

#include <nlohmann/json.hpp>

#include "cdkf/dataset/bounded_json.h"

namespace cdkf::protocol {

bool ServerAnnouncement::Serves(const std::string& p) const {
  if (p == partition) return true;
  return client_partitions && !transport::IdentityOfPartition(partition, p).empty();
}

std::string ServerAnnouncement::Describe() const {
  return "host " + host + ", pid " + std::to_string(pid) + ", store " + store;
}

std::string EncodeAnnouncement(const ServerAnnouncement& a) {
  return nlohmann::json{{"cdkf_server", 1},         {"store", a.store},
                        {"partition", a.partition}, {"client_partitions", a.client_partitions},
                        {"shared", a.shared},
                        {"host", a.host},           {"pid", a.pid},
                        {"version", a.version}}
      .dump();
}

std::optional<ServerAnnouncement> DecodeAnnouncement(const std::string& user_data) {
  if (user_data.empty() || user_data.front() != '{') return std::nullopt;
  const nlohmann::json j = dataset::ParseJsonOrDiscarded(user_data);
  if (!j.is_object() || !j.contains("cdkf_server") || !j.contains("store") ||
      !j["store"].is_string() || !j.contains("partition") || !j["partition"].is_string()) {
    return std::nullopt;
  }
  ServerAnnouncement a;
  a.store = j["store"].get<std::string>();
  a.partition = j["partition"].get<std::string>();
  if (j.contains("client_partitions") && j["client_partitions"].is_boolean()) {
    a.client_partitions = j["client_partitions"].get<bool>();
  }
  if (j.contains("shared") && j["shared"].is_boolean()) a.shared = j["shared"].get<bool>();
  if (j.contains("host") && j["host"].is_string()) a.host = j["host"].get<std::string>();
  if (j.contains("pid") && j["pid"].is_number_integer()) a.pid = j["pid"].get<int64_t>();
  if (j.contains("version") && j["version"].is_string()) {
    a.version = j["version"].get<std::string>();
  }
  return a;
}

std::vector<ServerAnnouncement> ServersOf(const std::vector<transport::Peer>& peers,
                                          const std::string& partition) {
  std::vector<ServerAnnouncement> out;
  for (const transport::Peer& p : peers) {
    std::optional<ServerAnnouncement> a = DecodeAnnouncement(p.user_data);
    if (a && a->Serves(partition)) {
      a->participant = p.participant;
      out.push_back(std::move(*a));
    }
  }
  return out;
}

}  // namespace cdkf::protocol
