#include "cdkf/protocol/announcement.h"

#include <nlohmann/json.hpp>

#include "cdkf/dataset/bounded_json.h"

namespace cdkf::protocol {

bool ServerAnnouncement::Serves(const std::string& p) const {
  if (p == partition) return true;
  return client_partitions && !transport::IdentityOfPartition(partition, p).empty();
}

std::string ServerAnnouncement::Describe() const {
  return "host " + EscapedText(host) + ", pid " + std::to_string(pid) + ", store " +
         EscapedText(store);
}

std::string EncodeAnnouncement(const ServerAnnouncement& a) {
  return nlohmann::json{{"cdkf_server", 1},
                        {"store", a.store},
                        {"partition", a.partition},
                        {"client_partitions", a.client_partitions},
                        {"shared", a.shared},
                        {"host", a.host},
                        {"pid", a.pid},
                        {"version", a.version}}
      .dump();
}

std::optional<ServerAnnouncement> DecodeAnnouncement(const std::string& user_data) {
  if (user_data.empty() || user_data.front() != '{' || user_data.size() > kMaxAnnouncementBytes) {
    return std::nullopt;
  }
  const nlohmann::json j = dataset::ParseJsonOrDiscarded(user_data);
  if (!j.is_object() || !j.contains("cdkf_server") || !j.contains("store") ||
      !j["store"].is_string() || !j.contains("partition") || !j["partition"].is_string()) {
    return std::nullopt;
  }
  // An optional string field; false when it is there but too long.
  auto text = [&j](const char* key, size_t max, std::string* out) {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_string()) return true;
    if (it->get_ref<const std::string&>().size() > max) return false;
    *out = it->get<std::string>();
    return true;
  };
  ServerAnnouncement a;
  if (!text("store", kMaxAnnouncedStore, &a.store) ||
      !text("partition", kMaxAnnouncedPartition, &a.partition) ||
      !text("host", kMaxAnnouncedHost, &a.host) ||
      !text("version", kMaxAnnouncedVersion, &a.version)) {
    return std::nullopt;
  }
  if (j.contains("client_partitions") && j["client_partitions"].is_boolean()) {
    a.client_partitions = j["client_partitions"].get<bool>();
  }
  if (j.contains("shared") && j["shared"].is_boolean()) a.shared = j["shared"].get<bool>();
  if (j.contains("pid") && j["pid"].is_number_integer()) a.pid = j["pid"].get<int64_t>();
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
