// The DDS adapter's view of discovery (dds.h): the other participants of the domain
// (Participant::Peers) and the readers that appear (SubscriptionWatcher).
#include <algorithm>
#include <iterator>
#include <utility>

#include "cdkf/transport/dds.h"
#include "dds/dds.h"
#include "dds_support.h"

namespace cdkf::transport {

using internal::DdsError;
using internal::HexGuid;
using internal::PartitionsOf;

Result<std::vector<Peer>> Participant::Peers() const {
  const std::string what = "read DDS discovery (DCPSParticipant)";
  Entity reader(
      dds_create_reader(participant_.get(), DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr));
  if (reader.get() < 0) return DdsError(what, reader.get());
  dds_guid_t own{};
  if (const dds_return_t rc = dds_get_guid(participant_.get(), &own); rc < 0) {
    return DdsError(what + ": own GUID", rc);
  }
  std::vector<Peer> peers;
  constexpr size_t kBatch = 64;
  void* samples[kBatch];
  dds_sample_info_t infos[kBatch];
  for (;;) {
    std::fill(std::begin(samples), std::end(samples), nullptr);
    const dds_return_t n = dds_take(reader.get(), samples, infos, kBatch, kBatch);
    if (n < 0) return DdsError(what, n);
    for (dds_return_t i = 0; i < n; ++i) {
      if (!infos[i].valid_data || infos[i].instance_state != DDS_IST_ALIVE) continue;
      const auto* p = static_cast<const dds_builtintopic_participant_t*>(samples[i]);
      if (std::equal(std::begin(p->key.v), std::end(p->key.v), std::begin(own.v))) continue;
      Peer peer;
      peer.participant = HexGuid(p->key);
      void* value = nullptr;
      size_t size = 0;
      if (p->qos != nullptr && dds_qget_userdata(p->qos, &value, &size) && value != nullptr) {
        peer.user_data.assign(static_cast<const char*>(value), size);
      }
      dds_free(value);
      peers.push_back(std::move(peer));
    }
    if (n > 0) dds_return_loan(reader.get(), samples, n);
    if (n < static_cast<dds_return_t>(kBatch)) return peers;
  }
}

Result<SubscriptionWatcher> SubscriptionWatcher::Create(const Participant& participant,
                                                        const Wakeup* wakeup) {
  SubscriptionWatcher w;
  const std::string what = "reader of DDS discovery (DCPSSubscription)";
  const dds_entity_t h =
      dds_create_reader(participant.handle(), DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr);
  if (h < 0) return DdsError("create " + what, h);
  w.reader_ = Entity(h);
  CDKF_RETURN_IF_ERROR(
      internal::AttachToWaitset(participant, h, wakeup, what, &w.read_condition_, &w.waitset_));
  return w;
}

Result<std::vector<Subscription>> SubscriptionWatcher::Take(std::chrono::nanoseconds timeout) {
  std::vector<Subscription> out;
  constexpr size_t kBatch = 64;
  void* samples[kBatch];
  dds_sample_info_t infos[kBatch];
  bool waited = false;
  for (;;) {
    std::fill(std::begin(samples), std::end(samples), nullptr);
    const dds_return_t n = dds_take(reader_.get(), samples, infos, kBatch, kBatch);
    if (n < 0) return DdsError("take from DDS discovery (DCPSSubscription)", n);
    for (dds_return_t i = 0; i < n; ++i) {
      // Invalid samples and disposed instances are readers going away.
      if (!infos[i].valid_data || infos[i].instance_state != DDS_IST_ALIVE) continue;
      const auto* ep = static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
      Subscription s;
      s.topic = ep->topic_name != nullptr ? ep->topic_name : "";
      s.partitions = PartitionsOf(ep->qos);
      s.participant = HexGuid(ep->participant_key);
      out.push_back(std::move(s));
    }
    if (n > 0) dds_return_loan(reader_.get(), samples, n);
    if (n == static_cast<dds_return_t>(kBatch)) continue;  // more may be waiting
    if (!out.empty() || waited) return out;
    const dds_return_t rc = dds_waitset_wait(waitset_.get(), nullptr, 0, timeout.count());
    if (rc < 0) return DdsError("wait for DDS discovery (DCPSSubscription)", rc);
    waited = true;
  }
}

}  // namespace cdkf::transport
