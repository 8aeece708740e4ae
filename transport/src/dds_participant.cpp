// The DDS adapter's participant (dds.h): the domains it joins, its configuration file, and the
// Entity, Participant and Wakeup wrappers.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <utility>

#include "cdkf/transport/dds.h"
#include "dds/dds.h"
#include "dds_support.h"

#ifndef CDKF_TRANSPORT_LOOPBACK_CONFIG
#error "CDKF_TRANSPORT_LOOPBACK_CONFIG must name transport/cyclonedds-loopback.xml"
#endif

namespace cdkf::transport {
namespace {

using internal::DdsError;
using internal::HexGuid;
using internal::Qos;

// ---- Domains: one per id per process, shared by Participants and reference-counted ----------

struct DomainEntry {
  dds_entity_t domain = 0;  // 0: implicit domain configured by CYCLONEDDS_URI
  std::string config;
  int refs = 0;
};
std::mutex domains_mu;
std::map<uint32_t, DomainEntry>& Domains() {
  static std::map<uint32_t, DomainEntry> domains;
  return domains;
}

Status AcquireDomain(uint32_t id, const std::string& config) {
  std::lock_guard<std::mutex> lock(domains_mu);
  auto& domains = Domains();
  auto it = domains.find(id);
  if (it != domains.end()) {
    if (it->second.config != config) {
      return Status::InvalidArgument("DDS domain " + std::to_string(id) +
                                     " already uses configuration '" + it->second.config +
                                     "' in this process; cannot also use '" + config + "'");
    }
    ++it->second.refs;
    return Status::Ok();
  }
  DomainEntry entry;
  entry.config = config;
  entry.refs = 1;
  if (config != "$CYCLONEDDS_URI") {
    const std::string uri = "file://" + config;
    const dds_entity_t d = dds_create_domain(id, uri.c_str());
    if (d < 0) {
      return DdsError(
          "create DDS domain " + std::to_string(id) + " with configuration '" + config + "'", d);
    }
    entry.domain = d;
  }
  domains.emplace(id, std::move(entry));
  return Status::Ok();
}

void ReleaseDomain(uint32_t id) {
  std::lock_guard<std::mutex> lock(domains_mu);
  auto& domains = Domains();
  auto it = domains.find(id);
  if (it == domains.end()) return;
  if (--it->second.refs > 0) return;
  if (it->second.domain > 0) dds_delete(it->second.domain);
  domains.erase(it);
}

// Resolves DdsConfig::config_path to a readable absolute file or "$CYCLONEDDS_URI".
Result<std::string> ResolveConfig(const DdsConfig& config) {
  std::string path = config.config_path;
  if (path.empty()) {
    const char* env = std::getenv("CYCLONEDDS_URI");
    if (env != nullptr && *env != '\0') return std::string("$CYCLONEDDS_URI");
    path = DefaultConfigPath();
  }
  std::error_code ec;
  const std::filesystem::path abs = std::filesystem::absolute(path, ec);
  if (ec || !std::filesystem::is_regular_file(abs, ec) || !std::ifstream(abs).good()) {
    return Status::NotFound("DDS configuration file '" + path + "' cannot be read");
  }
  const std::string s = abs.string();
  if (s.find(',') != std::string::npos) {
    // Cyclone splits its configuration string at commas.
    return Status::InvalidArgument("DDS configuration file '" + path +
                                   "': the path must not contain ','");
  }
  return s;
}

}  // namespace

std::string DefaultConfigPath() {
  // An installed program (cmake --install: bin/ and share/cdkf/) uses the file installed beside
  // it; a program in the build tree, the source tree's.
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::filesystem::path installed =
        exe.parent_path().parent_path() / "share" / "cdkf" / "cyclonedds-loopback.xml";
    if (std::filesystem::is_regular_file(installed, ec)) return installed.string();
  }
  return CDKF_TRANSPORT_LOOPBACK_CONFIG;
}

Entity::~Entity() {
  if (handle_ > 0) dds_delete(handle_);  // fails harmlessly if a parent already deleted it
}

Entity& Entity::operator=(Entity&& other) noexcept {
  if (this != &other) {
    if (handle_ > 0) dds_delete(handle_);
    handle_ = other.handle_;
    other.handle_ = 0;
  }
  return *this;
}

Result<Participant> Participant::Create(const DdsConfig& config) {
  CDKF_ASSIGN_OR_RETURN(std::string resolved, ResolveConfig(config));
  CDKF_RETURN_IF_ERROR(AcquireDomain(config.domain, resolved));
  Participant p;
  p.domain_ = config.domain;
  p.holds_domain_ = true;
  p.partition_ = config.partition;
  p.config_ = resolved;
  Qos qos;
  if (!config.user_data.empty()) {
    dds_qset_userdata(qos.q, config.user_data.data(), config.user_data.size());
  }
  const dds_entity_t h = dds_create_participant(config.domain, qos.q, nullptr);
  if (h < 0) {
    return DdsError("create DDS participant in domain " + std::to_string(config.domain) +
                        " with configuration '" + resolved + "'",
                    h);  // p's destructor releases the domain
  }
  p.participant_ = Entity(h);
  return p;
}

std::string Participant::Guid() const {
  dds_guid_t g{};
  if (dds_get_guid(participant_.get(), &g) < 0) return "";
  return HexGuid(g);
}

Participant::Participant(Participant&& other) noexcept
    : participant_(std::move(other.participant_)),
      domain_(other.domain_),
      holds_domain_(std::exchange(other.holds_domain_, false)),
      partition_(std::move(other.partition_)),
      config_(std::move(other.config_)) {}

Participant& Participant::operator=(Participant&& other) noexcept {
  if (this != &other) {
    Release();
    participant_ = std::move(other.participant_);
    domain_ = other.domain_;
    holds_domain_ = std::exchange(other.holds_domain_, false);
    partition_ = std::move(other.partition_);
    config_ = std::move(other.config_);
  }
  return *this;
}

Participant::~Participant() { Release(); }

void Participant::Release() {
  participant_ = Entity();
  if (holds_domain_) ReleaseDomain(domain_);
  holds_domain_ = false;
}

Result<Wakeup> Wakeup::Create(const Participant& participant) {
  const dds_entity_t g = dds_create_guardcondition(participant.handle());
  if (g < 0) return DdsError("create wakeup guard condition", g);
  Wakeup w;
  w.guard_ = Entity(g);
  return w;
}

Status Wakeup::Trigger() {
  const dds_return_t rc = dds_set_guardcondition(guard_.get(), true);
  return rc < 0 ? DdsError("trigger wakeup", rc) : Status::Ok();
}

Status Wakeup::Reset() {
  const dds_return_t rc = dds_set_guardcondition(guard_.get(), false);
  return rc < 0 ? DdsError("reset wakeup", rc) : Status::Ok();
}

bool Wakeup::triggered() const {
  bool t = false;
  return dds_read_guardcondition(guard_.get(), &t) >= 0 && t;
}

}  // namespace cdkf::transport
