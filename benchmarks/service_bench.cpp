// cdkf_service_bench: cdkf-server end to end on loopback, and the limits it is built from, all
// measured in one run on one payload (the batches `cdkf submit` sends for a data set):
//
//   tracking    tracker::TrackSequence alone on the same frames and preset: no I/O, one thread;
//               also batch by batch (CdkfPipeline::Step on each batch's frames) for a latency floor
//   sqlite      RunStore::CommitBatch of the same rows (frames + tracks, read back from an
//               in-process run) and the same input blob (frame_codec EncodeFrames): the database
//   dds         the same FrameBatches through cdkf's client Session (client/rpc.h) to an echo
//               peer process (this program with --echo) that acks each batch at once: the
//               transport with the same client code, QoS and sizes
//   in-process  TrackingService::SubmitBatch / EndRun on a temp database: the server's own work
//               (validation, tracking, per-frame metrics, encoding, commit; the evaluation)
//   service     the real cdkf-server with 1 and N clients (threads, one Session each)
//
// dds and service run with a window of 1 (one batch in flight: the round trip) and with
// --window W (as `cdkf submit`: throughput). Frames per second are frames acknowledged over the
// wall time from the first batch sent to the last ack, the BeginRun / EndRun requests between
// runs included; "stream" figures count only the time a batch stream is open. The latency of a
// batch is send -> ack: Session::Stream sends batch j as soon as the (j - W + 1)-th ack has been
// handled, so its send time is that ack's callback time (the first W: the start of the stream);
// exact within the microseconds the callbacks of one Take take. Each session first streams a
// one-batch run, untimed, so that DDS discovery of the batch topic is not measured.
//
// The machine is shared, so every measurement runs in --cycles cycles, one after the other
// within a cycle; a ratio is computed per cycle (same load) and the median is reported. CPU time
// (of this thread, of the server or echo process, of the clients) is reported too: it moves far
// less with the load than wall time. The server's resident memory is read after each cycle.
// Speed is reported here, never asserted.
//
//   build-svc/bin/cdkf_service_bench [--data DIR] [--repeat R] [--cycles C] [--json FILE]
//   build-svc/bin/cdkf_service_bench --help
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <barrier>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/server/dds_frontend.h"
#include "cdkf/server/frame_codec.h"
#include "cdkf/server/latency_histogram.h"
#include "cdkf/server/tracking_service.h"
#include "cdkf/storage/checkpointer.h"
#include "cdkf/storage/run_store.h"
#include "cdkf/tracker/cdkf_pipeline.h"
#include "cdkf/transport/dds.h"
#include "rpc.h"

namespace cdkf::bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;
using transport::FrameBatch;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }
double Secs(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

struct Options {
  std::string data = CDKF_SAMPLE_DIR;
  std::string preset = "cdkf";
  int batch = 8;         // [frames] per batch, as cdkf submit --batch
  int window = 4;        // [batches] in flight, as cdkf submit --window
  int repeat = 5;        // runs of the data set per client, configuration and cycle
  int cycles = 3;        // cycles of every measurement (server RSS read after each)
  int clients = 8;       // concurrent clients of the multi-client configurations
  int workers = 2;       // cdkf-server --workers
  uint32_t domain = 42;  // DDS domain of the benchmark (kept apart from tests on domain 0)
  std::string server = std::string(CDKF_BIN_DIR) + "/cdkf-server";
  std::string json_path;
  std::string dds_config;
  bool echo = false;  // internal: run as the echo peer
  std::string partition;
  bool keep = false;
  bool dds_only = false;  // only the DDS echo configurations (transport experiments)
};

// ---- Statistics -------------------------------------------------------------------------------

struct Stats {
  size_t n = 0;
  double mean = 0, p50 = 0, p90 = 0, p99 = 0, max = 0;  // [ms]
};

Stats Summarize(std::vector<double> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto rank = [&](double p) {  // nearest rank
    const size_t k = static_cast<size_t>(std::ceil(p * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
  };
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  s.p50 = rank(0.50);
  s.p90 = rank(0.90);
  s.p99 = rank(0.99);
  s.max = v.back();
  return s;
}

json ToJson(const Stats& s) {
  return {{"n", s.n},        {"mean_ms", s.mean}, {"p50_ms", s.p50},
          {"p90_ms", s.p90}, {"p99_ms", s.p99},   {"max_ms", s.max}};
}

// ---- The payload ------------------------------------------------------------------------------

struct Payload {
  std::string dir;
  std::vector<std::string> agent_names;  // ego first
  std::vector<dataset::SeqmapEntry> seqmap;
  std::vector<tracker::AgentFrames> agents;  // per sequence [agent][frame]: tracking alone
  std::vector<FrameBatch> batches;           // one pass, numbered 0.. (run_id set per run)
  std::vector<std::vector<server::FrameInput>> inputs;  // per batch, as the server converts it
  std::vector<std::string> encoded;  // per batch: EncodeFrames, as the server stores
  int64_t frames = 0;
  int64_t detections = 0;
  int64_t gt_boxes = 0;
};

[[noreturn]] void Die(const std::string& what) {
  std::cerr << "cdkf_service_bench: " << what << "\n";
  std::exit(1);
}

// The frames `cdkf submit --det ego=DIR/detection/ego --det 1=... --labels DIR/label` builds
// (client/service_commands.cpp RunSubmit), cut into batches of `batch_frames`.
Payload LoadPayload(const std::string& dir, int batch_frames) {
  Payload p;
  p.dir = dir;
  const fs::path det = fs::path(dir) / "detection";
  if (!fs::is_directory(det / "ego")) Die(dir + ": no detection/ego folder");
  p.agent_names.push_back("ego");
  std::vector<std::string> others;
  for (const auto& e : fs::directory_iterator(det))
    if (e.is_directory() && e.path().filename() != "ego") others.push_back(e.path().filename());
  std::sort(others.begin(), others.end());
  p.agent_names.insert(p.agent_names.end(), others.begin(), others.end());
  std::vector<std::string> dirs;
  for (const auto& n : p.agent_names) dirs.push_back((det / n).string());
  auto seqmap = dataset::ReadSeqmap((fs::path(dir) / "seqmap.txt").string());
  if (!seqmap.ok()) Die(seqmap.status().ToString());
  p.seqmap = *seqmap;
  const bool labels = fs::is_directory(fs::path(dir) / "label");
  std::vector<transport::Frame> all;
  for (const auto& e : p.seqmap) {
    auto frames = dataset::ReadAgentFrames(dirs, e);
    if (!frames.ok()) Die(frames.status().ToString());
    p.agents.push_back(*frames);
    std::vector<std::vector<eval::TrackingObject>> gt(e.num_frames());
    if (labels) {
      auto rows = dataset::ReadTrackingFile((fs::path(dir) / "label" / (e.name + ".txt")).string(),
                                            dataset::TrackingFileKind::kLabels);
      if (!rows.ok()) Die(rows.status().ToString());
      for (const auto& o : *rows)
        if (o.frame >= e.first && o.frame <= e.last) gt[o.frame - e.first].push_back(o);
    }
    for (int f = 0; f < e.num_frames(); ++f) {
      transport::Frame fr;
      fr.sequence = e.name;
      fr.frame = e.first + f;
      fr.timestamp = 0.1 * fr.frame;
      for (size_t a = 0; a < dirs.size(); ++a) {
        transport::AgentFrame af;
        af.agent = p.agent_names[a];
        af.ego_T_agent = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
        for (const auto& d : (*frames)[a][f]) af.detections.push_back({d.box, d.score, d.type});
        p.detections += static_cast<int64_t>(af.detections.size());
        fr.agents.push_back(std::move(af));
      }
      fr.has_ground_truth = labels;
      for (const auto& o : gt[f])
        if (o.type != "dontcare") fr.ground_truth.push_back({o.box, o.track_id, o.type});
      p.gt_boxes += static_cast<int64_t>(fr.ground_truth.size());
      all.push_back(std::move(fr));
    }
  }
  p.frames = static_cast<int64_t>(all.size());
  for (auto& f : all) {
    if (p.batches.empty() || static_cast<int>(p.batches.back().frames.size()) >= batch_frames) {
      p.batches.emplace_back();
      p.batches.back().batch = static_cast<int64_t>(p.batches.size()) - 1;
    }
    p.batches.back().frames.push_back(std::move(f));
  }
  for (const FrameBatch& b : p.batches) {
    p.inputs.push_back(server::ToFrameInputs(b));
    p.encoded.push_back(server::EncodeFrames(p.inputs.back()));
  }
  return p;
}

// ---- Child processes and /proc ----------------------------------------------------------------

// A field of /proc/PID/status in kB (VmRSS, VmHWM); -1 when unreadable.
long ProcStatusKb(pid_t pid, const std::string& field) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(field + ":", 0) == 0) return std::stol(line.substr(field.size() + 1));
  return -1;
}

// User + system CPU time of a process [s] (/proc/PID/stat utime + stime); -1 when unreadable.
double ProcCpuSeconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t paren = stat.rfind(')');
  if (paren == std::string::npos) return -1;
  std::istringstream fields(stat.substr(paren + 2));
  std::string f;
  long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && (fields >> f); ++i) {  // field 3 is the state
    if (i == 14) utime = std::stoll(f);
    if (i == 15) stime = std::stoll(f);
  }
  return static_cast<double>(utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

// CPU time of this process, all threads [s].
double SelfCpuSeconds() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// CPU time of the calling thread [s].
double ThreadCpuSeconds() {
  timespec t{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class Child {
 public:
  Child(const std::string& program, const std::vector<std::string>& args, const std::string& log)
      : log_(log) {
    pid_ = ::fork();
    if (pid_ == 0) {
      const int f = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (f >= 0) {
        ::dup2(f, 1);
        ::dup2(f, 2);
      }
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(program.c_str()));
      for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv(program.c_str(), argv.data());
      ::_exit(127);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() { Stop(); }

  pid_t pid() const { return pid_; }

  bool WaitForLog(const std::string& text, std::chrono::milliseconds timeout) {
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
      if (ReadFile(log_).find(text) != std::string::npos) return true;
      int st = 0;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        pid_ = 0;
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  }

  // SIGTERM, up to 20 s for a clean exit, then SIGKILL. Returns the exit code (128 + signal).
  int Stop() {
    if (pid_ <= 0) return 0;
    ::kill(pid_, SIGTERM);
    int st = 0;
    const auto end = Clock::now() + std::chrono::seconds(20);
    while (::waitpid(pid_, &st, WNOHANG) != pid_) {
      if (Clock::now() > end) {
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, &st, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    pid_ = 0;
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  }

 private:
  pid_t pid_ = 0;
  std::string log_;
};

// Samples a process's VmRSS every 10 ms on its own thread.
class RssSampler {
 public:
  explicit RssSampler(pid_t pid) : pid_(pid), thread_([this] { Loop(); }) {}
  ~RssSampler() {
    stop_ = true;
    thread_.join();
  }
  long max_kb() const { return max_kb_; }

 private:
  void Loop() {
    while (!stop_) {
      const long kb = ProcStatusKb(pid_, "VmRSS");
      max_kb_ = std::max(max_kb_.load(), kb);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  pid_t pid_;
  std::atomic<bool> stop_{false};
  std::atomic<long> max_kb_{0};
  std::thread thread_;
};

// ---- The echo peer (--echo) ---------------------------------------------------------------

// How long the echo's reads wait before they look at the stop flag again (as cdkf-server's).
constexpr std::chrono::milliseconds kEchoPoll{200};

// Answers every Request with an OK Reply (BeginRun with a new run id) and every FrameBatch with
// the ack the server would send, straight from the reading thread. Stops on SIGTERM.
int RunEcho(const Options& o) {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  transport::DdsConfig dds{o.dds_config, o.domain, o.partition};
  auto participant = transport::Participant::Create(dds);
  if (!participant.ok()) Die(participant.status().ToString());
  auto wakeup = transport::Wakeup::Create(*participant);
  if (!wakeup.ok()) Die(wakeup.status().ToString());
  auto requests = transport::Reader<transport::Request>::Create(*participant, &*wakeup);
  auto batches = transport::Reader<FrameBatch>::Create(*participant, &*wakeup);
  auto replies = transport::Writer<transport::Reply>::Create(*participant);
  if (!requests.ok() || !batches.ok() || !replies.ok()) Die("echo: cannot create DDS entities");
  std::mutex write_mu;
  std::atomic<bool> stop{false};
  std::thread signal_thread([&] {
    int sig = 0;
    sigwait(&signals, &sig);
    stop = true;
    (void)wakeup->Trigger();
  });
  std::thread request_thread([&] {
    int64_t next_run = 1;
    while (!stop) {
      auto got = requests->Take(16, kEchoPoll);
      if (!got.ok()) continue;
      for (const transport::Request& q : got->samples) {
        transport::Reply r;
        r.client_id = q.client_id;
        r.request_id = q.request_id;
        r.run_id = q.kind == static_cast<int32_t>(transport::RequestKind::kBeginRun) ? next_run++
                                                                                     : q.run_id;
        r.body = "{}";
        std::lock_guard<std::mutex> l(write_mu);
        (void)replies->Write(r);
      }
    }
  });
  std::fprintf(stderr, "echo ready\n");
  std::map<int64_t, int64_t> frames;  // per run
  while (!stop) {
    auto got = batches->Take(4, kEchoPoll);
    if (!got.ok()) continue;
    for (const FrameBatch& b : got->samples) {
      transport::Reply r;
      r.client_id = b.client_id;
      r.request_id = b.request_id;
      r.run_id = b.run_id;
      r.last_frame_committed = frames[b.run_id] += static_cast<int64_t>(b.frames.size());
      r.body = json{{"batch", b.batch}, {"duplicate", false}}.dump();
      std::lock_guard<std::mutex> l(write_mu);
      (void)replies->Write(r);
    }
  }
  request_thread.join();
  signal_thread.join();
  return 0;
}

// ---- Clients: runs streamed through client::Session ---------------------------------------

struct ClientResult {
  std::vector<double> batch_ms;  // send -> ack of every batch
  std::vector<double> begin_ms, end_ms;
  std::vector<std::pair<Clock::time_point, Clock::time_point>> streams;  // first send, last ack
  int64_t frames = 0, batches = 0;
  Clock::time_point first_send{}, last_ack{};
  std::string error;
};

// Submits `runs` runs of the payload as `cdkf submit` does: BeginRun, Stream with `window`,
// EndRun. The session is connected (and one request answered) before `start` is passed.
ClientResult SubmitRuns(const transport::DdsConfig& dds, const Payload& payload, int runs,
                        int window, const std::string& preset, const std::string& name,
                        std::barrier<>* start) {
  ClientResult res;
  const bool debug = std::getenv("CDKF_BENCH_DEBUG") != nullptr;  // print batches over 50 ms
  auto fail = [&](const std::string& e) {
    res.error = e;
    if (start) start->arrive_and_drop();
    return res;
  };
  auto session = client::Session::Create(dds, std::chrono::milliseconds(10000), 2);
  if (!session.ok()) return fail(session.status().ToString());
  client::RpcError error;
  transport::Reply reply;
  transport::Request status;
  status.kind = static_cast<int32_t>(transport::RequestKind::kStatus);
  if (!(*session)->Call(status, &reply, &error)) return fail(error.message);
  {
    // A one-batch run first: Session waits for the request and reply topics to match, not for
    // the batch topic, so the first batch of a fresh session can wait 100-200 ms for DDS
    // discovery and a retransmission (see benchmarks/SERVICE.md). That is not measured here.
    transport::Request begin;
    begin.kind = static_cast<int32_t>(transport::RequestKind::kBeginRun);
    begin.body = json{
        {"name", name + "-warmup"},
        {"preset", preset},
        {"dataset", payload.dir},
        {"protocol",
         "3d"}}.dump();
    if (!(*session)->Call(begin, &reply, &error)) return fail("warm-up: " + error.message);
    std::vector<FrameBatch> one = {payload.batches.front()};
    one[0].run_id = reply.run_id;
    if (!(*session)->Stream(
            std::move(one), 1, [](const transport::Reply&, size_t) {}, &error)) {
      return fail("warm-up: " + error.message);
    }
    transport::Request end;
    end.kind = static_cast<int32_t>(transport::RequestKind::kEndRun);
    end.run_id = reply.run_id;
    if (!(*session)->Call(end, &reply, &error)) return fail("warm-up: " + error.message);
  }
  if (start) start->arrive_and_wait();
  for (int r = 0; r < runs; ++r) {
    transport::Request begin;
    begin.kind = static_cast<int32_t>(transport::RequestKind::kBeginRun);
    begin.body = json{
        {"name", name + "-" + std::to_string(r)},
        {"preset", preset},
        {"dataset", payload.dir},
        {"protocol",
         "3d"}}.dump();
    auto t = Clock::now();
    if (res.first_send == Clock::time_point{}) res.first_send = t;
    if (!(*session)->Call(begin, &reply, &error)) return fail("begin run: " + error.message);
    res.begin_ms.push_back(Ms(Clock::now() - t));
    const int64_t run = reply.run_id;
    std::vector<FrameBatch> batches = payload.batches;
    for (FrameBatch& b : batches) b.run_id = run;
    const size_t n = batches.size();
    std::vector<Clock::time_point> ack_of(n), arrivals;
    arrivals.reserve(n);
    bool in_order = true;
    const Clock::time_point t0 = Clock::now();
    const bool ok = (*session)->Stream(
        std::move(batches), window,
        [&](const transport::Reply& a, size_t) {
          const Clock::time_point now = Clock::now();
          int64_t b = -1;
          try {
            b = json::parse(a.body).at("batch").get<int64_t>();
          } catch (const json::exception&) {
          }
          if (b < 0 || b >= static_cast<int64_t>(n))
            in_order = false;
          else
            ack_of[b] = now;
          arrivals.push_back(now);
        },
        &error);
    if (!ok) return fail("stream run " + std::to_string(run) + ": " + error.message);
    if (!in_order) return fail("stream run " + std::to_string(run) + ": unexpected ack body");
    for (size_t j = 0; j < n; ++j) {
      const Clock::time_point sent = j < static_cast<size_t>(window) ? t0 : arrivals[j - window];
      res.batch_ms.push_back(Ms(ack_of[j] - sent));
      if (debug && res.batch_ms.back() > 50) {
        std::fprintf(stderr, "slow batch: %s run %d batch %zu: %.1f ms\n", name.c_str(), r, j,
                     res.batch_ms.back());
      }
    }
    res.last_ack = arrivals.back();
    res.streams.push_back({t0, arrivals.back()});
    res.frames += payload.frames;
    res.batches += static_cast<int64_t>(n);
    transport::Request end;
    end.kind = static_cast<int32_t>(transport::RequestKind::kEndRun);
    end.run_id = run;
    t = Clock::now();
    if (!(*session)->Call(end, &reply, &error)) return fail("end run: " + error.message);
    res.end_ms.push_back(Ms(Clock::now() - t));
  }
  return res;
}

// cdkf-server's stage histograms (its status reply's "stages", latency_histogram.h) by stage.
using StageSnapshots = std::map<std::string, server::LatencyHistogram::Snapshot>;

// The stage histograms of the server behind `session`; empty for no session, no answer or a
// server without them (an older --server).
StageSnapshots ReadStages(client::Session* session) {
  StageSnapshots out;
  if (session == nullptr) return out;
  transport::Request status;
  status.kind = static_cast<int32_t>(transport::RequestKind::kStatus);
  transport::Reply reply;
  client::RpcError error;
  if (!session->Call(status, &reply, &error) || reply.code != 0) return out;
  const json j = json::parse(reply.body, nullptr, false);
  if (!j.is_object() || !j.contains("stages") || !j["stages"].is_object()) return out;
  for (const auto& [name, h] : j["stages"].items()) {
    Result<server::LatencyHistogram::Snapshot> snap = server::LatencyHistogram::Snapshot::FromJson(h);
    if (snap.ok()) out[name] = *snap;
  }
  return out;
}

StageSnapshots StagesBetween(const StageSnapshots& before, const StageSnapshots& after) {
  StageSnapshots d;
  for (const auto& [name, a] : after) {
    auto b = before.find(name);
    d[name] = b == before.end() ? a : a.Minus(b->second);
  }
  return d;
}

// One phase: `clients` sessions streaming `runs` runs each. frames_per_s counts the time in
// which at least one client is streaming (first batch sent to last ack of each run; BeginRun and
// EndRun of a client alone are not counted); wall_fps counts everything from the first BeginRun
// to the last ack.
struct PhaseResult {
  std::string name;
  StageSnapshots stages;  // what the server's stage histograms counted during the phase
  int clients = 0, window = 0, runs_per_client = 0;
  int64_t frames = 0, batches = 0;
  double wall_s = 0, stream_s = 0;
  double fps = 0, wall_fps = 0, batches_per_s = 0;
  double peer_cpu_s = 0, client_cpu_s = 0;  // CPU of the server (or echo) and of the clients
  Stats latency, begin, end;
  std::vector<double> latency_ms, begin_ms, end_ms;  // the samples behind the Stats
};

json ToJson(const PhaseResult& p) {
  const double f = static_cast<double>(p.frames);
  return {{"clients", p.clients},
          {"window", p.window},
          {"runs_per_client", p.runs_per_client},
          {"frames", p.frames},
          {"batches", p.batches},
          {"stream_s", p.stream_s},
          {"wall_s", p.wall_s},
          {"frames_per_s", p.fps},
          {"wall_frames_per_s", p.wall_fps},
          {"batches_per_s", p.batches_per_s},
          {"peer_cpu_s", p.peer_cpu_s},
          {"client_cpu_s", p.client_cpu_s},
          {"peer_cpu_ms_per_frame", 1000 * p.peer_cpu_s / f},
          {"client_cpu_ms_per_frame", 1000 * p.client_cpu_s / f},
          {"batch_latency", ToJson(p.latency)},
          {"begin_run", ToJson(p.begin)},
          {"end_run", ToJson(p.end)},
          {"server_stages", [&] {
             json st = json::object();
             for (const auto& [name, snap] : p.stages) st[name] = snap.ToJson();
             return st;
           }()}};
}

// Length of the union of the intervals [s].
double UnionSeconds(std::vector<std::pair<Clock::time_point, Clock::time_point>> v) {
  std::sort(v.begin(), v.end());
  double total = 0;
  Clock::time_point a{}, b{};
  bool open = false;
  for (const auto& [s, e] : v) {
    if (open && s <= b) {
      b = std::max(b, e);
      continue;
    }
    if (open) total += Secs(b - a);
    a = s;
    b = e;
    open = true;
  }
  if (open) total += Secs(b - a);
  return total;
}

PhaseResult RunClients(const std::string& name, const transport::DdsConfig& dds,
                       const Payload& payload, int clients, int window, int runs,
                       const std::string& preset, pid_t peer,
                       client::Session* stages_session = nullptr) {
  const StageSnapshots stages0 = ReadStages(stages_session);
  const double peer_cpu0 = ProcCpuSeconds(peer), client_cpu0 = SelfCpuSeconds();
  std::vector<ClientResult> results(clients);
  std::barrier<> start(clients);
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      results[c] =
          SubmitRuns(dds, payload, runs, window, preset, name + "-c" + std::to_string(c), &start);
    });
  }
  for (auto& t : threads) t.join();
  PhaseResult p;
  p.name = name;
  p.clients = clients;
  p.window = window;
  p.runs_per_client = runs;
  p.peer_cpu_s = ProcCpuSeconds(peer) - peer_cpu0;
  p.client_cpu_s = SelfCpuSeconds() - client_cpu0;
  p.stages = StagesBetween(stages0, ReadStages(stages_session));
  std::vector<double> lat, begin, end;
  std::vector<std::pair<Clock::time_point, Clock::time_point>> streams;
  Clock::time_point first = Clock::time_point::max(), last{};
  for (const ClientResult& r : results) {
    if (!r.error.empty()) Die(name + ": " + r.error);
    lat.insert(lat.end(), r.batch_ms.begin(), r.batch_ms.end());
    begin.insert(begin.end(), r.begin_ms.begin(), r.begin_ms.end());
    end.insert(end.end(), r.end_ms.begin(), r.end_ms.end());
    streams.insert(streams.end(), r.streams.begin(), r.streams.end());
    p.frames += r.frames;
    p.batches += r.batches;
    first = std::min(first, r.first_send);
    last = std::max(last, r.last_ack);
  }
  p.wall_s = Secs(last - first);
  p.stream_s = UnionSeconds(streams);
  p.fps = static_cast<double>(p.frames) / p.stream_s;
  p.wall_fps = static_cast<double>(p.frames) / p.wall_s;
  p.batches_per_s = static_cast<double>(p.batches) / p.stream_s;
  p.latency = Summarize(lat);
  p.begin = Summarize(begin);
  p.end = Summarize(end);
  p.latency_ms = std::move(lat);
  p.begin_ms = std::move(begin);
  p.end_ms = std::move(end);
  return p;
}

// The rounds of one configuration as one phase.
PhaseResult Merge(const std::vector<PhaseResult>& rounds) {
  PhaseResult all = rounds.at(0);
  all.frames = all.batches = 0;
  all.wall_s = all.stream_s = all.peer_cpu_s = all.client_cpu_s = 0;
  all.runs_per_client = 0;
  all.stages.clear();
  all.latency_ms.clear();
  all.begin_ms.clear();
  all.end_ms.clear();
  for (const PhaseResult& r : rounds) {
    all.frames += r.frames;
    all.batches += r.batches;
    all.wall_s += r.wall_s;
    all.stream_s += r.stream_s;
    all.peer_cpu_s += r.peer_cpu_s;
    all.client_cpu_s += r.client_cpu_s;
    all.runs_per_client += r.runs_per_client;
    for (const auto& [name, snap] : r.stages) {
      auto it = all.stages.find(name);
      all.stages[name] = it == all.stages.end() ? snap : it->second.Plus(snap);
    }
    all.latency_ms.insert(all.latency_ms.end(), r.latency_ms.begin(), r.latency_ms.end());
    all.begin_ms.insert(all.begin_ms.end(), r.begin_ms.begin(), r.begin_ms.end());
    all.end_ms.insert(all.end_ms.end(), r.end_ms.begin(), r.end_ms.end());
  }
  all.fps = static_cast<double>(all.frames) / all.stream_s;
  all.wall_fps = static_cast<double>(all.frames) / all.wall_s;
  all.batches_per_s = static_cast<double>(all.batches) / all.stream_s;
  all.latency = Summarize(all.latency_ms);
  all.begin = Summarize(all.begin_ms);
  all.end = Summarize(all.end_ms);
  return all;
}

// ---- Offline limits ---------------------------------------------------------------------------

struct OfflineResult {
  int64_t frames = 0;
  double seconds = 0;  // [s] wall, summed over the timed units
  double cpu_s = 0;    // [s] CPU of the measuring thread over the same units
  double fps = 0;
  Stats per_unit;             // [ms] per batch (tracking: per frame, the mean of its sequence)
  std::vector<double> units;  // the samples behind per_unit
};

json ToJson(const OfflineResult& r) {
  return {{"frames", r.frames},
          {"seconds", r.seconds},
          {"cpu_s", r.cpu_s},
          {"frames_per_s", r.fps},
          {"cpu_ms_per_frame", 1000 * r.cpu_s / static_cast<double>(r.frames)},
          {"per_unit", ToJson(r.per_unit)}};
}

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

// Tracking alone, batch by batch as the server tracks them (CdkfPipeline::Step on the frames of
// each batch, a new pipeline per sequence): the latency floor of a batch on this machine.
OfflineResult TrackingPerBatch(const Payload& payload, const tracker::CdkfParams& params,
                               int passes) {
  OfflineResult r;
  std::vector<double> per_batch;
  size_t sink = 0;
  for (int pass = 0; pass < passes; ++pass) {
    std::unique_ptr<tracker::CdkfPipeline> pipeline;
    std::string sequence;
    int next_id = 1;
    for (const auto& batch : payload.inputs) {
      const double c = ThreadCpuSeconds();
      const auto t = Clock::now();
      for (const server::FrameInput& f : batch) {
        if (!pipeline || f.sequence != sequence) {
          if (pipeline) next_id = pipeline->next_id();
          pipeline = std::make_unique<tracker::CdkfPipeline>(params, next_id);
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

struct InProcessResult {
  OfflineResult submit;                              // TrackingService::SubmitBatch per batch
  OfflineResult end;                                 // EndRun (the evaluation) per run
  Stats begin;                                       // BeginRun
  std::vector<std::vector<storage::FrameRow>> rows;  // per batch of one pass: what was committed
};

// The store as cdkf-server opens it: no automatic WAL checkpoint inside a commit, a background
// checkpointer sharing the writer's gate instead (server/main.cpp).
struct StoreLikeTheServer {
  storage::RunStore store;
  std::unique_ptr<storage::BackgroundCheckpointer> checkpointer;
};
StoreLikeTheServer OpenLikeTheServer(const std::string& db_path) {
  storage::OpenOptions o;
  o.auto_checkpoint = false;
  o.writer_gate = std::make_shared<storage::WriterGate>();
  auto store = storage::RunStore::Open(db_path, o);
  if (!store.ok()) Die(store.status().ToString());
  storage::CheckpointerOptions c;
  c.writer_gate = o.writer_gate;
  auto checkpointer = storage::BackgroundCheckpointer::Start(db_path, c);
  if (!checkpointer.ok()) Die(checkpointer.status().ToString());
  return {std::move(*store), std::move(*checkpointer)};
}

// TrackingService on a temp database: `runs` runs of the payload, then the rows of the first run
// read back from the database (the exact rows a commit contains).
InProcessResult InProcess(const Payload& payload, const std::string& db_path,
                          const std::string& preset, int runs) {
  InProcessResult res;
  std::vector<double> per_batch, begin, end;
  int64_t first_run = 0;
  {
    StoreLikeTheServer opened = OpenLikeTheServer(db_path);
    server::TrackingService service(std::move(opened.store), "bench");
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
  // Every run is complete, so reopening marks nothing interrupted.
  auto store = storage::RunStore::Open(db_path);
  if (!store.ok()) Die(store.status().ToString());
  std::map<std::pair<std::string, int>, storage::FrameRow> by_frame;
  for (const auto& e : payload.seqmap) {
    auto frames = store->GetFrames(first_run, e.name);
    auto tracks = store->GetTracks(first_run, e.name);
    if (!frames.ok() || !tracks.ok()) Die("read back run " + std::to_string(first_run));
    for (auto& f : *frames) by_frame[{f.sequence, f.frame}] = f;
    for (auto& t : *tracks) by_frame[{t.sequence, t.frame}].track_rows.push_back(t);
  }
  for (const FrameBatch& b : payload.batches) {
    res.rows.emplace_back();
    for (const transport::Frame& f : b.frames) {
      res.rows.back().push_back(by_frame.at({f.sequence, f.frame}));
    }
  }
  return res;
}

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
  StoreLikeTheServer opened = OpenLikeTheServer(db_path);
  storage::RunStore& store = opened.store;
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
      auto done = store.CommitBatch(*run, static_cast<int64_t>(b), rows[b], payload.encoded[b]);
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

// EncodeFrames of every batch of a pass, `passes` times: [ms] per batch.
Stats EncodeCost(const Payload& payload, int passes) {
  std::vector<double> v;
  size_t sink = 0;
  for (int p = 0; p < passes; ++p)
    for (const auto& in : payload.inputs) {
      const auto t = Clock::now();
      sink += server::EncodeFrames(in).size();
      v.push_back(Ms(Clock::now() - t));
    }
  if (sink == 1) std::printf(" ");
  return Summarize(v);
}

// ---- Machine --------------------------------------------------------------------------------

json Machine() {
  std::string model;
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  std::string load = ReadFile("/proc/loadavg");
  if (!load.empty() && load.back() == '\n') load.pop_back();
  std::time_t t = std::time(nullptr);
  char date[32];
  std::strftime(date, sizeof(date), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return {{"nproc", static_cast<int>(std::thread::hardware_concurrency())},
          {"cpu", model},
          {"loadavg", load},
          {"date", date}};
}

std::string SelfPath() {
  std::error_code ec;
  return fs::read_symlink("/proc/self/exe", ec).string();
}

// ---- Report ---------------------------------------------------------------------------------

double PerFrameMs(double seconds, int64_t frames) {
  return frames > 0 ? 1000 * seconds / static_cast<double>(frames) : 0;
}

void PrintPhase(const char* label, const PhaseResult& p) {
  std::printf("  %-21s %2d %3d %7lld %9.0f %9.0f %8.3f %8.3f %8.3f %8.3f %8.3f\n", label, p.clients,
              p.window, static_cast<long long>(p.frames), p.wall_fps, p.fps, p.latency.p50,
              p.latency.p99, p.latency.max, PerFrameMs(p.peer_cpu_s, p.frames),
              PerFrameMs(p.client_cpu_s, p.frames));
}

OfflineResult Pool(const std::vector<OfflineResult>& v) {
  OfflineResult r;
  std::vector<double> units;
  for (const OfflineResult& x : v) {
    r.frames += x.frames;
    r.seconds += x.seconds;
    r.cpu_s += x.cpu_s;
    units.insert(units.end(), x.units.begin(), x.units.end());
  }
  r.fps = static_cast<double>(r.frames) / r.seconds;
  r.per_unit = Summarize(units);
  r.units = std::move(units);
  return r;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty()      ? 0
         : v.size() % 2 ? v[v.size() / 2]
                        : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}

// What one cycle measured: every limit and every service configuration, back to back, so that
// the ratios of a cycle compare figures taken under the same machine load.
struct Cycle {
  OfflineResult tracking, track_batch, submit, end_run, commit;
  std::vector<PhaseResult> dds, service;  // 1c-w1, 1c-wW, Nc-w1, Nc-wW
  std::string loadavg;
};

int Main(const Options& o) {
  const json machine = Machine();
  std::printf("cdkf_service_bench  %s  nproc %d  %s\n  loadavg at start: %s\n",
              machine["date"].get<std::string>().c_str(), machine["nproc"].get<int>(),
              machine["cpu"].get<std::string>().c_str(),
              machine["loadavg"].get<std::string>().c_str());
  if (!fs::exists(o.server)) Die("no cdkf-server at " + o.server + " (give --server PATH)");
  char tmpl[] = "/tmp/cdkf-service-bench-XXXXXX";
  if (::mkdtemp(tmpl) == nullptr) Die("cannot create a temp folder");
  const fs::path tmp = tmpl;

  const Payload payload = LoadPayload(o.data, o.batch);
  auto params = dataset::PresetByName(o.preset);
  if (!params.ok()) Die(params.status().ToString());
  size_t bytes = 0;
  for (const auto& e : payload.encoded) bytes += e.size();
  const double nb = static_cast<double>(payload.batches.size());
  std::printf(
      "  payload: %s: %zu sequences, %lld frames, %zu agents, %.1f detections and %.1f "
      "ground-truth boxes per frame;\n  %zu batches of %d frames (%.1f KB each as "
      "frame_codec), preset %s, window %d; %d cycles of %d runs per client and "
      "configuration; cdkf-server --workers %d\n\n",
      payload.dir.c_str(), payload.seqmap.size(), static_cast<long long>(payload.frames),
      payload.agent_names.size(),
      static_cast<double>(payload.detections) / static_cast<double>(payload.frames),
      static_cast<double>(payload.gt_boxes) / static_cast<double>(payload.frames),
      payload.batches.size(), o.batch, static_cast<double>(bytes) / 1024.0 / nb, o.preset.c_str(),
      o.window, o.cycles, o.repeat, o.workers);
  std::fflush(stdout);

  // The peers: the echo and the server, both started once and idle between their phases.
  const transport::DdsConfig echo_dds{o.dds_config, o.domain,
                                      "cdkf-bench-echo-" + std::to_string(::getpid())};
  const transport::DdsConfig svc_dds{o.dds_config, o.domain,
                                     "cdkf-bench-" + std::to_string(::getpid())};
  std::vector<std::string> echo_args = {"--echo", "--domain", std::to_string(o.domain),
                                        "--partition", echo_dds.partition};
  std::vector<std::string> server_args = {"--db",        (tmp / "server.sqlite").string(),
                                          "--domain",    std::to_string(o.domain),
                                          "--partition", svc_dds.partition,
                                          "--workers",   std::to_string(o.workers)};
  if (!o.dds_config.empty()) {
    echo_args.insert(echo_args.end(), {"--dds-config", o.dds_config});
    server_args.insert(server_args.end(), {"--dds-config", o.dds_config});
  }
  auto echo = std::make_unique<Child>(SelfPath(), echo_args, (tmp / "echo.log").string());
  if (!echo->WaitForLog("echo ready", std::chrono::seconds(20))) {
    Die("the echo peer did not start: " + ReadFile((tmp / "echo.log").string()));
  }
  if (o.dds_only) {
    std::vector<std::vector<PhaseResult>> by_config(4);
    (void)RunClients("dds-warmup", echo_dds, payload, 1, o.window, 1, o.preset, echo->pid());
    for (int c = 0; c < o.cycles; ++c) {
      const int n = o.clients, w = o.window, r = o.repeat;
      const pid_t e = echo->pid();
      by_config[0].push_back(RunClients("dds-1c-w1", echo_dds, payload, 1, 1, r, o.preset, e));
      by_config[1].push_back(RunClients("dds-1c-wW", echo_dds, payload, 1, w, r, o.preset, e));
      by_config[2].push_back(RunClients("dds-Nc-w1", echo_dds, payload, n, 1, r, o.preset, e));
      by_config[3].push_back(RunClients("dds-Nc-wW", echo_dds, payload, n, w, r, o.preset, e));
    }
    const char* labels[] = {"round trip", "throughput", "round trip", "throughput"};
    for (size_t i = 0; i < 4; ++i) {
      PrintPhase((std::string("dds echo, ") + labels[i]).c_str(), Merge(by_config[i]));
    }
    std::error_code ec;
    fs::remove_all(tmp, ec);
    return 0;
  }
  auto server = std::make_unique<Child>(o.server, server_args, (tmp / "server.log").string());
  if (!server->WaitForLog("serving on", std::chrono::seconds(20))) {
    Die("cdkf-server did not start: " + ReadFile((tmp / "server.log").string()));
  }
  const pid_t ep = echo->pid(), sp = server->pid();
  // Reads the server's stage histograms before and after each service configuration.
  auto stages_session = client::Session::Create(svc_dds, std::chrono::milliseconds(10000), 2);
  if (!stages_session.ok()) Die("status session: " + stages_session.status().ToString());
  client::Session* const ss = stages_session->get();
  json memory = json::array();
  int64_t processed = 0;
  auto record = [&](const std::string& after, int64_t frames) {
    processed += frames;
    memory.push_back({{"after", after},
                      {"frames_processed", processed},
                      {"vm_rss_kb", ProcStatusKb(sp, "VmRSS")},
                      {"vm_hwm_kb", ProcStatusKb(sp, "VmHWM")}});
  };

  // Warm-up: caches, allocator pools, DDS matching, the server's first run.
  (void)TrackingAlone(payload, *params, 1);
  InProcessResult first = InProcess(payload, (tmp / "inprocess.sqlite").string(), o.preset, 1);
  const std::vector<std::vector<storage::FrameRow>> rows = std::move(first.rows);
  (void)RunClients("dds-warmup", echo_dds, payload, 1, o.window, 1, o.preset, ep);
  record("start", 0);
  record("warm-up run",
         RunClients("svc-warmup", svc_dds, payload, 1, o.window, 1, o.preset, sp).frames);

  std::vector<Cycle> cycles;
  long peak_sampled_kb = 0;
  int sqlite_slow = 0;
  std::vector<double> get_run;
  {
    RssSampler sampler(sp);
    for (int c = 0; c < o.cycles; ++c) {
      Cycle cy;
      cy.tracking = TrackingAlone(payload, *params, o.repeat);
      cy.track_batch = TrackingPerBatch(payload, *params, std::max(1, o.repeat / 2));
      InProcessResult in =
          InProcess(payload, (tmp / "inprocess.sqlite").string(), o.preset, o.repeat);
      cy.submit = std::move(in.submit);
      cy.end_run = std::move(in.end);
      SqliteResult sq = SqliteAlone(payload, rows, (tmp / "sqlite.sqlite").string(), o.repeat);
      cy.commit = std::move(sq.commit);
      sqlite_slow += sq.slow_commits;
      get_run.insert(get_run.end(), sq.get_run_ms.begin(), sq.get_run_ms.end());
      const int n = o.clients, w = o.window, r = o.repeat;
      cy.dds.push_back(RunClients("dds-1c-w1", echo_dds, payload, 1, 1, r, o.preset, ep));
      cy.dds.push_back(RunClients("dds-1c-wW", echo_dds, payload, 1, w, r, o.preset, ep));
      cy.dds.push_back(RunClients("dds-Nc-w1", echo_dds, payload, n, 1, r, o.preset, ep));
      cy.dds.push_back(RunClients("dds-Nc-wW", echo_dds, payload, n, w, r, o.preset, ep));
      int64_t frames = 0;
      cy.service.push_back(RunClients("svc-1c-w1", svc_dds, payload, 1, 1, r, o.preset, sp, ss));
      cy.service.push_back(RunClients("svc-1c-wW", svc_dds, payload, 1, w, r, o.preset, sp, ss));
      cy.service.push_back(RunClients("svc-Nc-w1", svc_dds, payload, n, 1, r, o.preset, sp, ss));
      cy.service.push_back(RunClients("svc-Nc-wW", svc_dds, payload, n, w, r, o.preset, sp, ss));
      for (const PhaseResult& p : cy.service) frames += p.frames;
      record("cycle " + std::to_string(c + 1), frames);
      cy.loadavg = Machine()["loadavg"].get<std::string>();
      cycles.push_back(std::move(cy));
    }
    peak_sampled_kb = sampler.max_kb();
  }
  const long hwm_kb = ProcStatusKb(sp, "VmHWM");
  const int server_exit = server->Stop();
  (void)echo->Stop();

  // Pooled over the cycles.
  auto pool_offline = [&](OfflineResult Cycle::*m) {
    std::vector<OfflineResult> v;
    for (const Cycle& c : cycles) v.push_back(c.*m);
    return Pool(v);
  };
  const OfflineResult tracking = pool_offline(&Cycle::tracking);
  const OfflineResult track_batch = pool_offline(&Cycle::track_batch);
  const OfflineResult submit = pool_offline(&Cycle::submit);
  const OfflineResult end_run = pool_offline(&Cycle::end_run);
  const OfflineResult commit = pool_offline(&Cycle::commit);
  auto pool_phase = [&](bool svc, size_t i) {
    std::vector<PhaseResult> v;
    for (const Cycle& c : cycles) v.push_back((svc ? c.service : c.dds)[i]);
    return Merge(v);
  };
  std::vector<PhaseResult> dds, service;
  for (size_t i = 0; i < 4; ++i) {
    dds.push_back(pool_phase(false, i));
    service.push_back(pool_phase(true, i));
  }
  const Stats get_run_stats = Summarize(get_run);
  const Stats encode = EncodeCost(payload, std::max(1, o.repeat));
  const double serial = 1.0 / (1.0 / tracking.fps + 1.0 / commit.fps);
  const double track_cpu = PerFrameMs(tracking.cpu_s, tracking.frames);

  std::printf(
      "Limits on the same frames, rows and batches (all cycles)  frames/s  CPU ms/frame  "
      "p50 / p99 [ms]\n");
  std::printf(
      "  tracking alone (TrackSequence, preset %s, 1 thread)   %9.0f %13.4f  %.4f / "
      "%.4f per frame\n",
      o.preset.c_str(), tracking.fps, track_cpu, tracking.per_unit.p50, tracking.per_unit.p99);
  std::printf(
      "  tracking alone, batch by batch (CdkfPipeline::Step)   %9.0f %13.4f  %.3f / "
      "%.3f per batch\n",
      track_batch.fps, PerFrameMs(track_batch.cpu_s, track_batch.frames), track_batch.per_unit.p50,
      track_batch.per_unit.p99);
  std::printf(
      "  sqlite alone (RunStore::CommitBatch of %d frames)      %9.0f %13.4f  %.3f / %.3f "
      "per commit; %d of %zu over 5 ms\n",
      o.batch, commit.fps, PerFrameMs(commit.cpu_s, commit.frames), commit.per_unit.p50,
      commit.per_unit.p99, sqlite_slow, commit.per_unit.n);
  std::printf(
      "  dds alone, 1 client (echo peer, window %d)             %9.0f %13.4f  see "
      "below\n",
      o.window, dds[1].fps, PerFrameMs(dds[1].peer_cpu_s, dds[1].frames));
  std::printf(
      "  dds alone, %d clients (echo peer, window %d)            %9.0f %13.4f  see "
      "below\n",
      o.clients, o.window, dds[3].fps, PerFrameMs(dds[3].peer_cpu_s, dds[3].frames));
  std::printf("The server's own work, in process (no DDS)\n");
  std::printf(
      "  TrackingService::SubmitBatch                          %9.0f %13.4f  %.3f / %.3f "
      "per batch\n",
      submit.fps, PerFrameMs(submit.cpu_s, submit.frames), submit.per_unit.p50,
      submit.per_unit.p99);
  std::printf(
      "  TrackingService::EndRun (evaluation, %3lld-frame run)   %9.0f %13.4f  %.2f / "
      "%.2f per run\n",
      static_cast<long long>(payload.frames), end_run.fps,
      PerFrameMs(end_run.cpu_s, end_run.frames), end_run.per_unit.p50, end_run.per_unit.p99);
  std::printf("  tracking + sqlite in series (computed)                %9.0f\n", serial);
  std::printf(
      "  (EncodeFrames %.3f / %.3f ms and GetRun %.3f / %.3f ms per batch; %.1f track "
      "rows per batch)\n\n",
      encode.p50, encode.p99, get_run_stats.p50, get_run_stats.p99, [&] {
        int64_t t = 0;
        for (const auto& b : rows)
          for (const auto& f : b) t += static_cast<int64_t>(f.track_rows.size());
        return static_cast<double>(t) / nb;
      }());

  std::printf(
      "Over DDS on loopback   clients win  frames  frames/s  stream/s  lat p50  lat p99  "
      "lat max  peer CPU  client CPU\n");
  std::printf(
      "                                           (wall)                [ms]     [ms]    "
      " [ms] [ms/frame] [ms/frame]\n");
  const char* labels[] = {"round trip", "throughput", "round trip", "throughput"};
  for (size_t i = 0; i < 4; ++i)
    PrintPhase((std::string("dds echo, ") + labels[i]).c_str(), dds[i]);
  for (size_t i = 0; i < 4; ++i)
    PrintPhase((std::string("service, ") + labels[i]).c_str(), service[i]);
  const PhaseResult& s1 = service[1];
  const PhaseResult& sn = service[3];
  std::printf(
      "  (frames/s: wall, from the first batch to the last ack, with the BeginRun/EndRun "
      "requests between runs; stream/s: only\n   while a stream is open; latency: send -> "
      "ack of each batch. Service EndRun p50 %.1f / p99 %.1f ms with 1 client,\n   %.1f / "
      "%.1f ms with %d; BeginRun p99 %.2f ms with %d)\n\n",
      s1.end.p50, s1.end.p99, sn.end.p50, sn.end.p99, o.clients, sn.begin.p99, o.clients);

  if (!service[0].stages.empty()) {
    std::printf(
        "Inside the server (its status reply's stage histograms; a quantile is its bucket's bound, "
        "at most 19 %% high)\n"
        "  per batch, p50 / p99 [ms]  clients win  queue           track           commit queue    "
        "commit          server total\n");
    // A phase's histogram of `stage`, or null when the server reported none.
    auto stage_of = [](const PhaseResult& p, const char* stage) {
      auto it = p.stages.find(stage);
      return it == p.stages.end() ? nullptr : &it->second;
    };
    for (size_t i = 0; i < 4; ++i) {
      const PhaseResult& p = service[i];
      std::string cols;
      for (const char* stage : {"queue", "track", "commit_queue", "commit", "batch"}) {
        char cell[40];
        if (const auto* h = stage_of(p, stage)) {
          std::snprintf(cell, sizeof(cell), "  %6.3f / %6.3f", h->QuantileMs(0.5),
                        h->QuantileMs(0.99));
        } else {
          std::snprintf(cell, sizeof(cell), "  %-14s", "-");
        }
        cols += cell;
      }
      std::printf("  service, %-16s %7d %3d%s\n", labels[i], p.clients, p.window, cols.c_str());
    }
    auto stage_p = [&](const PhaseResult& p, const char* stage, double q) {
      const auto* h = stage_of(p, stage);
      return h == nullptr ? 0.0 : h->QuantileMs(q);
    };
    std::printf(
        "  (queue: taken from DDS -> a worker starts it; track: validation and tracking; commit "
        "queue: -> the committer takes it;\n   commit: SQLite commit and ack; server total: taken "
        "-> ack. EndRun: evaluation p50 %.2f / p99 %.2f ms, taken -> reply\n   p50 %.2f / p99 "
        "%.2f ms with %d clients)\n\n",
        stage_p(sn, "evaluate", 0.5), stage_p(sn, "evaluate", 0.99), stage_p(sn, "end_run", 0.5),
        stage_p(sn, "end_run", 0.99), o.clients);
  }

  std::printf(
      "Per cycle  tracking    sqlite  dds 1c-wW  dds Nc-wW  svc 1c-wW  svc Nc-wW  "
      "[frames/s; svc: wall]   loadavg after\n");
  for (size_t c = 0; c < cycles.size(); ++c) {
    const Cycle& cy = cycles[c];
    std::printf("  %2zu %11.0f %9.0f %10.0f %10.0f %10.0f %10.0f   %s\n", c + 1, cy.tracking.fps,
                cy.commit.fps, cy.dds[1].fps, cy.dds[3].fps, cy.service[1].wall_fps,
                cy.service[3].wall_fps, cy.loadavg.c_str());
  }
  std::printf("\n");
  // The batch p99 of each cycle: a p99 is set by the few slowest batches, so one stall (of the
  // machine or of the server) moves it; the spread over the cycles shows how far.
  std::printf(
      "Per cycle, batch p99 [ms]  svc 1c-w1  svc 1c-wW  svc Nc-w1  svc Nc-wW\n");
  for (size_t c = 0; c < cycles.size(); ++c) {
    const Cycle& cy = cycles[c];
    std::printf("  %2zu %33.2f %10.2f %10.2f %10.2f\n", c + 1, cy.service[0].latency.p99,
                cy.service[1].latency.p99, cy.service[2].latency.p99, cy.service[3].latency.p99);
  }
  std::printf("\n");

  std::printf("Server memory                         frames  VmRSS [MB]  VmHWM [MB]\n");
  for (const json& m : memory) {
    std::printf("  %-32s %9lld %10.1f %11.1f\n", m["after"].get<std::string>().c_str(),
                static_cast<long long>(m["frames_processed"].get<int64_t>()),
                m["vm_rss_kb"].get<long>() / 1024.0, m["vm_hwm_kb"].get<long>() / 1024.0);
  }
  // Growth from the end of cycle 1 (allocator pools and SQLite's page cache warm) to the end.
  const json& m1 = memory[2];
  const json& ml = memory.back();
  const double grow_kb =
      static_cast<double>(ml["vm_rss_kb"].get<long>() - m1["vm_rss_kb"].get<long>());
  const double grow_frames = static_cast<double>(ml["frames_processed"].get<int64_t>() -
                                                 m1["frames_processed"].get<int64_t>());
  const double grow_per_1000 = grow_frames > 0 ? grow_kb / grow_frames * 1000 : 0.0;
  std::printf(
      "  peak sampled VmRSS %.1f MB, VmHWM %.1f MB; VmRSS from cycle 1 to cycle %d: "
      "%+.0f kB over %.0f frames (%+.2f kB per 1000 frames); server exit code %d\n\n",
      peak_sampled_kb / 1024.0, hwm_kb / 1024.0, o.cycles, grow_kb, grow_frames, grow_per_1000,
      server_exit);

  // Ratios per cycle (same load), then their median and range.
  using Limit = std::pair<std::string, double>;
  auto smallest = [](const std::vector<Limit>& lim) {
    return *std::min_element(lim.begin(), lim.end(),
                             [](const Limit& a, const Limit& b) { return a.second < b.second; });
  };
  const Limit bind1 =
      smallest({{"dds", dds[1].fps}, {"sqlite", commit.fps}, {"tracking", tracking.fps}});
  const Limit bindn =
      smallest({{"dds", dds[3].fps}, {"sqlite", commit.fps}, {"tracking", tracking.fps}});
  auto limit_of = [&](const Cycle& cy, const std::string& name, size_t dds_index) {
    if (name == "dds") return cy.dds[dds_index].fps;
    if (name == "sqlite") return cy.commit.fps;
    if (name == "tracking") return cy.tracking.fps;
    if (name == "serial") return 1.0 / (1.0 / cy.tracking.fps + 1.0 / cy.commit.fps);
    return cy.submit.fps;  // "in-process"
  };
  // A ratio per cycle (figures taken under the same load), then the median over the cycles.
  // "wall": frames over the time from the first batch to the last ack of the configuration, the
  // BeginRun / EndRun requests between runs included; "stream": only the time a stream is open.
  json ratio_json = json::object();
  std::printf("Service throughput (window %d) / limit:   median over the cycles [min .. max]\n",
              o.window);
  std::printf(
      "                                         1 client, wall     1 client, stream   "
      "%d clients, wall   %d clients, stream\n",
      o.clients, o.clients);
  const std::vector<std::pair<std::string, const char*>> names = {
      {"dds", "dds alone (same clients, window)"},
      {"sqlite", "sqlite alone"},
      {"tracking", "tracking alone"},
      {"serial", "tracking + sqlite in series"},
      {"in-process", "SubmitBatch in process (no DDS)"}};
  auto ratio_stats = [&](const std::string& name, size_t svc, bool wall) {
    std::vector<double> v;
    for (const Cycle& cy : cycles) {
      const PhaseResult& p = cy.service[svc];
      v.push_back((wall ? p.wall_fps : p.fps) / limit_of(cy, name, svc));
    }
    return std::make_pair(Median(v), v);
  };
  auto cell = [](const std::pair<double, std::vector<double>>& r) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%5.1f%% [%2.0f..%3.0f]", 100 * r.first,
                  100 * *std::min_element(r.second.begin(), r.second.end()),
                  100 * *std::max_element(r.second.begin(), r.second.end()));
    return std::string(buf);
  };
  for (const auto& [key, label] : names) {
    const auto w1 = ratio_stats(key, 1, true), s1r = ratio_stats(key, 1, false);
    const auto wn = ratio_stats(key, 3, true), snr = ratio_stats(key, 3, false);
    std::printf("  %-34s %-18s %-18s %-18s %s\n", label, cell(w1).c_str(), cell(s1r).c_str(),
                cell(wn).c_str(), cell(snr).c_str());
    ratio_json[key] = {{"one_client",
                        {{"wall", w1.first},
                         {"stream", s1r.first},
                         {"wall_per_cycle", w1.second},
                         {"stream_per_cycle", s1r.second}}},
                       {"n_clients",
                        {{"wall", wn.first},
                         {"stream", snr.first},
                         {"wall_per_cycle", wn.second},
                         {"stream_per_cycle", snr.second}}}};
  }
  const double of_bind1 = ratio_stats(bind1.first, 1, true).first;
  const double of_bindn = ratio_stats(bindn.first, 3, true).first;
  const double of_bind1_stream = ratio_stats(bind1.first, 1, false).first;
  const double of_bindn_stream = ratio_stats(bindn.first, 3, false).first;
  std::printf(
      "  binding limit (the smallest of dds, sqlite, tracking): %s with 1 client, %s with "
      "%d\n",
      bind1.first.c_str(), bindn.first.c_str(), o.clients);
  std::printf(
      "  target >= 50 %% of the binding limit (wall):   1 client %5.1f %% %-4s   %d "
      "clients %5.1f %% %s\n",
      100 * of_bind1, of_bind1 >= 0.5 ? "met" : "MISS", o.clients, 100 * of_bindn,
      of_bindn >= 0.5 ? "met" : "MISS");
  std::printf(
      "  target >= 50 %% of the binding limit (stream): 1 client %5.1f %% %-4s   %d "
      "clients %5.1f %% %s\n",
      100 * of_bind1_stream, of_bind1_stream >= 0.5 ? "met" : "MISS", o.clients,
      100 * of_bindn_stream, of_bindn_stream >= 0.5 ? "met" : "MISS");
  // The smallest and largest batch p99 of a configuration over the cycles.
  auto p99_range = [&](size_t config) {
    std::pair<double, double> r{std::numeric_limits<double>::infinity(), 0.0};
    for (const Cycle& cy : cycles) {
      r.first = std::min(r.first, cy.service[config].latency.p99);
      r.second = std::max(r.second, cy.service[config].latency.p99);
    }
    return r;
  };
  const auto r0 = p99_range(0), r1 = p99_range(1), r2 = p99_range(2), r3 = p99_range(3);
  std::printf(
      "  target batch p99 < 10 ms, window 1:           1 client %5.2f ms %-4s  %d "
      "clients %6.2f ms %s   (per cycle %.1f .. %.1f and %.1f .. %.1f ms)\n",
      service[0].latency.p99, service[0].latency.p99 < 10 ? "met" : "MISS", o.clients,
      service[2].latency.p99, service[2].latency.p99 < 10 ? "met" : "MISS", r0.first, r0.second,
      r2.first, r2.second);
  std::printf(
      "  target batch p99 < 10 ms, window %d:           1 client %5.2f ms %-4s  %d "
      "clients %6.2f ms %s   (per cycle %.1f .. %.1f and %.1f .. %.1f ms)\n",
      o.window, s1.latency.p99, s1.latency.p99 < 10 ? "met" : "MISS", o.clients, sn.latency.p99,
      sn.latency.p99 < 10 ? "met" : "MISS", r1.first, r1.second, r3.first, r3.second);
  std::printf(
      "  (the machine's floor: tracking one batch alone has p99 %.2f ms, a commit alone "
      "p99 %.2f ms)\n",
      track_batch.per_unit.p99, commit.per_unit.p99);
  const double cpu1 = PerFrameMs(s1.peer_cpu_s, s1.frames);
  const double cpun = PerFrameMs(sn.peer_cpu_s, sn.frames);
  std::printf(
      "  server CPU per frame (EndRun included) / tracking CPU per frame: %.2f x with 1 "
      "client, %.2f x with %d\n",
      cpu1 / track_cpu, cpun / track_cpu, o.clients);
  const json machine_end = Machine();
  std::printf("  loadavg at end: %s\n", machine_end["loadavg"].get<std::string>().c_str());

  if (!o.json_path.empty()) {
    json j;
    j["machine"] = machine;
    j["machine"]["loadavg_end"] = machine_end["loadavg"];
    j["options"] = {{"data", o.data},       {"preset", o.preset},   {"batch", o.batch},
                    {"window", o.window},   {"repeat", o.repeat},   {"cycles", o.cycles},
                    {"clients", o.clients}, {"workers", o.workers}, {"domain", o.domain},
                    {"server", o.server}};
    j["payload"] = {{"sequences", payload.seqmap.size()},
                    {"frames", payload.frames},
                    {"agents", payload.agent_names.size()},
                    {"detections", payload.detections},
                    {"gt_boxes", payload.gt_boxes},
                    {"batches", payload.batches.size()},
                    {"encoded_bytes", bytes}};
    j["limits"] = {{"tracking", ToJson(tracking)},
                   {"tracking_per_batch", ToJson(track_batch)},
                   {"sqlite",
                    {{"commit", ToJson(commit)},
                     {"get_run", ToJson(get_run_stats)},
                     {"commits_over_5ms", sqlite_slow}}},
                   {"dds", json::object()}};
    for (const auto& p : dds) j["limits"]["dds"][p.name] = ToJson(p);
    j["server_work"] = {{"in_process_submit", ToJson(submit)},
                        {"in_process_end_run", ToJson(end_run)},
                        {"encode_frames", ToJson(encode)},
                        {"tracking_plus_sqlite_serial_fps", serial}};
    j["service"] = json::object();
    for (const auto& p : service) j["service"][p.name] = ToJson(p);
    j["cycles"] = json::array();
    for (const Cycle& cy : cycles) {
      j["cycles"].push_back(
          {{"tracking_fps", cy.tracking.fps},
           {"sqlite_fps", cy.commit.fps},
           {"in_process_fps", cy.submit.fps},
           {"dds_fps", {cy.dds[0].fps, cy.dds[1].fps, cy.dds[2].fps, cy.dds[3].fps}},
           {"service_fps",
            {cy.service[0].fps, cy.service[1].fps, cy.service[2].fps, cy.service[3].fps}},
           {"service_batch_p99_ms",
            {cy.service[0].latency.p99, cy.service[1].latency.p99, cy.service[2].latency.p99,
             cy.service[3].latency.p99}},
           {"loadavg", cy.loadavg}});
    }
    j["memory"] = {{"samples", memory},
                   {"peak_sampled_rss_kb", peak_sampled_kb},
                   {"vm_hwm_kb", hwm_kb},
                   {"rss_growth_kb_per_1000_frames", grow_per_1000},
                   {"server_exit", server_exit}};
    j["ratios"] = ratio_json;
    j["ratios"]["binding"] = {{"one_client", bind1.first}, {"n_clients", bindn.first}};
    j["ratios"]["of_binding"] = {{"one_client", {{"wall", of_bind1}, {"stream", of_bind1_stream}}},
                                 {"n_clients", {{"wall", of_bindn}, {"stream", of_bindn_stream}}}};
    j["targets"] = {{"half_of_binding_one_client_wall", of_bind1 >= 0.5},
                    {"half_of_binding_n_clients_wall", of_bindn >= 0.5},
                    {"half_of_binding_one_client_stream", of_bind1_stream >= 0.5},
                    {"half_of_binding_n_clients_stream", of_bindn_stream >= 0.5},
                    {"p99_ms_window_1", {service[0].latency.p99, service[2].latency.p99}},
                    {"p99_ms_window_w", {s1.latency.p99, sn.latency.p99}}};
    j["server_cpu_per_frame_over_tracking"] = {{"one_client", cpu1 / track_cpu},
                                               {"n_clients", cpun / track_cpu}};
    std::ofstream out(o.json_path);
    out << j.dump(2) << "\n";
    if (!out) Die("cannot write " + o.json_path);
    std::printf("  wrote %s\n", o.json_path.c_str());
  }
  std::error_code ec;
  if (!o.keep)
    fs::remove_all(tmp, ec);
  else
    std::printf("  kept %s\n", tmp.c_str());
  return 0;
}

}  // namespace
}  // namespace cdkf::bench

int main(int argc, char** argv) {
  cdkf::bench::Options o;
  CLI::App app{
      "cdkf_service_bench: cdkf-server end to end and its DDS, SQLite and tracking "
      "limits on one payload"};
  app.add_option("--data", o.data,
                 "Data set (detection/ego, detection/<agent>, label/, seqmap.txt)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--preset", o.preset, "Tracker preset");
  app.add_option("--batch", o.batch, "Frames per batch")->check(CLI::Range(1, 1024));
  app.add_option("--window", o.window, "Batches in flight in the throughput phases")
      ->check(CLI::Range(1, 256));
  app.add_option("--repeat", o.repeat, "Runs of the data set per client, configuration and cycle")
      ->check(CLI::Range(1, 100000));
  app.add_option("--cycles", o.cycles, "Cycles of every measurement (server RSS after each)")
      ->check(CLI::Range(2, 10000));
  app.add_option("--clients", o.clients, "Clients of the multi-client phases")
      ->check(CLI::Range(1, 24));
  app.add_option("--workers", o.workers, "cdkf-server --workers")->check(CLI::Range(1, 64));
  app.add_option("--domain", o.domain, "DDS domain id");
  app.add_option("--dds-config", o.dds_config, "Cyclone DDS XML configuration (default: loopback)");
  app.add_option("--server", o.server, "cdkf-server binary");
  app.add_option("--json", o.json_path, "Write every figure as JSON to this file");
  app.add_flag("--keep", o.keep, "Keep the temp folder (databases, logs)");
  app.add_flag("--dds-only", o.dds_only, "Measure only the DDS echo configurations");
  app.add_flag("--echo", o.echo, "Internal: run as the DDS echo peer");
  app.add_option("--partition", o.partition, "Internal: the echo peer's partition");
  CLI11_PARSE(app, argc, argv);
  if (o.echo) return cdkf::bench::RunEcho(o);
  return cdkf::bench::Main(o);
}
