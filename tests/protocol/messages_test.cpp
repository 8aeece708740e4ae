// The typed messages (protocol/messages.h): every request and reply survives its codec, bodies
// are those of wire version 1 field for field, and a bad body is an error naming the field.
#include "cdkf/protocol/messages.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "cdkf/protocol/announcement.h"

namespace cdkf::protocol {
namespace {

using nlohmann::json;

template <typename Req>
Req RoundTrip(const Req& r) {
  Result<Req> back = DecodeRequest<Req>(EncodeRequest(r));
  EXPECT_TRUE(back.ok()) << back.status().ToString();
  return *back;
}

template <typename Rep>
Rep RoundTripReply(const Rep& r) {
  transport::Reply wire;
  EncodeReply(r, &wire);
  Result<Rep> back = DecodeReply<Rep>(wire);
  EXPECT_TRUE(back.ok()) << back.status().ToString();
  return *back;
}

storage::RunRow SomeRun() {
  storage::RunRow r;
  r.id = 7;
  r.info.name = "sweep-3";
  r.info.preset = "cdkf";
  r.info.dataset = "v2v4real/train";
  r.info.protocol = "ab3dmot";
  r.info.iou = 0.5;
  r.info.software_version = "0.2.0";
  r.status = storage::RunStatus::kComplete;
  r.created = "2026-12-21T00:00:00.000Z";
  r.finished = "2026-12-21T00:01:00.000Z";
  r.frames = 1234;
  return r;
}

TEST(MessagesTest, RequestsRoundTrip) {
  BeginRunRequest b;
  b.name = "n";
  b.preset = "ab3dmot";
  b.config = R"({"preset": "cdkf"})";
  b.dataset = "d";
  b.protocol = "ab3dmot";
  b.iou = 0.7;
  const BeginRunRequest b2 = RoundTrip(b);
  EXPECT_EQ(b2.name, "n");
  EXPECT_EQ(b2.preset, "ab3dmot");
  EXPECT_EQ(b2.config, b.config);
  EXPECT_EQ(b2.dataset, "d");
  EXPECT_EQ(b2.protocol, "ab3dmot");
  EXPECT_EQ(b2.iou, 0.7);
  EXPECT_EQ(RoundTrip(AbortRequest{9, "why"}).reason, "why");
  EXPECT_EQ(RoundTrip(AbortRequest{9, "why"}).run_id, 9);
  const QueryRunsRequest q = RoundTrip(QueryRunsRequest{"a", "b", "failed"});
  EXPECT_EQ(q.name + q.preset + q.status, "abfailed");
  const TracksRequest t = RoundTrip(TracksRequest{3, "0001", 17});
  EXPECT_EQ(t.run_id, 3);
  EXPECT_EQ(t.sequence, "0001");
  EXPECT_EQ(t.frame, 17);
  EXPECT_EQ(RoundTrip(EndRunRequest{5}).run_id, 5);
  EXPECT_EQ(RoundTrip(EndRunRequest{5, "c0ffee"}).credential, "c0ffee");
  EXPECT_EQ(RoundTrip(ResumeRequest{6, "c0ffee"}).credential, "c0ffee");
  EXPECT_EQ(RoundTrip(AbortRequest{9, "why", "c0ffee"}).credential, "c0ffee");
  // Without a credential the bodies stay version 1's.
  EXPECT_TRUE(EncodeRequest(EndRunRequest{5}).body.empty());
  EXPECT_EQ(json::parse(EncodeRequest(AbortRequest{9, "why"}).body),
            json::parse(R"({"reason": "why"})"));
  EXPECT_EQ(RoundTrip(ResumeRequest{6}).run_id, 6);
  EXPECT_EQ(RoundTrip(SummaryRequest{8}).run_id, 8);
}

TEST(MessagesTest, BodiesAreThoseOfWireVersionOne) {
  // What clients of version 1 send and servers of version 1 read, key for key.
  BeginRunRequest b;
  b.name = "n";
  const transport::Request w = EncodeRequest(b);
  EXPECT_EQ(w.kind, static_cast<int32_t>(RequestKind::kBeginRun));
  EXPECT_EQ(json::parse(w.body),
            json::parse(R"({"name": "n", "preset": "cdkf", "dataset": "", "protocol": "3d",
                            "iou": 0.25})"));
  // A version-1 client may send the configuration as a JSON object, not as its text.
  transport::Request old = w;
  old.body = R"({"name": "n", "config": {"preset": "ab3dmot"}})";
  Result<BeginRunRequest> d = DecodeRequest<BeginRunRequest>(old);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(json::parse(d->config), json::parse(R"({"preset": "ab3dmot"})"));
  EXPECT_EQ(d->protocol, "3d") << "a missing field takes its default";
  // An empty body is every default; an unknown field is ignored.
  old.body = R"({"name": "m", "priority": 3})";
  EXPECT_EQ(DecodeRequest<BeginRunRequest>(old)->name, "m");
  transport::Request tracks = EncodeRequest(TracksRequest{1, "0000", -1});
  EXPECT_EQ(json::parse(tracks.body), json::parse(R"({"sequence": "0000", "frame": -1})"));
  transport::Reply ack;
  EncodeReply(BatchAck{4, true, 80}, &ack);
  EXPECT_EQ(json::parse(ack.body), json::parse(R"({"batch": 4, "duplicate": true})"));
  EXPECT_EQ(ack.last_frame_committed, 80);
}

TEST(MessagesTest, ABadRequestBodyNamesTheMessageAndTheField) {
  transport::Request r = EncodeRequest(BeginRunRequest{});
  auto error_of = [&](const std::string& body) {
    r.body = body;
    Result<BeginRunRequest> d = DecodeRequest<BeginRunRequest>(r);
    EXPECT_FALSE(d.ok()) << body;
    EXPECT_EQ(d.status().code(), Status::Code::kInvalidArgument);
    return d.status().message();
  };
  EXPECT_EQ(error_of(R"({"iou": "high"})"),
            "begin_run request: iou: expected a number, got string");
  EXPECT_EQ(error_of(R"({"name": 3})"), "begin_run request: name: expected a string, got number");
  EXPECT_EQ(error_of(R"({"config": [1]})"),
            "begin_run request: config: expected a JSON object or its text, got array");
  EXPECT_EQ(error_of("{"), "begin_run request: the body is not valid JSON");
  EXPECT_EQ(error_of("[1, 2]"), "begin_run request: the body is array, not an object");
  transport::Request t = EncodeRequest(TracksRequest{1, "0000", 0});
  t.body = R"({"frame": 1e20})";
  Result<TracksRequest> tr = DecodeRequest<TracksRequest>(t);
  ASSERT_FALSE(tr.ok());
  EXPECT_EQ(tr.status().message(), "tracks request: frame: expected an integer, got number");
  t.body = R"({"frame": 4294967296})";
  EXPECT_EQ(DecodeRequest<TracksRequest>(t).status().message(),
            "tracks request: frame: 4294967296 is out of range");
}

TEST(MessagesTest, RepliesRoundTrip) {
  EXPECT_EQ(RoundTripReply(BeginRunReply{12}).run_id, 12);
  EXPECT_EQ(RoundTripReply(BeginRunReply{12, "c0ffee"}).credential, "c0ffee");
  const EndRunReply e = RoundTripReply(EndRunReply{R"({"iou": 0.25})", 40});
  EXPECT_EQ(e.frames, 40);
  EXPECT_EQ(json::parse(e.evaluation_json), json::parse(R"({"iou": 0.25})"));
  const QueryRunsReply q = RoundTripReply(QueryRunsReply{{SomeRun(), SomeRun()}});
  ASSERT_EQ(q.runs.size(), 2u);
  storage::RunRow expect = SomeRun();  // the configuration is not on the wire
  EXPECT_EQ(q.runs[1].id, expect.id);
  EXPECT_EQ(q.runs[1].info, expect.info);
  EXPECT_EQ(q.runs[1].status, expect.status);
  EXPECT_EQ(q.runs[1].created, expect.created);
  EXPECT_EQ(q.runs[1].finished, expect.finished);
  EXPECT_EQ(q.runs[1].frames, expect.frames);
  const SummaryReply s = RoundTripReply(SummaryReply{SomeRun(), ""});
  EXPECT_TRUE(s.evaluation_json.empty()) << "no evaluation travels as null";
  EXPECT_EQ(RoundTripReply(SummaryReply{SomeRun(), R"({"a": 1})"}).evaluation_json, R"({"a":1})");
  storage::TrackRow track{"", 3, 9, Box3D{1.5, -2, 30.25, 4, 1.8, 1.6, 0.125}, 0.75};
  const TracksReply t = RoundTripReply(TracksReply{{track}});
  ASSERT_EQ(t.tracks.size(), 1u);
  EXPECT_EQ(t.tracks[0], track) << "doubles survive exactly";
  const ResumeReply r = RoundTripReply(ResumeReply{5, 40, "0001", 3, true});
  EXPECT_EQ(r.next_batch, 5);
  EXPECT_EQ(r.frames, 40);
  EXPECT_EQ(r.sequence, "0001");
  EXPECT_EQ(r.frame, 3);
  EXPECT_TRUE(r.replayed);
  LatencyHistogram h;
  h.Add(std::chrono::microseconds(300));
  const StatusReply st = RoundTripReply(StatusReply{"0.2.0", {3, 4}, 2, {{"track", h.Read()}}});
  EXPECT_EQ(st.version, "0.2.0");
  EXPECT_EQ(st.active_runs, (std::vector<int64_t>{3, 4}));
  EXPECT_EQ(st.workers, 2);
  ASSERT_EQ(st.stages.size(), 1u);
  EXPECT_EQ(st.stages[0].first, "track");
  EXPECT_EQ(st.stages[0].second.count, 1u);
}

TEST(MessagesTest, AMalformedReplyIsAnErrorNotAnException) {
  transport::Reply r;
  r.body = "not json";
  EXPECT_EQ(DecodeReply<QueryRunsReply>(r).status().code(), Status::Code::kCorruption);
  EXPECT_EQ(DecodeReply<EndRunReply>(r).status().code(), Status::Code::kCorruption);
  r.body = R"([{"id": "seven"}])";
  EXPECT_EQ(DecodeReply<QueryRunsReply>(r).status().message(),
            "query_runs reply[0]: id: expected an integer, got string");
  r.body = R"([{"id": 1, "status": "exploded"}])";
  EXPECT_NE(DecodeReply<QueryRunsReply>(r).status().message().find("status"), std::string::npos);
  r.body = R"({"evaluation": null})";
  EXPECT_EQ(DecodeReply<SummaryReply>(r).status().message(), "summary reply: run: missing");
  r.body = R"({"version": "x", "stages": {"track": {"count": "many"}}})";
  EXPECT_NE(DecodeReply<StatusReply>(r).status().message().find("stages.track"), std::string::npos);
  r.body = R"({"batch": "4"})";
  EXPECT_EQ(DecodeReply<BatchAck>(r).status().message(),
            "batch acknowledgement: batch: expected an integer, got string");
  r.run_id = 0;
  EXPECT_FALSE(DecodeReply<BeginRunReply>(r).ok()) << "a BeginRun reply without a run";
}

// A page of stored input frames (the report's stored run over DDS): every agent's pose and
// detections and the ground truth come back bit for bit, a frame without ground truth stays
// without, and a malformed page names the frame and field.
TEST(MessagesTest, StoredInputPagesRoundTripExactly) {
  const InputsRequest q = RoundTrip(InputsRequest{7, "0003", 120, 50});
  EXPECT_EQ(q.run_id, 7);
  EXPECT_EQ(q.sequence, "0003");
  EXPECT_EQ(q.first, 120);
  EXPECT_EQ(q.max_frames, 50);
  transport::Request bad = EncodeRequest(InputsRequest{7, "0003", 0, 0});
  EXPECT_EQ(DecodeRequest<InputsRequest>(bad).status().message(),
            "inputs request: max_frames: expected at least 1, got 0");

  storage::FrameInput f;
  f.sequence = "0003";
  f.frame = 120;
  f.timestamp = 12.000000000000002;
  tracker::AgentFrame ego, other;
  tracker::Detection d;
  d.box = Box3D{1.0 / 3, -1.7, 22.125, 4.2, 1.9, 1.55, -0.1};
  d.score = 0.8123456789;
  d.type = 2;
  d.alpha = 0.25;
  d.x1 = 1, d.y1 = 2, d.x2 = 3, d.y2 = 4;
  ego.detections = {d, d};
  other.ego_T_agent = {10.5, -3.25, 0.0625};
  other.detections = {d};
  f.agents = {ego, other};
  f.has_ground_truth = true;
  eval::TrackingObject o;
  o.frame = 120;
  o.track_id = 42;
  o.type = "car";
  o.truncation = 1;
  o.occlusion = 2;
  o.box = Box3D{5, -1.5, 1.0 / 7, 4, 2, 1.5, 3.0};
  f.ground_truth = {o};
  storage::FrameInput g = f;
  g.frame = 121;
  g.has_ground_truth = false;
  g.ground_truth.clear();
  const InputsReply r = RoundTripReply(InputsReply{{f, g}, 130});
  EXPECT_EQ(r.next, 130);
  ASSERT_EQ(r.frames.size(), 2u);
  const storage::FrameInput& a = r.frames[0];
  EXPECT_EQ(a.frame, 120);
  EXPECT_EQ(a.timestamp, f.timestamp);
  ASSERT_EQ(a.agents.size(), 2u);
  EXPECT_EQ(a.agents[1].ego_T_agent.tx, 10.5);
  EXPECT_EQ(a.agents[1].ego_T_agent.yaw, 0.0625);
  ASSERT_EQ(a.agents[0].detections.size(), 2u);
  const tracker::Detection& back = a.agents[0].detections[1];
  EXPECT_EQ(back.box, d.box) << "doubles survive exactly";
  EXPECT_EQ(back.score, d.score);
  EXPECT_EQ(back.type, 2);
  EXPECT_EQ(back.y2, 4);
  ASSERT_EQ(a.ground_truth.size(), 1u);
  EXPECT_EQ(a.ground_truth[0].track_id, 42);
  EXPECT_EQ(a.ground_truth[0].type, "car");
  EXPECT_EQ(a.ground_truth[0].occlusion, 2);
  EXPECT_EQ(a.ground_truth[0].frame, 120);
  EXPECT_EQ(a.ground_truth[0].box, o.box);
  EXPECT_TRUE(a.has_ground_truth);
  EXPECT_FALSE(r.frames[1].has_ground_truth);

  transport::Reply wire;
  wire.body = R"({"frames": [{"frame": 1, "timestamp": 0, "agents": [{"pose": [0, 0, 0],
              "boxes": [[1, 2, 3]]}], "ground_truth": null}], "next": -1})";
  EXPECT_EQ(DecodeReply<InputsReply>(wire).status().message(),
            "inputs reply: frames[0]: agents[0]: boxes[0]: expected 14 numbers");
  wire.body = R"({"frames": [{"frame": 1, "timestamp": 0, "agents": [],
              "ground_truth": [[1, 2]]}], "next": -1})";
  EXPECT_NE(DecodeReply<InputsReply>(wire).status().message().find(
                "frames[0]: ground_truth[0]: expected [id, type"),
            std::string::npos);
  wire.body = R"({"next": -1})";
  EXPECT_EQ(DecodeReply<InputsReply>(wire).status().code(), Status::Code::kCorruption);
}

TEST(MessagesTest, ReplyCodesMapBothWays) {
  EXPECT_EQ(ReplyCodeOf(Status::InvalidArgument("x")), kBadRequest);
  EXPECT_EQ(ReplyCodeOf(Status::NotFound("x")), kNotFound);
  EXPECT_EQ(ReplyCodeOf(Status::IoError("x")), kInternal);
  transport::Reply r;
  r.code = kNotFound;
  r.message = "run 4 is not in progress on this server";
  EXPECT_EQ(StatusOfReply(r).code(), Status::Code::kNotFound);
  EXPECT_EQ(StatusOfReply(r).message(), r.message);
  r.code = 99;  // a newer server's code
  EXPECT_EQ(StatusOfReply(r).code(), Status::Code::kInternal);
}

TEST(MessagesTest, AnAddressIsAddedToAnyBodyAndReadBack) {
  for (transport::Request r : {EncodeRequest(StatusRequest{}), EncodeRequest(SummaryRequest{7}),
                               EncodeRequest(BeginRunRequest{"n", "cdkf", "", "d", "3d", 0.5})}) {
    const std::string before = r.body;
    EXPECT_EQ(AddresseeOf(r), "");
    AddressTo("0123456789abcdef0123456789abcdef", &r);
    EXPECT_EQ(AddresseeOf(r), "0123456789abcdef0123456789abcdef");
    AddressTo("ffff", &r);  // a retry names another server
    EXPECT_EQ(AddresseeOf(r), "ffff");
    // The request's own fields are kept: it decodes as before.
    if (r.kind == static_cast<int32_t>(RequestKind::kBeginRun)) {
      Result<BeginRunRequest> b = DecodeRequest<BeginRunRequest>(r);
      ASSERT_TRUE(b.ok()) << b.status().ToString();
      EXPECT_EQ(b->name, "n");
      EXPECT_EQ(b->dataset, "d");
      EXPECT_EQ(b->iou, 0.5);
    }
  }
  transport::Request odd;
  odd.body = R"({"server": 12})";
  EXPECT_EQ(AddresseeOf(odd), "") << "not a string: no address";
  odd.body = R"(["server"])";
  EXPECT_EQ(AddresseeOf(odd), "");
  AddressTo("x", &odd);
  EXPECT_EQ(odd.body, R"(["server"])") << "a bad body is left for the server to name";
}

TEST(AnnouncementTest, RoundTripsAndServersOfNamesTheirParticipants) {
  ServerAnnouncement a;
  a.store = "postgresql://db/cdkf";
  a.partition = "lab";
  a.shared = true;
  a.host = "h";
  a.pid = 42;
  a.version = "v";
  std::optional<ServerAnnouncement> back = DecodeAnnouncement(EncodeAnnouncement(a));
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->store, a.store);
  EXPECT_TRUE(back->shared);
  EXPECT_EQ(back->pid, 42);
  // An announcement of an earlier version (no "shared"), a wrong type, a non-server.
  back = DecodeAnnouncement(R"({"cdkf_server":1,"store":"s","partition":"lab"})");
  ASSERT_TRUE(back.has_value());
  EXPECT_FALSE(back->shared);
  back = DecodeAnnouncement(R"({"cdkf_server":1,"store":"s","partition":"lab","shared":"yes",)"
                            R"("client_partitions":3})");
  ASSERT_TRUE(back.has_value()) << "wrong types are defaults, not an exception";
  EXPECT_FALSE(back->shared);
  EXPECT_FALSE(back->client_partitions);
  const std::vector<transport::Peer> peers = {
      {"aa", EncodeAnnouncement(a)}, {"bb", "not a server"}, {"cc", EncodeAnnouncement(a)}};
  const std::vector<ServerAnnouncement> servers = ServersOf(peers, "lab");
  ASSERT_EQ(servers.size(), 2u);
  EXPECT_EQ(servers[0].participant, "aa");
  EXPECT_EQ(servers[1].participant, "cc");
  EXPECT_TRUE(ServersOf(peers, "other").empty());
}

TEST(AnnouncementTest, AnnouncedControlCharactersAreEscapedAndLongFieldsRefused) {
  ServerAnnouncement a;
  a.store = "sqlite:evil\x1b[2J:/x\x07";
  a.partition = "lab";
  a.host = "h\x1b]0;owned\x07\\";
  a.pid = 7;
  std::optional<ServerAnnouncement> back = DecodeAnnouncement(EncodeAnnouncement(a));
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->host, a.host) << "decoded as announced; escaped where printed";
  EXPECT_EQ(back->Describe(),
            "host h\\x1b]0;owned\\x07\\\\, pid 7, store sqlite:evil\\x1b[2J:/x\\x07");
  // Fields past their bounds, and user data past its bound, are no announcement.
  ServerAnnouncement long_host = a;
  long_host.host = std::string(kMaxAnnouncedHost + 1, 'h');
  EXPECT_FALSE(DecodeAnnouncement(EncodeAnnouncement(long_host)).has_value());
  ServerAnnouncement long_version = a;
  long_version.version = std::string(kMaxAnnouncedVersion + 1, 'v');
  EXPECT_FALSE(DecodeAnnouncement(EncodeAnnouncement(long_version)).has_value());
  ServerAnnouncement long_store = a;
  long_store.store = std::string(kMaxAnnouncedStore + 1, 's');
  EXPECT_FALSE(DecodeAnnouncement(EncodeAnnouncement(long_store)).has_value());
  const std::string padded = R"({"cdkf_server":1,"store":"s","partition":"lab","pad":")" +
                             std::string(kMaxAnnouncementBytes, ' ') + "\"}";
  EXPECT_FALSE(DecodeAnnouncement(padded).has_value());
  ServerAnnouncement longest = a;
  longest.host = std::string(kMaxAnnouncedHost, 'h');
  EXPECT_TRUE(DecodeAnnouncement(EncodeAnnouncement(longest)).has_value());
}

}  // namespace
}  // namespace cdkf::protocol
