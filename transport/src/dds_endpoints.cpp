// The DDS adapter's endpoints (dds.h): Writer and Reader of each sample type, on their topic in
// a partition.
#include <algorithm>
#include <limits>
#include <utility>

#include "cdkf/transport/dds.h"
#include "dds/dds.h"
#include "dds_codec.h"
#include "dds_support.h"

namespace cdkf::transport {

template <>
const char* DefaultTopicName<Request>() {
  return "cdkf_Request";
}
template <>
const char* DefaultTopicName<Reply>() {
  return "cdkf_Reply";
}
template <>
const char* DefaultTopicName<FrameBatch>() {
  return "cdkf_FrameBatch";
}

namespace {

using internal::Codec;
using internal::DdsError;
using internal::Deadline;
using internal::Qos;

// Creates the topic and a publisher or subscriber in `partition` ("" = the participant's).
Status CreateTopicAndGroup(const Participant& participant, const dds_topic_descriptor_t* desc,
                           const std::string& topic_name, const std::string& partition,
                           bool publisher, Entity* topic, Entity* group) {
  const std::string& in = partition.empty() ? participant.partition() : partition;
  const std::string what = std::string(publisher ? "writer" : "reader") + " for topic '" +
                           topic_name + "' in partition '" + in + "'";
  const dds_entity_t t =
      dds_create_topic(participant.handle(), desc, topic_name.c_str(), nullptr, nullptr);
  if (t < 0) return DdsError("create topic '" + topic_name + "'", t);
  *topic = Entity(t);
  Qos qos;
  const char* partitions[] = {in.c_str()};
  dds_qset_partition(qos.q, 1, partitions);
  const dds_entity_t g = publisher ? dds_create_publisher(participant.handle(), qos.q, nullptr)
                                   : dds_create_subscriber(participant.handle(), qos.q, nullptr);
  if (g < 0) return DdsError("create " + what, g);
  *group = Entity(g);
  return Status::Ok();
}

}  // namespace

template <typename T>
Result<Writer<T>> Writer<T>::Create(const Participant& participant, std::string topic_name,
                                    const std::string& partition) {
  Writer w;
  w.topic_name_ = topic_name.empty() ? DefaultTopicName<T>() : std::move(topic_name);
  CDKF_RETURN_IF_ERROR(CreateTopicAndGroup(participant, Codec<T>::Desc(), w.topic_name_, partition,
                                           true, &w.topic_, &w.publisher_));
  Qos qos;
  internal::SetEndpointQos(qos.q);
  const dds_entity_t h = dds_create_writer(w.publisher_.get(), w.topic_.get(), qos.q, nullptr);
  if (h < 0) {
    return DdsError("create writer for topic '" + w.topic_name_ + "' in partition '" +
                        (partition.empty() ? participant.partition() : partition) + "'",
                    h);
  }
  w.writer_ = Entity(h);
  return w;
}

template <typename T>
Status Writer<T>::Write(const T& sample) {
  Status sizes = internal::CheckSizes(sample);
  if (!sizes.ok()) return sizes.WithPrefix("write to topic '" + topic_name_ + "'");
  const typename Codec<T>::Encoded encoded(sample);
  const dds_return_t rc = dds_write(writer_.get(), &encoded.c);
  if (rc < 0) return DdsError("write to topic '" + topic_name_ + "'", rc);
  return Status::Ok();
}

template <typename T>
Status Writer<T>::WaitForReaders(size_t count, std::chrono::nanoseconds timeout) {
  return internal::WaitForMatch(writer_.get(), DDS_PUBLICATION_MATCHED_STATUS, count, timeout,
                                "wait for readers of topic '" + topic_name_ + "'",
                                internal::MatchedReadersOf);
}

template <typename T>
size_t Writer<T>::MatchedReaders() const {
  uint32_t n = 0;
  return internal::MatchedReadersOf(writer_.get(), &n) < 0 ? 0 : n;
}

template <typename T>
Result<Reader<T>> Reader<T>::Create(const Participant& participant, const Wakeup* wakeup,
                                    std::string topic_name, const std::string& partition,
                                    bool best_effort) {
  Reader r;
  r.topic_name_ = topic_name.empty() ? DefaultTopicName<T>() : std::move(topic_name);
  const std::string what = "reader for topic '" + r.topic_name_ + "' in partition '" +
                           (partition.empty() ? participant.partition() : partition) + "'";
  CDKF_RETURN_IF_ERROR(CreateTopicAndGroup(participant, Codec<T>::Desc(), r.topic_name_, partition,
                                           false, &r.topic_, &r.subscriber_));
  Qos qos;
  internal::SetEndpointQos(qos.q);
  if (best_effort) dds_qset_reliability(qos.q, DDS_RELIABILITY_BEST_EFFORT, 0);
  const dds_entity_t h = dds_create_reader(r.subscriber_.get(), r.topic_.get(), qos.q, nullptr);
  if (h < 0) return DdsError("create " + what, h);
  r.reader_ = Entity(h);
  CDKF_RETURN_IF_ERROR(
      internal::AttachToWaitset(participant, h, wakeup, what, &r.read_condition_, &r.waitset_));
  if (wakeup != nullptr) r.wakeup_ = wakeup->handle();
  return r;
}

template <typename T>
Result<TakeResult<T>> Reader<T>::Take(size_t max_samples, std::chrono::nanoseconds timeout) {
  constexpr size_t kMaxTake = std::numeric_limits<int32_t>::max();
  if (max_samples == 0 || max_samples > kMaxTake) {
    return Status::InvalidArgument("take from topic '" + topic_name_ +
                                   "': max_samples must be in [1, 2^31)");
  }
  const dds_time_t deadline = Deadline(timeout);
  TakeResult<T> out;
  // Cyclone 0.10 keeps the loan of a reader's first take and, on a later take of fewer samples,
  // writes pointers for the whole cached loan into `samples`: the array must hold as many as the
  // largest take so far, or Cyclone writes past its end (a heap overflow seen by valgrind).
  loan_size_ = std::max(loan_size_, max_samples);
  std::vector<void*> samples(loan_size_);
  std::vector<dds_sample_info_t> infos(loan_size_);
  for (;;) {
    std::fill(samples.begin(), samples.end(), nullptr);  // null: Cyclone lends the buffers
    const dds_return_t n = dds_take(reader_.get(), samples.data(), infos.data(), max_samples,
                                    static_cast<uint32_t>(max_samples));
    if (n < 0) return DdsError("take from topic '" + topic_name_ + "'", n);
    for (dds_return_t i = 0; i < n; ++i) {
      // Invalid samples only carry instance state changes (a writer going away).
      if (infos[i].valid_data) {
        out.samples.push_back(
            Codec<T>::Decode(*static_cast<const typename Codec<T>::C*>(samples[i])));
        out.senders.push_back(SenderOf(infos[i].publication_handle));
      }
    }
    if (n > 0) dds_return_loan(reader_.get(), samples.data(), n);
    if (wakeup_ != 0) {
      bool triggered = false;
      if (dds_read_guardcondition(wakeup_, &triggered) >= 0 && triggered) out.woken = true;
    }
    if (!out.samples.empty() || out.woken || dds_time() >= deadline) return out;
    const dds_return_t rc = dds_waitset_wait_until(waitset_.get(), nullptr, 0, deadline);
    if (rc < 0) return DdsError("wait for samples of topic '" + topic_name_ + "'", rc);
  }
}

template <typename T>
Sender Reader<T>::SenderOf(uint64_t publication) {
  if (auto it = senders_.find(publication); it != senders_.end()) return it->second;
  dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader_.get(), publication);
  if (ep == nullptr) return {};  // the writer is gone
  Sender sender;
  sender.participant = internal::HexGuid(ep->participant_key);
  std::vector<std::string> partitions = internal::PartitionsOf(ep->qos);
  // A writer of this project is in one partition; a foreign one in several is known by its first
  // (a reader in partition P matched it, so one of them is P or matches it).
  if (!partitions.empty()) sender.partition = partitions.front();
  dds_builtintopic_free_endpoint(ep);
  if (senders_.size() > 4096) senders_.clear();  // writers come and go; keep the cache bounded
  senders_[publication] = sender;
  return sender;
}

template <typename T>
Status Reader<T>::WaitForWriters(size_t count, std::chrono::nanoseconds timeout) {
  return internal::WaitForMatch(reader_.get(), DDS_SUBSCRIPTION_MATCHED_STATUS, count, timeout,
                                "wait for writers of topic '" + topic_name_ + "'",
                                internal::MatchedWritersOf);
}

template class Writer<Request>;
template class Writer<Reply>;
template class Writer<FrameBatch>;
template class Reader<Request>;
template class Reader<Reply>;
template class Reader<FrameBatch>;

}  // namespace cdkf::transport
