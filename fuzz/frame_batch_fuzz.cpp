// Fuzz target: the wire-to-core path of cdkf-server for frame batches. A transport::FrameBatch
// built from the input (NaN / inf / huge doubles, non-rigid poses, empty or over-limit vectors,
// any frame indices and names) goes through FramesFromWire (ValidateFrameBatch, ValidatePoses,
// scores) as DdsFrontend does; a batch that passes is submitted with TrackingService::SubmitBatch
// to two runs (presets "cdkf" and "ab3dmot") of a service over an in-memory RunStore, which are
// then ended (evaluated) or aborted.
// Properties: anything may be refused with a Status, nothing crashes, hangs or throws;
// a validated batch has plain sequence names and frame indices in [0, 999999]; FramesFromWire
// keeps every frame, agent, detection and ground-truth box; a batch the service acknowledges has
// its frames counted in the store.
//
// The service is made anew for every input, so each input replays alone. Its limits are small
// (ServiceLimits below) so that inputs of a few hundred bytes can exceed them. The inputs in
// fuzz/regressions/frame_batch/ follow the byte layout of BatchMaker: changing the order in which
// it reads makes them test something else (regenerate them as fuzz/README.md says).
#include <algorithm>
#include <climits>
#include <cstdio>
#include <tuple>
#include <utility>

#include "cdkf/server/dds_frontend.h"
#include "cdkf/server/tracking_service.h"
#include "cdkf/storage/sqlite_run_store.h"
#include "cdkf/transport/dds.h"
#include "fuzz_support.h"

namespace {

using cdkf::fuzz::ByteReader;
using namespace cdkf;

// Bounds of noisy batches: a little above the service limits below.
constexpr int kMaxFrames = 10;
constexpr int kMaxAgents = 6;
constexpr int kMaxDetections = 12;
constexpr int kMaxGroundTruth = 8;
constexpr int kMaxBatches = 4;

server::ServiceLimits FuzzLimits() {
  server::ServiceLimits l;
  l.max_agents_per_frame = 4;
  l.max_boxes_per_frame = 32;
  l.max_frames_per_batch = 8;
  l.max_runs_in_flight = 4;
  return l;
}

// Builds wire values from the input. A batch is "clean" (three in four: every value valid, so
// that batches get through validation into the tracker and the store) or "noisy" (each value
// may be bad: non-finite, out of range, over a limit, a bad name or pose).
class BatchMaker {
 public:
  explicit BatchMaker(ByteReader* in) : in_(*in) {}

  transport::FrameBatch Make() {
    static const char* const kAgents[] = {"ego", "1", "2"};
    static const char* const kTypes[] = {"Car", "car", "Pedestrian", "DontCare"};
    noisy_ = in_.Byte() % 4 == 0;
    start_ = {sequence_, next_frame_};
    transport::FrameBatch b;
    b.client_id = in_.String(8);
    b.request_id = in_.Bits<int64_t>();
    const int frames = static_cast<int>(Count(1, 6, kMaxFrames));
    for (int i = 0; i < frames && !in_.empty(); ++i) {
      transport::Frame f;
      if (in_.Byte() % 8 == 0) {  // the next sequence begins
        ++sequence_;
        next_frame_ = 0;
      }
      f.sequence = Bad() ? in_.String(12) : SequenceName(sequence_);
      f.frame = FrameIndex();
      f.timestamp = Bad() ? in_.Double(-1e3, 1e3) : f.frame * 0.1;
      const int agents = static_cast<int>(Count(1, 3, kMaxAgents));
      for (int a = 0; a < agents && !in_.empty(); ++a) {
        transport::AgentFrame af;
        af.agent = Name(kAgents, 3);
        af.ego_T_agent = Pose();
        const int dets = static_cast<int>(Count(0, 8, kMaxDetections));
        for (int d = 0; d < dets && !in_.empty(); ++d) {
          transport::Detection det;
          det.box = WireBox();
          det.score = Bad() ? in_.Double(-1, 2) : in_.Uniform(0, 1);
          det.type = static_cast<int32_t>(Bad() ? in_.IntInRange(-1, 4) : in_.IntInRange(1, 3));
          af.detections.push_back(det);
        }
        // A late agent (its boxes' age), sometimes out of range or not a number.
        if (a > 0 && !in_.empty() && in_.Byte() % 3 == 0) {
          af.age = Bad() ? in_.Double(-20, 20) : in_.Uniform(0, 0.5);
        }
        f.agents.push_back(std::move(af));
      }
      f.has_ground_truth = in_.Bool();
      const int gts =
          f.has_ground_truth || Bad() ? static_cast<int>(Count(0, 6, kMaxGroundTruth)) : 0;
      for (int g = 0; g < gts && !in_.empty(); ++g) {
        transport::GtBox gt;
        gt.box = WireBox();
        gt.id = static_cast<int32_t>(in_.IntInRange(-2, 12));
        gt.type = Name(kTypes, 4);
        f.ground_truth.push_back(std::move(gt));
      }
      b.frames.push_back(std::move(f));
    }
    return b;
  }

  // The last batch was refused: the next one continues where it began.
  void Rewind() { std::tie(sequence_, next_frame_) = start_; }

 private:
  static std::string SequenceName(int index) {
    char buf[16];
    std::snprintf(buf, sizeof(buf), "%04d", index);
    return buf;
  }

  // In a noisy batch, one value in four is bad.
  bool Bad() { return noisy_ && in_.Byte() % 4 == 0; }

  // A count in [lo, clean_hi], or up to noisy_hi (over the service limits) in a noisy batch.
  int64_t Count(int64_t lo, int64_t clean_hi, int64_t noisy_hi) {
    return in_.IntInRange(Bad() ? 0 : lo, noisy_ ? noisy_hi : clean_hi);
  }

  std::string Name(const char* const* names, int count) {
    if (Bad()) return in_.String(12);
    return names[in_.Byte() % count];
  }

  int32_t FrameIndex() {
    if (Bad()) {
      switch (in_.Byte() % 4) {
        case 0:
          return 0;
        case 1:
          return static_cast<int32_t>(in_.Bits<uint32_t>());
        case 2:
          return INT32_MAX - static_cast<int32_t>(in_.IntInRange(0, 2));
        default:
          return 999999 + static_cast<int32_t>(in_.IntInRange(0, 1));
      }
    }
    return next_frame_++;  // consecutive within a sequence, across batches
  }

  Box3D WireBox() {
    Box3D b;
    if (Bad()) {
      b.x = in_.Double(-100, 100);
      b.y = in_.Double(-5, 5);
      b.z = in_.Double(-100, 100);
      b.l = in_.Double(-1, 10);
      b.w = in_.Double(-1, 10);
      b.h = in_.Double(-1, 10);
      b.yaw = in_.Double(-10, 10);
    } else {  // a plausible car near the ego, so that tracks form
      b.x = in_.Uniform(-40, 40);
      b.y = in_.Uniform(-2, 2);
      b.z = in_.Uniform(-40, 40);
      b.l = in_.Uniform(0.5, 6);
      b.w = in_.Uniform(0.5, 3);
      b.h = in_.Uniform(0.5, 3);
      b.yaw = in_.Uniform(-4, 4);
    }
    return b;
  }

  std::array<double, 16> Pose() {
    std::array<double, 16> m{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    if (Bad()) {  // some entries anything
      const int n = static_cast<int>(in_.IntInRange(1, 16));
      for (int k = 0; k < n; ++k) m[in_.Byte() % 16] = in_.Double(-2, 2);
    } else if (in_.Bool()) {  // rigid about the vertical axis, else identity
      const double yaw = in_.Uniform(-4, 4);
      m[0] = std::cos(yaw);
      m[1] = -std::sin(yaw);
      m[4] = std::sin(yaw);
      m[5] = std::cos(yaw);
      m[3] = in_.Uniform(-50, 50);
      m[7] = in_.Uniform(-50, 50);
      m[11] = in_.Uniform(-2, 2);
    }
    return m;
  }

  ByteReader& in_;
  bool noisy_ = false;
  int sequence_ = 0;
  int next_frame_ = 0;
  std::pair<int, int> start_;  // sequence_ and next_frame_ when the last batch began
};

void CheckConversion(const transport::FrameBatch& b, const std::vector<server::FrameInput>& in) {
  CDKF_FUZZ_CHECK(in.size() == b.frames.size(), "FramesFromWire dropped frames");
  for (size_t i = 0; i < in.size(); ++i) {
    const transport::Frame& f = b.frames[i];
    // Sequence names become file names (cdkf export) and JSON keys (the evaluation).
    const bool plain = !f.sequence.empty() && f.sequence != "." && f.sequence != ".." &&
                       std::all_of(f.sequence.begin(), f.sequence.end(), [](char c) {
                         return c > 0x20 && c < 0x7f && c != '/' && c != '\\';
                       });
    CDKF_FUZZ_CHECK(plain, "a validated batch has sequence name '" + f.sequence + "'");
    CDKF_FUZZ_CHECK(f.frame >= 0 && f.frame <= 999999,
                    "validated frame " + std::to_string(f.frame));
    CDKF_FUZZ_CHECK(in[i].sequence == f.sequence && in[i].frame == f.frame &&
                        in[i].has_ground_truth == f.has_ground_truth &&
                        in[i].agents.size() == f.agents.size() &&
                        in[i].ground_truth.size() == f.ground_truth.size(),
                    "FramesFromWire changed frame " + std::to_string(i));
    for (size_t a = 0; a < f.agents.size(); ++a) {
      CDKF_FUZZ_CHECK(in[i].agents[a].detections.size() == f.agents[a].detections.size(),
                      "FramesFromWire dropped detections");
      const tracker::PlanarTransform& t = in[i].agents[a].ego_T_agent;
      CDKF_FUZZ_CHECK(std::isfinite(t.tx) && std::isfinite(t.tz) && std::isfinite(t.yaw),
                      "a validated pose converts to a non-finite transform");
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  ByteReader in(data, size);
  Result<storage::SqliteRunStore> store = storage::SqliteRunStore::Open(":memory:");
  CDKF_FUZZ_CHECK(store.ok(), store.status().message());
  server::TrackingService service(std::make_unique<storage::SqliteRunStore>(std::move(*store)),
                                  "fuzz", FuzzLimits());

  int64_t runs[2] = {0, 0};
  int64_t next_batch[2] = {0, 0};
  const char* presets[2] = {"cdkf", "ab3dmot"};
  for (int r = 0; r < 2; ++r) {
    server::RunSpec spec;
    spec.name = std::string("fuzz-") + presets[r];
    spec.preset = presets[r];
    spec.protocol = in.Bool() ? "ab3dmot" : "3d";
    spec.iou = in.Byte() % 4 ? 0.25 : in.Double(0, 1);
    Result<int64_t> id = service.BeginRun(spec);
    if (!id.ok()) {
      CDKF_FUZZ_CHECK(!(spec.iou > 0 && spec.iou <= 1), "begin run: " + id.status().message());
      continue;
    }
    runs[r] = *id;
  }

  BatchMaker maker(&in);
  const int batches = static_cast<int>(in.IntInRange(1, kMaxBatches));
  for (int k = 0; k < batches && !in.empty(); ++k) {
    transport::FrameBatch b = maker.Make();
    const int mode = in.Byte() % 8;  // the batch number: mostly the next, else a resend or any
    Result<server::ValidFrames> frames = server::FramesFromWire(b);
    if (!frames.ok()) {
      CDKF_FUZZ_CHECK(frames.status().code() == Status::Code::kInvalidArgument,
                      frames.status().message());
      maker.Rewind();
      continue;
    }
    CheckConversion(b, frames->frames());
    for (int r = 0; r < 2; ++r) {
      if (runs[r] == 0) continue;
      const int64_t number = mode == 0   ? next_batch[r] - 1
                             : mode == 1 ? static_cast<int64_t>(in.Bits<int16_t>())
                                         : next_batch[r];
      Result<server::BatchAck> ack = service.SubmitBatch(runs[r], number, *frames);
      if (!ack.ok()) continue;
      CDKF_FUZZ_CHECK(ack->run == runs[r] && ack->batch == number, "ack of another batch");
      if (!ack->duplicate && number == next_batch[r]) ++next_batch[r];
      Result<storage::RunRow> row = service.GetRun(runs[r]);
      CDKF_FUZZ_CHECK(row.ok(), row.status().message());
      CDKF_FUZZ_CHECK(row->frames == ack->frames_committed,
                      "ack says " + std::to_string(ack->frames_committed) + " frames, store " +
                          std::to_string(row->frames));
    }
  }

  for (int r = 0; r < 2; ++r) {
    if (runs[r] == 0) continue;
    if (in.Byte() % 4 != 0) {
      (void)service.EndRun(runs[r]);
    } else {
      (void)service.AbortRun(runs[r], "fuzz");
    }
  }
  return 0;
}
