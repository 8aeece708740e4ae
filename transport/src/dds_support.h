// The pieces of Cyclone's C API every part of the DDS adapter (dds.h) uses: errors as Status,
// deadlines, QoS, waitsets, GUIDs and partitions as text. Internal to transport/.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "cdkf/status.h"
#include "cdkf/transport/dds.h"
#include "dds/dds.h"

namespace cdkf::transport::internal {

// "<what>: <Cyclone's text for rc>".
Status DdsError(const std::string& what, dds_return_t rc);

// The absolute time `timeout` from now (now for a timeout <= 0, DDS_NEVER where it would overflow).
dds_time_t Deadline(std::chrono::nanoseconds timeout);

// A QoS object, deleted with its owner.
struct Qos {
  dds_qos_t* q = dds_create_qos();
  Qos() = default;
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  ~Qos() { dds_delete_qos(q); }
};

// Reliable (blocking up to kMaxBlockingTime), keep all, volatile: every endpoint of the adapter.
void SetEndpointQos(dds_qos_t* q);

// The number of readers `writer` matches now, or of writers `reader` matches: Cyclone's code
// (< 0: an error).
dds_return_t MatchedReadersOf(dds_entity_t writer, uint32_t* n);
dds_return_t MatchedWritersOf(dds_entity_t reader, uint32_t* n);

// Waits until `count` endpoints are matched according to `get_count` (MatchedReadersOf,
// MatchedWritersOf).
template <typename GetCount>
Status WaitForMatch(dds_entity_t entity, uint32_t status_mask, size_t count,
                    std::chrono::nanoseconds timeout, const std::string& what, GetCount get_count) {
  dds_return_t rc = dds_set_status_mask(entity, status_mask);
  if (rc < 0) return DdsError(what + ": set status mask", rc);
  const dds_entity_t participant = dds_get_participant(entity);
  Entity waitset(dds_create_waitset(participant));
  if (waitset.get() < 0) return DdsError(what + ": create waitset", waitset.get());
  rc = dds_waitset_attach(waitset.get(), entity, 0);
  if (rc < 0) return DdsError(what + ": attach to waitset", rc);
  const dds_time_t deadline = Deadline(timeout);
  for (;;) {
    uint32_t current = 0;
    rc = get_count(entity, &current);
    if (rc < 0) return DdsError(what + ": get matched status", rc);
    if (current >= count) return Status::Ok();
    if (dds_time() >= deadline) {
      return Status::IoError(what + ": " + std::to_string(current) + " of " +
                             std::to_string(count) + " matched after " +
                             std::to_string(timeout.count() / 1000000) + " ms");
    }
    rc = dds_waitset_wait_until(waitset.get(), nullptr, 0, deadline);
    if (rc < 0) return DdsError(what + ": wait", rc);
  }
}

// A read condition on `reader` (any sample) and a waitset with it and `wakeup` (if given): what a
// blocking Take waits on.
Status AttachToWaitset(const Participant& participant, dds_entity_t reader, const Wakeup* wakeup,
                       const std::string& what, Entity* read_condition, Entity* waitset);

// A GUID as 32 lowercase hex digits.
std::string HexGuid(const dds_guid_t& g);

// An endpoint's partitions; none set is the default partition "".
std::vector<std::string> PartitionsOf(const dds_qos_t* qos);

}  // namespace cdkf::transport::internal
