// The DDS adapter's shared pieces: see dds_support.h.
#include "dds_support.h"

namespace cdkf::transport::internal {
namespace {

constexpr dds_attach_t kDataToken = 1;
constexpr dds_attach_t kWakeupToken = 2;

}  // namespace

Status DdsError(const std::string& what, dds_return_t rc) {
  std::string msg = what + ": " + dds_strretcode(rc);
  if (rc == DDS_RETCODE_BAD_PARAMETER || rc == DDS_RETCODE_PRECONDITION_NOT_MET) {
    return Status::InvalidArgument(std::move(msg));
  }
  return Status::IoError(std::move(msg));
}

dds_time_t Deadline(std::chrono::nanoseconds timeout) {
  if (timeout.count() <= 0) return dds_time();
  const dds_time_t now = dds_time();
  if (timeout.count() >= DDS_NEVER - now) return DDS_NEVER;
  return now + timeout.count();
}

void SetEndpointQos(dds_qos_t* q) {
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE,
                       std::chrono::nanoseconds(kMaxBlockingTime).count());
  dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
}

dds_return_t MatchedReadersOf(dds_entity_t writer, uint32_t* n) {
  dds_publication_matched_status_t st{};
  const dds_return_t rc = dds_get_publication_matched_status(writer, &st);
  *n = st.current_count;
  return rc;
}

dds_return_t MatchedWritersOf(dds_entity_t reader, uint32_t* n) {
  dds_subscription_matched_status_t st{};
  const dds_return_t rc = dds_get_subscription_matched_status(reader, &st);
  *n = st.current_count;
  return rc;
}

Status AttachToWaitset(const Participant& participant, dds_entity_t reader, const Wakeup* wakeup,
                       const std::string& what, Entity* read_condition, Entity* waitset) {
  const dds_entity_t rc_h = dds_create_readcondition(reader, DDS_ANY_STATE);
  if (rc_h < 0) return DdsError("create read condition of " + what, rc_h);
  *read_condition = Entity(rc_h);
  const dds_entity_t ws = dds_create_waitset(participant.handle());
  if (ws < 0) return DdsError("create waitset of " + what, ws);
  *waitset = Entity(ws);
  dds_return_t rc = dds_waitset_attach(ws, rc_h, kDataToken);
  if (rc < 0) return DdsError("attach read condition of " + what, rc);
  if (wakeup != nullptr) {
    rc = dds_waitset_attach(ws, wakeup->handle(), kWakeupToken);
    if (rc < 0) return DdsError("attach wakeup to " + what, rc);
  }
  return Status::Ok();
}

std::string HexGuid(const dds_guid_t& g) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string guid;
  for (const uint8_t b : g.v) {
    guid += kHex[b >> 4];
    guid += kHex[b & 15];
  }
  return guid;
}

std::vector<std::string> PartitionsOf(const dds_qos_t* qos) {
  std::vector<std::string> out;
  uint32_t n = 0;
  char** ps = nullptr;
  if (qos != nullptr && dds_qget_partition(qos, &n, &ps)) {
    for (uint32_t i = 0; i < n; ++i) {
      out.emplace_back(ps[i] != nullptr ? ps[i] : "");
      dds_free(ps[i]);
    }
    dds_free(ps);
  }
  if (out.empty()) out.emplace_back("");
  return out;
}

}  // namespace cdkf::transport::internal
