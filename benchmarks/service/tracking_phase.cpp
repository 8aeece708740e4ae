#include <cstdio>
#include <memory>

#include "cdkf/support/proc.h"
#include "phases.h"

namespace cdkf::bench {
namespace {

using support::ThreadCpuSeconds;

// Tracking alone: TrackSequence on every sequence, `passes` times.
OfflineResult TrackingAlone(const Payload& payload, const tracker::CdkfParams& params, int passes) {
  OfflineResult r;
  std::vector<double> per_frame;
  size_t sink = 0;
  for (int pass = 0; pass < passes; ++pass) {
    int next_id = 1;
    for (const auto& seq : payload.agents) {
      const double c = ThreadCpuSeconds();
      const auto t = Clock::now();
      const auto tracks = tracker::TrackSequence(params, seq, &next_id);
      const double ms = Ms(Clock::now() - t);
      r.cpu_s += ThreadCpuSeconds() - c;
      r.seconds += ms / 1000;
      for (size_t f = 0; f < tracks.size(); ++f) per_frame.push_back(ms / tracks.size());
      r.frames += static_cast<int64_t>(tracks.size());
      sink += tracks.empty() ? 0 : tracks.back().size();
    }
  }
  if (sink == 0xdeadbeef) std::printf(" ");
  r.fps = static_cast<double>(r.frames) / r.seconds;
  r.per_unit = Summarize(per_frame);
  r.units = std::move(per_frame);
  return r;
}

// Tracking alone, batch by batch as the server tracks them (PerClassPipeline::Step on the frames of
// each batch, a new pipeline per sequence): the latency floor of a batch on this machine.
OfflineResult TrackingPerBatch(const Payload& payload, const tracker::CdkfParams& params,
                               int passes) {
  OfflineResult r;
  std::vector<double> per_batch;
  size_t sink = 0;
  for (int pass = 0; pass < passes; ++pass) {
    std::unique_ptr<tracker::PerClassPipeline> pipeline;
    std::string sequence;
    int next_id = 1;
    for (const auto& batch : payload.inputs) {
      const double c = ThreadCpuSeconds();
      const auto t = Clock::now();
      for (const server::FrameInput& f : batch.frames()) {
        if (!pipeline || f.sequence != sequence) {
          if (pipeline) next_id = pipeline->next_id();
          pipeline = std::make_unique<tracker::PerClassPipeline>(params, next_id);
          sequence = f.sequence;
        }
        sink += pipeline->Step(f.agents).size();
      }
      const double ms = Ms(Clock::now() - t);
      r.cpu_s += ThreadCpuSeconds() - c;
      r.seconds += ms / 1000;
      per_batch.push_back(ms);
      r.frames += static_cast<int64_t>(batch.size());
    }
  }
  if (sink == 0xdeadbeef) std::printf(" ");
  r.fps = static_cast<double>(r.frames) / r.seconds;
  r.per_unit = Summarize(per_batch);
  r.units = std::move(per_batch);
  return r;
}

}  // namespace

void WarmUpTracking(Bench& b) { (void)TrackingAlone(b.payload, b.params, 1); }

void MeasureTracking(Bench& b, Cycle* cycle) {
  cycle->tracking = TrackingAlone(b.payload, b.params, b.o.repeat);
  cycle->track_batch = TrackingPerBatch(b.payload, b.params, std::max(1, b.o.repeat / 2));
}

}  // namespace cdkf::bench
