// cdkf::transport: the Cyclone DDS adapter of CDKF-Track (schema/idl/cdkf.idl on the wire).
//
// The wire types are exposed as plain C++ structs (Request, Reply, FrameBatch and its parts) that
// mirror the IDL field by field (schema/README.md, "Wire schema"); conversion to and from the
// idlc-generated C types happens inside transport/src (dds_codec.cpp), so nothing above this
// adapter sees the C API, a dds_return_t or a generated type. Every DDS entity is owned by one
// move-only RAII object whose destructor calls dds_delete.
//
// Typical use:
//   auto participant = Participant::Create({});            // loopback config, domain 0, "cdkf"
//   auto writer = Writer<Request>::Create(*participant);   // topic "cdkf_Request"
//   auto reader = Reader<Reply>::Create(*participant, &wakeup);
//   writer->Write(request);  reader->Take(16, std::chrono::seconds(1));
//
// QoS: every writer and reader is RELIABLE + KEEP_ALL + VOLATILE, and the topics have no keys, so
// a matched reader receives every sample of a writer in write order. Samples written before a
// reader is matched are not delivered (VOLATILE): use Writer::WaitForReaders after creating a
// writer. Writers and readers join the partition of their Participant (DdsConfig::partition);
// only entities in the same domain and partition, with the same configuration, see each other.
//
// Configuration (DdsConfig::config_path): an explicit Cyclone XML file if given; otherwise the
// CYCLONEDDS_URI environment variable if set; otherwise the loopback file shipped as
// transport/cyclonedds-loopback.xml (DefaultConfigPath(), compiled in). Within one process a
// domain id has one configuration: a second Participant on the same domain must resolve to the
// same configuration (the domain is shared and reference-counted).
//
// Thread safety: Participant, Writer and Reader are thread-compatible (one thread at a time per
// object; distinct objects may be used from distinct threads). Wakeup::Trigger may be called from
// any thread while another thread is blocked in Reader::Take; that is its purpose.
//
// Lifetimes. REQUIRES: a Participant outlives every Writer, Reader and Wakeup created from it, and
// a Wakeup outlives the Readers it was given to.
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "cdkf/geometry/box.h"
#include "cdkf/status.h"

namespace cdkf::transport {

// ---- Wire values (one per IDL struct) ----------------------------------------------------------

// IDL Detection. box follows Box3D; no validation happens on the wire (see ValidateFrameBatch).
struct Detection {
  Box3D box;
  double score = 0.0;  // [1] detector confidence
  int32_t type = 0;    // KITTI class id (1 Pedestrian, 2 Car, 3 Cyclist)

  friend bool operator==(const Detection&, const Detection&) = default;
};

// IDL AgentFrame: what one agent saw in one frame.
struct AgentFrame {
  std::string agent;                     // agent name, unique within a frame
  std::array<double, 16> ego_T_agent{};  // row-major 4x4: agent coordinates -> ego frame
  std::vector<Detection> detections;     // in agent coordinates
  // [s] captured this long before the frame's timestamp (0: in time); a late agent's boxes and
  // ego_T_agent are those of its capture (validated in [0, kMaxAgentAge]).
  double age = 0.0;

  friend bool operator==(const AgentFrame&, const AgentFrame&) = default;
};

// IDL GtBox: one ground-truth box.
struct GtBox {
  Box3D box;
  int32_t id = 0;    // ground-truth track id
  std::string type;  // class name ("Car", ...)

  friend bool operator==(const GtBox&, const GtBox&) = default;
};

// IDL Frame: one multi-agent frame of one sequence.
struct Frame {
  std::string sequence;    // sequence name ("0000", ...)
  int32_t frame = 0;       // frame index within the sequence (>= 0)
  double timestamp = 0.0;  // [s]
  std::vector<AgentFrame> agents;
  bool has_ground_truth = false;
  std::vector<GtBox> ground_truth;  // empty unless has_ground_truth

  friend bool operator==(const Frame&, const Frame&) = default;
};

// IDL FrameBatch: frames a client streams into a run.
struct FrameBatch {
  std::string client_id;
  int64_t request_id = 0;
  int64_t run_id = 0;
  int64_t batch = 0;  // batch number chosen by the client (commits are idempotent by it)
  std::vector<Frame> frames;

  friend bool operator==(const FrameBatch&, const FrameBatch&) = default;
};

// Values of Request::kind. The wire carries an int32 so that unknown kinds survive decoding; the
// server answers them with an error Reply.
enum class RequestKind : int32_t {
  kBeginRun = 1,
  kEndRun = 2,
  kAbort = 3,
  kQueryRuns = 4,
  kSummary = 5,
  kStatus = 6,
  kTracks = 7,      // tracks of a run: body {"sequence", "frame"?}
  kResume = 8,      // continue an interrupted or failed run: -> {"next_batch", "frames", ...}
  kUpdateRun = 9,   // change a run's tags and note: -> the run
  kDeleteRun = 10,  // delete a run that is not running, with all its rows
  kInputs = 11,     // a page of a run's stored input frames of one sequence: -> {"frames", "next"}
};

// IDL Request: a client's command.
struct Request {
  std::string client_id;
  int64_t request_id = 0;
  int32_t kind = 0;  // a RequestKind value
  int64_t run_id = 0;
  std::string body;  // JSON parameters

  friend bool operator==(const Request&, const Request&) = default;
};

// IDL Reply: the server's answer to the Request (client_id, request_id).
struct Reply {
  std::string client_id;
  int64_t request_id = 0;
  int32_t code = 0;     // 0 ok, else an error code
  std::string message;  // human-readable error text ("" when ok)
  int64_t run_id = 0;
  int64_t last_frame_committed = 0;
  std::string body;  // JSON results

  friend bool operator==(const Reply&, const Reply&) = default;
};

// InvalidArgument naming the first bad field ("frames[3].agents[1].detections[7].box: l must be
// positive ...") when a box is invalid for Box3D::Make (bounds included), a score, timestamp or
// transform entry is not finite, a transform's translation is beyond kMaxBoxCoordinate, a frame
// index is negative or above 999999, a sequence name is not 1 to 128 printable ASCII characters
// without '/' or '\' (or is . or ..), an agent's age is not in [0, kMaxAgentAge], or ground
// truth is present without has_ground_truth.
Status ValidateFrameBatch(const FrameBatch& batch);

// The largest age of an agent's boxes a frame takes [s]: a link 10 s late is no link.
inline constexpr double kMaxAgentAge = 10.0;

// InvalidArgument "<where>: '<name>' is not <what> (1 to 128 printable ASCII characters, no '/' or
// '\', not . or ..)" unless `name` is such a plain name: what a sequence name (a file name of
// cdkf export, a JSON key of the evaluation) and an agent name (a folder of cdkf track) must be.
// The name is shown with other bytes as \xNN.
Status CheckPlainName(const std::string& name, const std::string& where, const std::string& what);

// ---- Client partitions
// ---------------------------------------------------------------------------
//
// A server with client partitions (cdkf-server --client-partitions) reads every partition
// "<base>/<identity>" and answers each client in its own; under DDS Security each identity's
// grant allows only its partition (scripts/gen-dds-security.sh), so the partition a request
// comes from is the authenticated identity of its sender.

// InvalidArgument "<where>: '<name>' is not an identity (1 to 64 letters, digits, '.', '_',
// '-')" unless `name` is one: what a client partition's last part must be (no DDS partition
// pattern characters such as '*' or '?').
Status CheckIdentityName(const std::string& name, const std::string& where);
// "<base>/<identity>".
std::string ClientPartition(const std::string& base, const std::string& identity);
// The identity of a client partition "<base>/<identity>"; "" when `partition` is not one.
std::string IdentityOfPartition(const std::string& base, const std::string& partition);

// ---- Entities ----------------------------------------------------------------------------------

// Where and how to join DDS.
struct DdsConfig {
  // Cyclone DDS XML configuration file. "" = CYCLONEDDS_URI if set, else DefaultConfigPath().
  std::string config_path;
  // DDS domain id; processes must agree on it.
  uint32_t domain = 0;
  // DDS partition joined by every Writer and Reader of the Participant.
  std::string partition = "cdkf";
  // Published with the participant (its DDS USER_DATA QoS): what every other participant of the
  // domain learns of it in discovery (Participant::Peers). A server announces itself here.
  std::string user_data;
};

// Another participant of the domain, as discovery knows it.
struct Peer {
  std::string participant;  // 32 hex digits of its GUID
  std::string user_data;    // its DdsConfig::user_data
};

// The loopback configuration: share/cdkf/cyclonedds-loopback.xml beside an installed program
// (<prefix>/bin/../share/cdkf/), else the source tree's transport/cyclonedds-loopback.xml
// (compiled in).
std::string DefaultConfigPath();

// Owns one dds_entity_t (a DDS handle is an int32) and deletes it on destruction. Move-only.
class Entity {
 public:
  Entity() = default;
  explicit Entity(int32_t handle) : handle_(handle) {}
  ~Entity();
  Entity(Entity&& other) noexcept : handle_(other.handle_) { other.handle_ = 0; }
  Entity& operator=(Entity&& other) noexcept;
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;

  int32_t get() const { return handle_; }

 private:
  int32_t handle_ = 0;
};

// A DDS domain participant in DdsConfig's domain and partition.
class Participant {
 public:
  // NotFound naming the file when the configuration file cannot be read; InvalidArgument when
  // the domain is already used in this process with another configuration; IoError with
  // Cyclone's text when Cyclone refuses the configuration or the participant.
  static Result<Participant> Create(const DdsConfig& config);

  Participant(Participant&& other) noexcept;
  Participant& operator=(Participant&& other) noexcept;
  ~Participant();

  int32_t handle() const { return participant_.get(); }
  uint32_t domain() const { return domain_; }
  const std::string& partition() const { return partition_; }
  // The configuration in effect: a file path, or "$CYCLONEDDS_URI".
  const std::string& config() const { return config_; }
  // The other participants of the domain that discovery knows now (in any partition; this one
  // not included). A participant appears once DDS discovery (and, under DDS Security, its
  // authentication) has completed: on loopback within tens of milliseconds.
  Result<std::vector<Peer>> Peers() const;
  // This participant's GUID, as Peer::participant and Sender::participant show others'.
  std::string Guid() const;

 private:
  Participant() = default;
  void Release();

  Entity participant_;
  uint32_t domain_ = 0;
  bool holds_domain_ = false;
  std::string partition_;
  std::string config_;
};

// Interrupts Reader::Take calls blocked on the Readers it was given to (a DDS guard condition).
// Trigger() latches: every Take returns at once with woken = true until Reset().
class Wakeup {
 public:
  static Result<Wakeup> Create(const Participant& participant);

  // Thread-safe. Returns an error only if the guard condition was deleted.
  Status Trigger();
  Status Reset();
  bool triggered() const;
  int32_t handle() const { return guard_.get(); }

 private:
  Wakeup() = default;
  Entity guard_;
};

// The topic name each wire type travels on by default.
template <typename T>
const char* DefaultTopicName();
template <>
const char* DefaultTopicName<Request>();  // "cdkf_Request"
template <>
const char* DefaultTopicName<Reply>();  // "cdkf_Reply"
template <>
const char* DefaultTopicName<FrameBatch>();  // "cdkf_FrameBatch"

// Writes samples of T (Request, Reply or FrameBatch) to a topic in the Participant's partition,
// or in `partition` when one is given (a server answering a client in the client's partition).
template <typename T>
class Writer {
 public:
  static Result<Writer> Create(const Participant& participant, std::string topic_name = "",
                               const std::string& partition = "");

  // Blocks up to Cyclone's reliable max_blocking_time (kMaxBlockingTime) when the writer's
  // history is full; IoError naming the topic on failure.
  Status Write(const T& sample);

  // OK once at least `count` readers are matched; IoError after `timeout` otherwise.
  Status WaitForReaders(size_t count, std::chrono::nanoseconds timeout);
  // The readers matched now (0 when the status cannot be read).
  size_t MatchedReaders() const;

  const std::string& topic_name() const { return topic_name_; }

 private:
  Writer() = default;
  Entity topic_;
  Entity publisher_;
  Entity writer_;
  std::string topic_name_;
};

// Who wrote a sample, as DDS discovery knows its writer. Unlike a client id in a sample, a
// participant cannot choose its GUID; under DDS Security it is authenticated, and the partition
// is one its grant allows (transport/security/README.md, "Identities").
struct Sender {
  std::string participant;  // 32 hex digits of the writing participant's GUID ("" when gone)
  std::string partition;    // the writer's partition ("" when gone)

  friend bool operator==(const Sender&, const Sender&) = default;
};

template <typename T>
struct TakeResult {
  std::vector<T> samples;       // in write order per writer; at most max_samples
  std::vector<Sender> senders;  // senders[i] wrote samples[i]
  bool woken = false;           // the Wakeup was triggered
};

// Takes samples of T from a topic in the Participant's partition, or in `partition` when one is
// given; it may be a pattern ("cdkf/*" reads every client partition "cdkf/<name>"; DDS partition
// patterns use '*' and '?').
template <typename T>
class Reader {
 public:
  // `wakeup`, if given, interrupts Take (REQUIRES: it outlives the Reader). A `best_effort`
  // reader takes what arrives and acknowledges nothing, so no writer keeps samples for it: for
  // a reader whose process may die while others write to it (a server's probe of other servers,
  // which reads every reply on the partition: while a reliable reader of a killed process stays
  // matched, up to its lease of 10 s, every writer of the topic holds what it writes for it).
  static Result<Reader> Create(const Participant& participant, const Wakeup* wakeup = nullptr,
                               std::string topic_name = "", const std::string& partition = "",
                               bool best_effort = false);

  // Returns as soon as at least one sample is available (up to max_samples of them), when the
  // wakeup is triggered, or after `timeout` with no samples. timeout 0 polls.
  // REQUIRES: max_samples > 0.
  Result<TakeResult<T>> Take(size_t max_samples, std::chrono::nanoseconds timeout);

  // OK once at least `count` writers are matched; IoError after `timeout` otherwise.
  Status WaitForWriters(size_t count, std::chrono::nanoseconds timeout);

  const std::string& topic_name() const { return topic_name_; }

 private:
  Reader() = default;
  // The participant and partition of a matched writer (TakeResult::senders), cached per writer.
  Sender SenderOf(uint64_t publication);
  Entity topic_;
  Entity subscriber_;
  Entity reader_;
  Entity read_condition_;
  Entity waitset_;
  int32_t wakeup_ = 0;  // guard condition handle, not owned
  std::string topic_name_;
  std::map<uint64_t, Sender> senders_;  // publication handle -> its writer's participant
  size_t loan_size_ = 0;  // the largest take so far: Cyclone's cached loan of this reader
};

// A reader that DDS discovery reports (the DCPSSubscription built-in topic): another
// participant's, or this one's.
struct Subscription {
  std::string topic;
  std::vector<std::string> partitions;
  std::string participant;  // 32 hex digits of its participant's GUID
};

// Watches the readers that appear in the domain, so that a server can create a writer in the
// partition of each client that subscribes to its replies. Thread-compatible.
class SubscriptionWatcher {
 public:
  // `wakeup`, if given, interrupts Take (REQUIRES: it outlives the watcher).
  static Result<SubscriptionWatcher> Create(const Participant& participant,
                                            const Wakeup* wakeup = nullptr);

  // The readers discovered since the last call (each once; those already gone are skipped).
  // Waits up to `timeout` for the first; returns early, maybe empty, when the wakeup triggers.
  Result<std::vector<Subscription>> Take(std::chrono::nanoseconds timeout);

 private:
  SubscriptionWatcher() = default;
  Entity reader_;
  Entity read_condition_;
  Entity waitset_;
};

// Reliable writers block at most this long when the history is full.
inline constexpr std::chrono::seconds kMaxBlockingTime{10};

extern template class Writer<Request>;
extern template class Writer<Reply>;
extern template class Writer<FrameBatch>;
extern template class Reader<Request>;
extern template class Reader<Reply>;
extern template class Reader<FrameBatch>;

}  // namespace cdkf::transport
