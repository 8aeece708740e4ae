#include <utility>

#include "cdkf/support/in_process_server.h"
#include "cdkf/support/proc.h"
#include "phases.h"

namespace cdkf::bench {
namespace {

using support::ThreadCpuSeconds;

struct InProcessResult {
  OfflineResult submit;                              // TrackingService::SubmitBatch per batch
  OfflineResult end;                                 // EndRun (the evaluation) per run
  Stats begin;                                       // BeginRun
  std::vector<std::vector<storage::FrameRow>> rows;  // per batch of one pass: what was committed
};

// TrackingService on a temp database: `runs` runs of the payload, then the rows of the first run
// read back from the database (the exact rows a commit contains).
InProcessResult InProcess(const Payload& payload, const std::string& db_path,
                          const std::string& preset, int runs) {
  InProcessResult res;
  std::vector<double> per_batch, begin, end;
  int64_t first_run = 0;
  {
    support::InProcessServerOptions options;
    options.db_path = db_path;
    options.version = "bench";
    auto server = support::InProcessServer::Start(options);
    if (!server.ok()) Die(server.status().ToString());
    server::TrackingService& service = (*server)->service();
    for (int r = 0; r < runs; ++r) {
      server::RunSpec spec;
      spec.name = "inprocess-" + std::to_string(r);
      spec.preset = preset;
      spec.dataset = payload.dir;
      auto t = Clock::now();
      auto run = service.BeginRun(spec);
      if (!run.ok()) Die(run.status().ToString());
      begin.push_back(Ms(Clock::now() - t));
      if (r == 0) first_run = *run;
      for (size_t b = 0; b < payload.inputs.size(); ++b) {
        const double c = ThreadCpuSeconds();
        t = Clock::now();
        auto ack = service.SubmitBatch(*run, static_cast<int64_t>(b), payload.inputs[b]);
        const double ms = Ms(Clock::now() - t);
        res.submit.cpu_s += ThreadCpuSeconds() - c;
        if (!ack.ok()) Die(ack.status().ToString());
        per_batch.push_back(ms);
        res.submit.seconds += ms / 1000;
      }
      res.submit.frames += payload.frames;
      const double c = ThreadCpuSeconds();
      t = Clock::now();
      auto e = service.EndRun(*run);
      const double ms = Ms(Clock::now() - t);
      res.end.cpu_s += ThreadCpuSeconds() - c;
      if (!e.ok()) Die(e.status().ToString());
      end.push_back(ms);
      res.end.seconds += ms / 1000;
      res.end.frames += payload.frames;
    }
  }
  res.submit.fps = static_cast<double>(res.submit.frames) / res.submit.seconds;
  res.submit.per_unit = Summarize(per_batch);
  res.submit.units = per_batch;
  res.end.fps = static_cast<double>(res.end.frames) / res.end.seconds;
  res.end.per_unit = Summarize(end);
  res.end.units = end;
  res.begin = Summarize(begin);
  res.rows = ReadBackRows(db_path, first_run, payload);
  return res;
}

}  // namespace

void WarmUpInProcess(Bench& b) {
  InProcessResult first =
      InProcess(b.payload, (b.tmp / "inprocess.sqlite").string(), b.o.preset, 1);
  b.rows = std::move(first.rows);
}

void MeasureInProcess(Bench& b, Cycle* cycle) {
  InProcessResult in =
      InProcess(b.payload, (b.tmp / "inprocess.sqlite").string(), b.o.preset, b.o.repeat);
  cycle->submit = std::move(in.submit);
  cycle->end_run = std::move(in.end);
}

}  // namespace cdkf::bench
