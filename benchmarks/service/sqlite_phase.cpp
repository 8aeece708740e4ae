#include <cstdio>
#include <map>
#include <utility>

#include "cdkf/server/server_host.h"
#include "cdkf/storage/input_codec.h"
#include "cdkf/support/proc.h"
#include "phases.h"

namespace cdkf::bench {
namespace {

namespace fs = std::filesystem;
using support::ThreadCpuSeconds;
using transport::FrameBatch;

struct SqliteResult {
  OfflineResult commit;  // RunStore::CommitBatch per batch
  Stats get_run;         // RunStore::GetRun after each commit (what a status query costs)
  std::vector<double> get_run_ms;
  int slow_commits = 0;  // commits over 5 ms (WAL checkpoints: their fdatasync)
  int64_t track_rows = 0;
  double db_mb = 0;
};

SqliteResult SqliteAlone(const Payload& payload,
                         const std::vector<std::vector<storage::FrameRow>>& rows,
                         const std::string& db_path, int runs) {
  SqliteResult res;
  // The store as cdkf-server opens it (server_host.h).
  auto opened = server::OpenServerStore(db_path);
  if (!opened.ok()) Die(opened.status().ToString());
  storage::RunStore& store = opened->store;
  std::vector<double> commit, get_run;
  for (int r = 0; r < runs; ++r) {
    storage::RunInfo info;
    info.name = "sqlite-" + std::to_string(r);
    info.preset = "bench";
    info.config_json = "{}";
    auto run = store.BeginRun(info);
    if (!run.ok()) Die(run.status().ToString());
    for (size_t b = 0; b < rows.size(); ++b) {
      const double c = ThreadCpuSeconds();
      auto t = Clock::now();
      auto done = store.CommitBatch(*run, static_cast<int64_t>(b), rows[b], &payload.encoded[b]);
      const double ms = Ms(Clock::now() - t);
      res.commit.cpu_s += ThreadCpuSeconds() - c;
      if (!done.ok()) Die(done.status().ToString());
      commit.push_back(ms);
      res.slow_commits += ms > 5 ? 1 : 0;
      res.commit.seconds += ms / 1000;
      t = Clock::now();
      auto g = store.GetRun(*run);
      if (!g.ok()) Die(g.status().ToString());
      get_run.push_back(Ms(Clock::now() - t));
      for (const auto& f : rows[b]) res.track_rows += static_cast<int64_t>(f.track_rows.size());
    }
    res.commit.frames += payload.frames;
    if (Status s = store.FinishRun(*run, storage::RunStatus::kComplete, "{}"); !s.ok()) {
      Die(s.ToString());
    }
  }
  res.commit.fps = static_cast<double>(res.commit.frames) / res.commit.seconds;
  res.commit.per_unit = Summarize(commit);
  res.commit.units = commit;
  res.get_run = Summarize(get_run);
  res.get_run_ms = get_run;
  std::error_code ec;
  res.db_mb = static_cast<double>(fs::file_size(db_path, ec)) / (1024.0 * 1024.0);
  return res;
}

}  // namespace

void MeasureSqlite(Bench& b, Cycle* cycle) {
  SqliteResult sq = SqliteAlone(b.payload, b.rows, (b.tmp / "sqlite.sqlite").string(), b.o.repeat);
  cycle->commit = std::move(sq.commit);
  cycle->sqlite_slow = sq.slow_commits;
  cycle->get_run_ms = std::move(sq.get_run_ms);
}

std::vector<std::vector<storage::FrameRow>> ReadBackRows(const std::string& db_path, int64_t run,
                                                         const Payload& payload) {
  std::vector<std::vector<storage::FrameRow>> rows;
  // Every run is complete, so reopening marks nothing interrupted.
  auto store = storage::SqliteRunStore::Open(db_path);
  if (!store.ok()) Die(store.status().ToString());
  std::map<std::pair<std::string, int>, storage::FrameRow> by_frame;
  for (const auto& e : payload.seqmap) {
    auto frames = store->GetFrames(run, e.name);
    auto tracks = store->GetTracks(run, e.name);
    if (!frames.ok() || !tracks.ok()) Die("read back run " + std::to_string(run));
    for (auto& f : *frames) by_frame[{f.sequence, f.frame}] = f;
    for (auto& t : *tracks) by_frame[{t.sequence, t.frame}].track_rows.push_back(t);
  }
  for (const FrameBatch& b : payload.batches) {
    rows.emplace_back();
    for (const transport::Frame& f : b.frames) {
      rows.back().push_back(by_frame.at({f.sequence, f.frame}));
    }
  }
  return rows;
}

// EncodeInput of every batch of a pass, `passes` times: [ms] per batch.
Stats EncodeCost(const Payload& payload, int passes) {
  std::vector<double> v;
  size_t sink = 0;
  for (int p = 0; p < passes; ++p)
    for (const auto& in : payload.inputs) {
      const auto t = Clock::now();
      sink += storage::EncodeInput(in.frames()).manifest.size();
      v.push_back(Ms(Clock::now() - t));
    }
  if (sink == 1) std::printf(" ");
  return Summarize(v);
}

}  // namespace cdkf::bench
