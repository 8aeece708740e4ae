// The wire, byte for byte: one fully populated instance of every request and reply message
// (protocol/messages.h) encodes to the bytes that the codec of commit 33b4754 wrote (kind, run
// id, frame count and JSON body), and decodes back to a message that encodes to them again.
// A change of the codec that changes a byte fails here.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "cdkf/protocol/messages.h"

namespace cdkf::protocol {
namespace {

// A message as it goes on the wire: a request's kind, run id and body, or a reply's run id,
// frame count and body.
struct Wire {
  std::string message;
  int32_t kind = 0;
  int64_t run_id = 0;
  int64_t frames = 0;
  std::string body;
};

template <typename Req>
Wire OfRequest(const std::string& message, const Req& r) {
  const transport::Request w = EncodeRequest(r);
  return {message, w.kind, w.run_id, 0, w.body};
}

template <typename Rep>
Wire OfReply(const std::string& message, const Rep& r) {
  transport::Reply w;
  EncodeReply(r, &w);
  return {message, 0, w.run_id, w.last_frame_committed, w.body};
}

// The request encoded, decoded and encoded again: both encodings must be the same bytes.
template <typename Req>
Wire Request(const std::string& message, const Req& r) {
  const transport::Request first = EncodeRequest(r);
  Result<Req> back = DecodeRequest<Req>(first);
  EXPECT_TRUE(back.ok()) << message << ": " << back.status().ToString();
  if (back.ok()) {
    const transport::Request again = EncodeRequest(*back);
    EXPECT_EQ(again, first) << message << " does not decode back to its bytes";
  }
  return OfRequest(message, r);
}

template <typename Rep>
Wire Reply(const std::string& message, const Rep& r) {
  transport::Reply first;
  EncodeReply(r, &first);
  Result<Rep> back = DecodeReply<Rep>(first);
  EXPECT_TRUE(back.ok()) << message << ": " << back.status().ToString();
  if (back.ok()) {
    transport::Reply again;
    EncodeReply(*back, &again);
    EXPECT_EQ(again, first) << message << " does not decode back to its bytes";
  }
  return OfReply(message, r);
}

storage::RunRow FullRun() {
  storage::RunRow r;
  r.id = 42;
  r.info.name = "sweep \"3\"";
  r.info.preset = "cdkf";
  r.info.config_json = R"({"preset":"cdkf","tracker":{"max_age":3}})";
  r.info.dataset = "v2v4real/train";
  r.info.protocol = "ab3dmot";
  r.info.software_version = "0.9.1";
  r.info.iou = 0.7;
  r.info.client_version = "0.9.0";
  r.info.source_commit = "33b4754+dirty";
  r.info.agents_json = R"([{"absolute":"/data/ego","folder":"ego","name":"ego"}])";
  r.info.tags = {{"owner", "ana"}, {"sweep", "3"}};
  r.info.note = "line one\nline two";
  r.status = storage::RunStatus::kComplete;
  r.created = "2026-12-21T00:00:00.000Z";
  r.finished = "2026-12-21T00:01:00.125Z";
  r.frames = 1234;
  return r;
}

std::vector<Wire> EveryMessage() {
  std::vector<Wire> out;

  BeginRunRequest begin;
  begin.name = "sweep-3";
  begin.preset = "ab3dmot";
  begin.config = R"({"preset":"cdkf"})";
  begin.dataset = "v2v4real/val";
  begin.protocol = "ab3dmot";
  begin.iou = 0.5;
  begin.tags = {{"k", "v"}, {"team", "a b"}};
  begin.note = "a note";
  begin.client_version = "0.9.0";
  begin.source_commit = "0123456789abcdef0123456789abcdef01234567";
  begin.agents = {{"ego", "dets/ego", "/abs/dets/ego"}, {"cav", "dets/cav", "/abs/dets/cav"}};
  begin.request_key = "key-1";
  out.push_back(Request("begin_run request", begin));
  out.push_back(Request("begin_run request (defaults)", BeginRunRequest{}));
  out.push_back(Request("end_run request", EndRunRequest{5, "c0ffee"}));
  out.push_back(Request("end_run request (no credential)", EndRunRequest{5}));
  out.push_back(Request("abort request", AbortRequest{9, "why \u00e9", "c0ffee"}));
  QueryRunsRequest query;
  query.name = "sweep";
  query.preset = "cdkf";
  query.status = "complete";
  query.listing = true;
  query.since = "2026-12-01T00:00:00Z";
  query.dataset = "val";
  query.tags = {"team", "k=v"};
  query.where = {"MOTA > 0.5", "frames >= 10"};
  query.sort = "MOTA:desc";
  query.limit = 20;
  query.offset = 40;
  query.columns = {"HOTA", "tags"};
  out.push_back(Request("query_runs request", query));
  out.push_back(Request("query_runs request (plain)", QueryRunsRequest{"a", "b", "failed"}));
  out.push_back(Request("summary request", SummaryRequest{8}));
  UpdateRunRequest update;
  update.run_id = 11;
  update.set_tags = {{"k", "v2"}};
  update.remove_tags = {"old", "older"};
  update.note = "new note";
  update.credential = "c0ffee";
  out.push_back(Request("update_run request", update));
  out.push_back(Request("update_run request (no note)", UpdateRunRequest{12}));
  out.push_back(Request("delete_run request", DeleteRunRequest{13, "c0ffee"}));
  out.push_back(Request("status request", StatusRequest{}));
  out.push_back(Request("tracks request", TracksRequest{3, "0001", 17}));
  out.push_back(Request("inputs request", InputsRequest{4, "0002", 30, 50}));
  out.push_back(Request("resume request", ResumeRequest{6, "c0ffee"}));

  out.push_back(Reply("begin_run reply", BeginRunReply{42, "secret"}));
  out.push_back(Reply("begin_run reply (no credential)", BeginRunReply{43, ""}));
  out.push_back(
      Reply("end_run reply", EndRunReply{R"({"metrics":{"MOTA":0.5},"sequences":{}})", 1234}));
  out.push_back(Reply("abort reply", AbortReply{}));
  QueryRunsReply listing;
  listing.runs = {FullRun(), FullRun()};
  listing.runs[1].id = 43;
  listing.runs[1].status = storage::RunStatus::kFailed;
  listing.runs[1].info.agents_json = "[]";
  listing.listing = true;
  listing.metrics = {{{"MOTA", 0.8125}, {"IDS", 3.0}, {"HOTA", 0.625}}, {}};
  listing.columns = {{{"HOTA", 0.625}, {"tags", std::string("owner=ana,sweep=3")}}, {}};
  listing.total = 7;
  listing.offset = 2;
  out.push_back(Reply("query_runs reply", listing));
  QueryRunsReply plain;
  plain.runs = {FullRun()};
  plain.total = 1;
  out.push_back(Reply("query_runs reply (plain)", plain));
  out.push_back(Reply("summary reply", SummaryReply{FullRun(), R"({"metrics":{"MOTA":0.5}})"}));
  storage::RunRow running = FullRun();
  running.status = storage::RunStatus::kRunning;
  running.info.config_json = "";
  running.finished = "";
  out.push_back(Reply("summary reply (no evaluation)", SummaryReply{running, ""}));
  out.push_back(Reply("update_run reply", UpdateRunReply{FullRun()}));
  out.push_back(Reply("delete_run reply", DeleteRunReply{}));
  StatusReply status;
  status.version = "0.9.1";
  status.active_runs = {3, 5};
  status.workers = 4;
  LatencyHistogram h;
  h.Add(std::chrono::microseconds(150));
  h.Add(std::chrono::milliseconds(12));
  status.stages = {{"queue", h.Read()}, {"track", LatencyHistogram::Snapshot{}}};
  out.push_back(Reply("status reply", status));
  TracksReply tracks;
  tracks.tracks = {{"", 17, 5, Box3D{1.5, -2.25, 0.125, 4.5, 1.75, 1.5, 0.25}, 0.875, 2},
                   {"", 17, 6, Box3D{-10, 3, 1, 0.75, 0.5, 1.75, -3.0}, 0.5, 1}};
  out.push_back(Reply("tracks reply", tracks));
  InputsReply inputs;
  storage::FrameInput frame;
  frame.frame = 30;
  frame.timestamp = 3.0625;
  tracker::AgentFrame ego;
  tracker::Detection d;
  d.box = Box3D{1.5, -2.25, 0.125, 4.5, 1.75, 1.5, 0.25};
  d.score = 0.9375;
  d.type = 2;
  d.alpha = -1.5;
  d.x1 = 10, d.y1 = 20, d.x2 = 110.5, d.y2 = 220.25;
  ego.detections = {d};
  tracker::AgentFrame cav;
  cav.ego_T_agent = {12.5, -3.25, 0.5};
  cav.detections = {d, d};
  cav.detections[1].type = 3;
  frame.agents = {ego, cav};
  frame.has_ground_truth = true;
  const eval::TrackingObject gt{.frame = 30,
                                .track_id = 7,
                                .type = "car",
                                .truncation = 1,
                                .occlusion = 2,
                                .alpha = 0.5,
                                .x1 = 1,
                                .y1 = 2,
                                .x2 = 3,
                                .y2 = 4,
                                .box = Box3D{5, 6, 7, 4, 2, 1.5, 0.125},
                                .score = -1};
  frame.ground_truth = {gt};
  storage::FrameInput bare;
  bare.frame = 31;
  bare.timestamp = 3.1;
  inputs.frames = {frame, bare};
  inputs.next = 32;
  out.push_back(Reply("inputs reply", inputs));
  out.push_back(Reply("resume reply", ResumeReply{7, 1200, "0003", 99, true}));
  out.push_back(Reply("batch acknowledgement", BatchAck{12, true, 1300}));
  return out;
}

// What the codec of commit 33b4754 wrote for EveryMessage(), in its order.
const Wire
    kGolden
        [] =
            {
                {"begin_run request", 1, 0, 0,
                 R"wire({"agents":[{"absolute":"/abs/dets/ego","folder":"dets/ego","name":"ego"},{"absolute":"/abs/dets/cav","folder":"dets/cav","name":"cav"}],"client_version":"0.9.0","config":"{\"preset\":\"cdkf\"}","dataset":"v2v4real/val","iou":0.5,"name":"sweep-3","note":"a note","preset":"ab3dmot","protocol":"ab3dmot","request_key":"key-1","source_commit":"0123456789abcdef0123456789abcdef01234567","tags":{"k":"v","team":"a b"}})wire"},
                {"begin_run request (defaults)", 1, 0, 0,
                 R"wire({"dataset":"","iou":0.25,"name":"","preset":"cdkf","protocol":"3d"})wire"},
                {"end_run request", 2, 5, 0, R"wire({"credential":"c0ffee"})wire"},
                {"end_run request (no credential)", 2, 5, 0, ""},
                {"abort request", 3, 9, 0, R"wire({"credential":"c0ffee","reason":"why é"})wire"},
                {"query_runs request", 4, 0, 0,
                 R"wire({"columns":["HOTA","tags"],"dataset":"val","limit":20,"listing":true,"name":"sweep","offset":40,"preset":"cdkf","since":"2026-12-01T00:00:00Z","sort":"MOTA:desc","status":"complete","tags":["team","k=v"],"where":["MOTA > 0.5","frames >= 10"]})wire"},
                {"query_runs request (plain)", 4, 0, 0,
                 R"wire({"name":"a","preset":"b","status":"failed"})wire"},
                {"summary request", 5, 8, 0, ""},
                {"update_run request", 9, 11, 0,
                 R"wire({"credential":"c0ffee","note":"new note","remove_tags":["old","older"],"set_tags":{"k":"v2"}})wire"},
                {"update_run request (no note)", 9, 12, 0,
                 R"wire({"remove_tags":[],"set_tags":{}})wire"},
                {"delete_run request", 10, 13, 0, R"wire({"credential":"c0ffee"})wire"},
                {"status request", 6, 0, 0, ""},
                {"tracks request", 7, 3, 0, R"wire({"frame":17,"sequence":"0001"})wire"},
                {"inputs request", 11, 4, 0,
                 R"wire({"first":30,"max_frames":50,"sequence":"0002"})wire"},
                {"resume request", 8, 6, 0, R"wire({"credential":"c0ffee"})wire"},
                {"begin_run reply", 0, 42, 0, R"wire({"credential":"secret"})wire"},
                {"begin_run reply (no credential)", 0, 43, 0, ""},
                {"end_run reply", 0, 0, 1234, R"wire({"metrics":{"MOTA":0.5},"sequences":{}})wire"},
                {"abort reply", 0, 0, 0, ""},
                {"query_runs reply", 0,
                 0, 0, R"wire({"offset":2,"runs":[{"agents":[{"absolute":"/data/ego","folder":"ego","name":"ego"}],"client_version":"0.9.0","columns":{"HOTA":0.625,"tags":"owner=ana,sweep=3"},"created":"2026-12-21T00:00:00.000Z","dataset":"v2v4real/train","finished":"2026-12-21T00:01:00.125Z","frames":1234,"id":42,"iou":0.7,"metrics":{"HOTA":0.625,"IDS":3.0,"MOTA":0.8125},"name":"sweep \"3\"","note":"line one\nline two","preset":"cdkf","protocol":"ab3dmot","software_version":"0.9.1","source_commit":"33b4754+dirty","status":"complete","tags":{"owner":"ana","sweep":"3"}},{"agents":[],"client_version":"0.9.0","columns":{},"created":"2026-12-21T00:00:00.000Z","dataset":"v2v4real/train","finished":"2026-12-21T00:01:00.125Z","frames":1234,"id":43,"iou":0.7,"metrics":{},"name":"sweep \"3\"","note":"line one\nline two","preset":"cdkf","protocol":"ab3dmot","software_version":"0.9.1","source_commit":"33b4754+dirty","status":"failed","tags":{"owner":"ana","sweep":"3"}}],"total":7})wire"},
                {"query_runs reply (plain)", 0, 0, 0,
                 R"wire([{"agents":[{"absolute":"/data/ego","folder":"ego","name":"ego"}],"client_version":"0.9.0","created":"2026-12-21T00:00:00.000Z","dataset":"v2v4real/train","finished":"2026-12-21T00:01:00.125Z","frames":1234,"id":42,"iou":0.7,"name":"sweep \"3\"","note":"line one\nline two","preset":"cdkf","protocol":"ab3dmot","software_version":"0.9.1","source_commit":"33b4754+dirty","status":"complete","tags":{"owner":"ana","sweep":"3"}}])wire"},
                {"summary reply", 0, 0, 0,
                 R"wire({"config":{"preset":"cdkf","tracker":{"max_age":3}},"evaluation":{"metrics":{"MOTA":0.5}},"run":{"agents":[{"absolute":"/data/ego","folder":"ego","name":"ego"}],"client_version":"0.9.0","created":"2026-12-21T00:00:00.000Z","dataset":"v2v4real/train","finished":"2026-12-21T00:01:00.125Z","frames":1234,"id":42,"iou":0.7,"name":"sweep \"3\"","note":"line one\nline two","preset":"cdkf","protocol":"ab3dmot","software_version":"0.9.1","source_commit":"33b4754+dirty","status":"complete","tags":{"owner":"ana","sweep":"3"}}})wire"},
                {"summary reply (no evaluation)", 0, 0, 0,
                 R"wire({"config":null,"evaluation":null,"run":{"agents":[{"absolute":"/data/ego","folder":"ego","name":"ego"}],"client_version":"0.9.0","created":"2026-12-21T00:00:00.000Z","dataset":"v2v4real/train","finished":"","frames":1234,"id":42,"iou":0.7,"name":"sweep \"3\"","note":"line one\nline two","preset":"cdkf","protocol":"ab3dmot","software_version":"0.9.1","source_commit":"33b4754+dirty","status":"running","tags":{"owner":"ana","sweep":"3"}}})wire"},
                {"update_run reply", 0, 0, 0, R"wire({"agents":[{"absolute":"/data/ego","folder":"ego","name":"ego"}],"client_version":"0.9.0","created":"2026-12-21T00:00:00.000Z","dataset":"v2v4real/train","finished":"2026-12-21T00:01:00.125Z","frames":1234,"id":42,"iou":0.7,"name":"sweep \"3\"","note":"line one\nline two","preset":"cdkf","protocol":"ab3dmot","software_version":"0.9.1","source_commit":"33b4754+dirty","status":"complete","tags":{"owner":"ana","sweep":"3"}})wire"},
                {"delete_run reply", 0, 0, 0, ""},
                {"status reply", 0, 0, 0,
                 R"wire({"active_runs":[3,5],"stages":{"queue":{"buckets":[[152.2185107203483,1],[13777.246867516858,1]],"count":2,"max_ms":12.0,"mean_ms":6.075,"p50_ms":0.15221851072034828,"p90_ms":12.0,"p99_ms":12.0},"track":{"buckets":[],"count":0,"max_ms":0.0,"mean_ms":0.0,"p50_ms":0.0,"p90_ms":0.0,"p99_ms":0.0}},"version":"0.9.1","wire_version":1,"workers":4})wire"},
                {"tracks reply", 0, 0, 0,
                 R"wire([{"frame":17,"h":1.5,"id":5,"l":4.5,"score":0.875,"type":2,"w":1.75,"x":1.5,"y":-2.25,"yaw":0.25,"z":0.125},{"frame":17,"h":1.75,"id":6,"l":0.75,"score":0.5,"type":1,"w":0.5,"x":-10.0,"y":3.0,"yaw":-3.0,"z":1.0}])wire"},
                {"inputs reply", 0, 0, 0,
                 R"wire({"frames":[{"agents":[{"boxes":[[1.5,-2.25,0.125,4.5,1.75,1.5,0.25,0.9375,2,-1.5,10.0,20.0,110.5,220.25]],"pose":[0.0,0.0,0.0]},{"boxes":[[1.5,-2.25,0.125,4.5,1.75,1.5,0.25,0.9375,2,-1.5,10.0,20.0,110.5,220.25],[1.5,-2.25,0.125,4.5,1.75,1.5,0.25,0.9375,3,-1.5,10.0,20.0,110.5,220.25]],"pose":[12.5,-3.25,0.5]}],"frame":30,"ground_truth":[[7,"car",1,2,0.5,1.0,2.0,3.0,4.0,5.0,6.0,7.0,4.0,2.0,1.5,0.125,-1.0]],"timestamp":3.0625},{"agents":[],"frame":31,"ground_truth":null,"timestamp":3.1}],"next":32})wire"},
                {"resume reply", 0, 0, 1200,
                 R"wire({"frame":99,"frames":1200,"next_batch":7,"replayed":true,"sequence":"0003"})wire"},
                {"batch acknowledgement", 0, 0, 1300, R"wire({"batch":12,"duplicate":true})wire"},
};

TEST(WireGoldenTest, EveryMessageEncodesToTheBytesOfVersionOne) {
  const std::vector<Wire> got = EveryMessage();
  ASSERT_EQ(got.size(), std::size(kGolden));
  for (size_t i = 0; i < got.size(); ++i) {
    SCOPED_TRACE(kGolden[i].message);
    EXPECT_EQ(got[i].message, kGolden[i].message);
    EXPECT_EQ(got[i].kind, kGolden[i].kind);
    EXPECT_EQ(got[i].run_id, kGolden[i].run_id);
    EXPECT_EQ(got[i].frames, kGolden[i].frames);
    EXPECT_EQ(got[i].body, kGolden[i].body);
  }
}

}  // namespace
}  // namespace cdkf::protocol
