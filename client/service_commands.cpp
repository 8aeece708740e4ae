// cdkf submit / runs / summary / status: the client side of cdkf-server (Cyclone DDS).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <thread>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/dataset/text_fields.h"
#include "cdkf/eval/tracking_eval.h"
#include "cdkf/protocol/wire_frames.h"
#include "cdkf/version.h"
#include "commands.h"
#include "credentials.h"
#include "iso_time.h"
#include "printable.h"
#include "progress.h"
#include "rpc.h"
#include "service_util.h"
#include "source_commit.h"

namespace cdkf::client {

namespace {

using nlohmann::json;

}  // namespace

void AddServiceOptions(CLI::App* cmd, ConnectionArgs& a) {
  cmd->add_option("--credentials", a.credential_dir,
                  "Folder of the run credentials this client keeps (default: $CDKF_CREDENTIALS, "
                  "else $XDG_STATE_HOME/cdkf/credentials, else ~/.local/state/cdkf/credentials)");
  AddDdsOptions(cmd, a);
  cmd->add_flag("--json", a.json, "Print JSON instead of a table");
}

int FetchSummary(Session& session, int64_t run, const char* cmd, json* summary, std::ostream& err) {
  protocol::SummaryReply reply;
  const int code = Ask(session, protocol::SummaryRequest{run}, cmd, &reply, err);
  if (code == kExitOk) *summary = ReplyJson(reply);
  return code;
}

void RegisterService(CLI::App& app, ServiceArgs& a, int& exit_code) {
  CLI::App* submit = app.add_subcommand("submit", "Stream a data set to cdkf-server as a new run");
  submit->add_option("--det", a.det, "Agent detections NAME=DIR (repeatable; ego first)")
      ->required();
  submit->add_option("--labels", a.labels, "Ground-truth label folder (scores the run)");
  submit->add_option("--seqmap", a.seqmap, "Seqmap file")->required()->check(CLI::ExistingFile);
  submit->add_option("--preset", a.preset, PresetHelp())
      ->check(CLI::IsMember(dataset::PresetNames()));
  submit->add_option("--config", a.config, "JSON tracker configuration file")
      ->check(CLI::ExistingFile);
  submit->add_option("--name", a.name, "Run name (required unless --resume)");
  submit->add_option("--agent-delay", a.agent_delay,
                     "NAME=FRAMES: send that agent's boxes FRAMES frames late, each with its age, "
                     "as cdkf track --agent-delay (repeatable; not the ego)");
  submit->add_option("--agent-latency", a.agent_latency,
                     "NAME=MEAN_MS[:JITTER_MS]: a random latency per capture, as cdkf track "
                     "--agent-latency (repeatable; not the ego)");
  submit->add_option("--latency-seed", a.latency_seed, "Seed of the --agent-latency draws");
  submit
      ->add_option("--resume", a.resume_run,
                   "Continue this interrupted or failed run from its last committed frame "
                   "(give the same --det/--labels/--seqmap; the run keeps its configuration)")
      ->check(CLI::PositiveNumber);
  submit->add_option("--batch", a.batch_frames, "Frames per batch")->check(CLI::Range(1, 4096));
  submit
      ->add_option("--failover", a.failover_s,
                   "Seconds to look for another server to continue the run on when its server "
                   "stops answering (servers sharing a database: cdkf-server --shared)")
      ->check(CLI::Range(0, 3600));
  submit->add_option("--window", a.window, "Batches in flight")->check(CLI::Range(1, 256));
  submit->add_option("--tag", a.tags,
                     "Tag the run KEY=VALUE (repeatable; cdkf runs --tag finds it, cdkf tag "
                     "changes it)");
  submit->add_option("--note", a.note, "A note on the run (cdkf show prints it)");
  AddServiceOptions(submit, a);
  submit->callback([&] { exit_code = RunSubmit(a, std::cout, std::cerr); });

  CLI::App* abort = app.add_subcommand(
      "abort", "Abort a run in progress (one this user began: its credential is kept locally)");
  abort->add_option("run", a.run_id, "Run id")->required()->check(CLI::PositiveNumber);
  abort->add_option("--reason", a.reason, "Why (stored as the run's evaluation)");
  AddServiceOptions(abort, a);
  abort->callback([&] { exit_code = RunAbort(a, std::cout, std::cerr); });

  CLI::App* status = app.add_subcommand(
      "status", "Is cdkf-server up; its version, runs in progress and time per stage of a batch");
  AddServiceOptions(status, a);
  status->callback([&] { exit_code = RunStatus(a, std::cout, std::cerr); });
  RegisterHistory(app, a, exit_code);
}

namespace {

// What a submit streams, read and checked before anything is sent.
struct Submission {
  std::vector<protocol::AgentSource> agents;  // as the run records them
  std::string config_text;                    // --config's file, "" without one
  std::map<std::string, std::string> tags;
  std::vector<transport::Frame> frames;  // the whole data set, in order
};

// Where the stream of a run starts: a new run from its first frame, or a resumed one after its
// committed frames.
struct RunStart {
  int64_t run = 0;
  int64_t skip = 0;  // frames committed before
  int64_t first_batch = 0;
  std::string credential;
};

// What --resume cannot change: "" when the options keep to it, else the message.
std::string ResumeOptionsError(const ServiceArgs& a) {
  if (a.resume_run != 0 && (!a.tags.empty() || !a.note.empty())) {
    return "--tag and --note cannot be given with --resume (cdkf tag changes a run's tags and "
           "note)";
  }
  if (a.resume_run != 0 && !a.config.empty()) {
    return "--config cannot be given with --resume (the run keeps its configuration)";
  }
  return "";
}

// Warns of a sequence without a single detection: a wrong --det folder or seqmap looks like that.
void WarnSequencesWithoutDetections(const std::vector<transport::Frame>& frames,
                                    std::ostream& err) {
  std::map<std::string, size_t> detections;
  for (const transport::Frame& f : frames) {
    size_t& n = detections[f.sequence];
    for (const transport::AgentFrame& ag : f.agents) n += ag.detections.size();
  }
  for (const auto& [sequence, n] : detections) {
    if (n == 0) {
      err << "cdkf submit: warning: sequence " << Printable(sequence)
          << " has no detections in any --det folder (is the folder or the seqmap right?)\n";
    }
  }
}

// Reads what a submit sends besides its frames (the configuration, the tags) and checks the
// options: bad input is reported before anything is sent. The message of what is wrong, or "".
std::string ReadSubmitOptions(const ServiceArgs& a, Submission* s) {
  if (!a.config.empty()) {
    auto lines = dataset::ReadLines(a.config);
    if (!lines.ok()) return lines.status().message();
    for (const auto& l : *lines) s->config_text += l + "\n";
  }
  if (a.resume_run == 0 && a.name.empty()) {
    return "--name is required (or --resume RUN to continue a run)";
  }
  Result<std::map<std::string, std::string>> tags = ParseTagAssignments(a.tags);
  if (!tags.ok()) return tags.status().message();
  s->tags = std::move(*tags);
  if (Status note = storage::ValidateNote(a.note, "--note"); !note.ok()) return note.message();
  return ResumeOptionsError(a);
}

// Reads everything a submit sends (the agents, the configuration, the frames) and checks the
// options first: bad input is reported before anything is sent. nullopt after printing why.
std::optional<Submission> ReadSubmission(const ServiceArgs& a, std::ostream& err) {
  const auto fail = [&](const std::string& message) -> std::optional<Submission> {
    err << "cdkf submit: " << message << "\n";
    return std::nullopt;
  };
  Submission s;
  Result<std::vector<AgentInput>> agents = ParseAgents(a.det);
  if (!agents.ok()) return fail(agents.status().message());
  s.agents = AgentSources(*agents);
  std::vector<protocol::WireAgent> wire_agents;
  for (const AgentInput& ag : *agents) wire_agents.push_back({ag.name, ag.dir});
  auto seqmap = dataset::ReadSeqmap(a.seqmap);
  if (!seqmap.ok()) return fail(seqmap.status().message());
  if (std::string why = ReadSubmitOptions(a, &s); !why.empty()) return fail(why);
  std::vector<std::string> names;
  for (const AgentInput& ag : *agents) names.push_back(ag.name);
  Result<std::vector<dataset::AgentDelay>> delays =
      dataset::ParseAgentLinks(a.agent_delay, a.agent_latency, names);
  if (!delays.ok()) return fail(delays.status().message());
  Result<std::vector<transport::Frame>> frames =
      protocol::BuildWireFrames(wire_agents, *seqmap, a.labels, *delays, a.latency_seed);
  if (!frames.ok()) return fail(frames.status().message());
  s.frames = std::move(frames).value();
  WarnSequencesWithoutDetections(s.frames, err);
  return s;
}

// Resumes run --resume: the server rebuilds the run's tracker from the frames it committed and
// says where to go on, which must be where the data given continues. This process is not the
// run's owner: it shows the credential the first submit kept. nullopt after printing why (*code
// is the exit code).
std::optional<RunStart> ResumeSubmittedRun(Session& session, const ServiceArgs& a,
                                           const std::vector<transport::Frame>& frames,
                                           std::ostream& err, int* code) {
  RunStart start;
  start.credential = LoadCredential(a, a.resume_run);
  Result<protocol::ResumeReply> p =
      session.Ask(protocol::ResumeRequest{a.resume_run, start.credential});
  if (!p.ok()) {
    if (start.credential.empty() &&
        p.status().message().find("belongs to another client") != std::string::npos) {
      err << "cdkf submit: no credential of run " << a.resume_run << " in " << CredentialDir(a)
          << " (was it begun by another user or machine?)\n";
    }
    *code = Fail(err, "submit", p.status());
    return std::nullopt;
  }
  start.run = a.resume_run;
  start.skip = p->frames;
  start.first_batch = p->next_batch;
  const int64_t total = static_cast<int64_t>(frames.size());
  const int64_t skip = start.skip;
  if (skip > total || (skip > 0 && (frames[skip - 1].sequence != p->sequence ||
                                    frames[skip - 1].frame != p->frame))) {
    err << "cdkf submit: the data given does not continue run " << start.run
        << ": its last committed "
        << "frame (number " << skip << ") is " << p->sequence << "/" << p->frame
        << ", but the data's frame number " << skip << " is "
        << (skip > total ? std::string("past its end (") + std::to_string(total) + " frames)"
                         : frames[skip - 1].sequence + "/" + std::to_string(frames[skip - 1].frame))
        << "; give the same --det, --labels and --seqmap as the interrupted submit\n";
    *code = kExitUsage;
    return std::nullopt;
  }
  err << "cdkf submit: resuming run " << start.run << " after " << skip << " committed frames ("
      << (skip > 0 ? p->sequence + "/" + std::to_string(p->frame) : std::string("none"))
      << "), from batch " << start.first_batch << "\n";
  return start;
}

// Begins a new run of the submission and keeps its credential (for --resume, abort, tag and
// delete by a later process). nullopt after printing why (*code is the exit code).
std::optional<RunStart> BeginSubmittedRun(Session& session, const ServiceArgs& a,
                                          const Submission& s, std::ostream& err, int* code) {
  protocol::BeginRunRequest begin;
  begin.name = a.name;
  // A run of a configuration file is listed under "config:<file name>" (runs --preset finds it).
  begin.preset =
      a.config.empty() ? a.preset : "config:" + std::filesystem::path(a.config).filename().string();
  begin.dataset = a.seqmap;
  begin.protocol = "3d";
  begin.config = s.config_text;
  begin.tags = s.tags;
  begin.note = a.note;
  begin.client_version = kBuild;
  begin.source_commit = SourceCommit();
  begin.agents = s.agents;
  Result<protocol::BeginRunReply> begun = BeginRunOnce(session, begin);
  if (!begun.ok()) {
    *code = Fail(err, "submit", begun.status());
    return std::nullopt;
  }
  RunStart start;
  start.run = begun->run_id;
  start.credential = begun->credential;
  if (!start.credential.empty()) {
    if (Status saved = SaveCredential(a, start.run, start.credential); !saved.ok()) {
      err << "cdkf submit: warning: " << saved.message() << " (without it, run " << start.run
          << " can be resumed or aborted only by this process)\n";
    }
  }
  return start;
}

// SIGINT / SIGTERM stop the stream while this lives; the run stays open and the message says
// what to do.
std::atomic<bool> submit_interrupted{false};
class InterruptGuard {
 public:
  explicit InterruptGuard(Session& session) : session_(session) {
    submit_interrupted = false;
    old_int_ = std::signal(SIGINT, OnSignal);
    old_term_ = std::signal(SIGTERM, OnSignal);
    session_.SetCancel(&submit_interrupted);
  }
  // Ends the interruption of the stream (before the run is ended).
  void Release() {
    if (released_) return;
    released_ = true;
    session_.SetCancel(nullptr);
    std::signal(SIGINT, old_int_);
    std::signal(SIGTERM, old_term_);
  }
  ~InterruptGuard() { Release(); }
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;

 private:
  static void OnSignal(int) { submit_interrupted = true; }
  Session& session_;
  void (*old_int_)(int) = nullptr;
  void (*old_term_)(int) = nullptr;
  bool released_ = false;
};

// The stream of a run's frames to its server, and its failover: when no server answers for the
// run (its server died) where several servers share the database (cdkf-server --shared),
// another one takes the run over once its lease runs out; it is resumed there and goes on from
// its last committed frame. A server alone comes back only after a restart: one that announced
// no --shared and left DDS discovery without a successor on its database is not waited for
// (Session::GoneServer); one still there that stopped answering is waited for up to --failover
// seconds like any lost server. At most three failovers.
class RunStream {
 public:
  RunStream(Session& session, const ServiceArgs& a, const RunStart& start,
            std::vector<transport::Frame> frames, std::ostream& err)
      : session_(session),
        a_(a),
        run_(start.run),
        credential_(start.credential),
        frames_of_run_(std::move(frames)),
        progress_("cdkf submit run " + std::to_string(run_),
                  static_cast<int64_t>(frames_of_run_.size()), "frames"),
        acked_(start.skip),
        err_(err) {
    progress_.Advance(start.skip);
  }

  // Streams the frames after those committed before `start`, failing over while no server
  // answers. Ends the progress bar.
  Status StreamAll(const RunStart& start) {
    std::vector<transport::Frame> rest(frames_of_run_.begin() + start.skip, frames_of_run_.end());
    Status streamed = session_.Stream(
        protocol::CutIntoBatches(std::move(rest), a_.batch_frames, start.first_batch, run_),
        a_.window, OnAck());
    while (!submit_interrupted && !streamed.ok() && ExitCodeOf(streamed) == kExitNoServer &&
           CanFailOver()) {
      streamed = FailOver(streamed);
    }
    progress_.Finish();
    return streamed;
  }

  // Whether another failover may be tried: fewer than three so far and the server not gone.
  bool CanFailOver() { return failovers_ < 3 && !ServerGone(); }

  // Resumes the run on another server (for up to --failover seconds) and streams the frames
  // after its last committed one there.
  Status FailOver(const Status& why) {
    ++failovers_;
    err_ << "cdkf submit: no server answers for run " << run_ << " (" << why.message()
         << "); trying to continue it on another server for up to " << a_.failover_s << " s\n";
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(a_.failover_s);
    Result<protocol::ResumeReply> p =
        Status::IoError("no server resumed run " + std::to_string(run_) + " in time");
    while (!submit_interrupted && std::chrono::steady_clock::now() < give_up) {
      p = session_.Ask(protocol::ResumeRequest{run_, credential_});
      if (p.ok() || ExitCodeOf(p.status()) != kExitNoServer || ServerGone()) break;
      std::this_thread::sleep_for(std::chrono::seconds(1));
    }
    if (!p.ok()) return p.status();
    err_ << "cdkf submit: run " << run_ << " continues after " << p->frames
         << " committed frames, from batch " << p->next_batch << "\n";
    const size_t committed = static_cast<size_t>(
        std::clamp<int64_t>(p->frames, 0, static_cast<int64_t>(frames_of_run_.size())));
    std::vector<transport::Frame> rest(frames_of_run_.begin() + committed, frames_of_run_.end());
    return session_.Stream(
        protocol::CutIntoBatches(std::move(rest), a_.batch_frames, p->next_batch, run_), a_.window,
        OnAck());
  }

  // The run's lone server (no --shared) when it left; nullopt otherwise.
  const std::optional<protocol::ServerAnnouncement>& gone() const { return gone_; }
  int64_t acked() const { return acked_; }
  int64_t total() const { return static_cast<int64_t>(frames_of_run_.size()); }

 private:
  bool ServerGone() {
    if (!gone_) gone_ = session_.GoneServer();
    return gone_.has_value();
  }
  std::function<void(const protocol::BatchAck&, size_t)> OnAck() {
    return [this](const protocol::BatchAck& ack, size_t in_flight) {
      acked_ = std::max<int64_t>(acked_, ack.frames);
      progress_.SetDetail(std::to_string(in_flight) + " batches in flight");
      progress_.Advance(acked_ - progress_.done());
    };
  }

  Session& session_;
  const ServiceArgs& a_;
  const int64_t run_;
  const std::string credential_;
  const std::vector<transport::Frame> frames_of_run_;  // whole: a failover resends from any frame
  Progress progress_;
  int64_t acked_;
  int failovers_ = 0;
  std::optional<protocol::ServerAnnouncement> gone_;
  std::ostream& err_;
};

// What to do with a run still open: continue it with --resume or abort it.
std::string StillOpen(int64_t run, const RunStream& stream) {
  return "run " + std::to_string(run) + " is still open with " + std::to_string(stream.acked()) +
         " of " + std::to_string(stream.total()) +
         " frames committed: continue it with `cdkf submit --resume " + std::to_string(run) +
         "` and the same --det, --labels and --seqmap, or abort it with " + "`cdkf abort " +
         std::to_string(run) + "`";
}

// Its lone server (no --shared) left: nothing to fail over to until it is started again.
void SayServerGone(int64_t run, const RunStream& stream, std::ostream& err) {
  err << "cdkf submit: its server (" << stream.gone()->Describe()
      << ") is gone and shares its database with no other server (no --shared): start it "
         "again, then continue the run: "
      << StillOpen(run, stream) << "\n";
}

// The exit code of a stream that failed, after saying what became of the run: without a server
// it stays open; a run the server failed (a commit it could not store, e.g. a full disk) is
// resumed once the cause is gone, so it stays open too; a refused batch means the data is wrong,
// so the run cannot complete and is aborted rather than left holding a slot until the server
// abandons it.
int ReportStreamFailure(Session& session, const ServiceArgs& a, const RunStart& start,
                        const RunStream& stream, const Status& streamed, std::ostream& err) {
  const int64_t run = start.run;
  const int exit = Fail(err, "submit", streamed);
  if (exit == kExitNoServer) {
    if (stream.gone()) {
      SayServerGone(run, stream, err);
      return exit;
    }
    err << "cdkf submit: " << StillOpen(run, stream) << "\n";
    return exit;
  }
  if (Result<protocol::SummaryReply> st = session.Ask(protocol::SummaryRequest{run});
      st.ok() && st->run.status == storage::RunStatus::kFailed) {
    err << "cdkf submit: the server failed run " << run << "; " << StillOpen(run, stream) << "\n";
    return exit;
  }
  protocol::AbortRequest abort{run, "cdkf submit gave up: " + streamed.message().substr(0, 200),
                               start.credential};
  if (Result<protocol::AbortReply> aborted = session.Ask(abort); aborted.ok()) {
    err << "cdkf submit: run " << run << " aborted (a batch was refused; fix the data and "
        << "submit it again)\n";
    ForgetCredential(a, run);
  } else {
    err << "cdkf submit: aborting run " << run << " failed too: " << aborted.status().message()
        << "; " << StillOpen(run, stream) << "\n";
  }
  return exit;
}

// Ends the run. The evaluation can outlast --timeout (V2V4Real's train split: 0.4 s; the server
// allows --max-eval-seconds): wait for it while the run's summary shows it still ending.
Result<protocol::EndRunReply> EndRun(Session& session, const RunStart& start, std::ostream& err) {
  const int64_t run = start.run;
  std::optional<protocol::EndRunReply> finished;  // the summary says complete: its reply lost
  Result<protocol::EndRunReply> r = session.AskAwaiting(
      protocol::EndRunRequest{run, start.credential}, protocol::SummaryRequest{run},
      [&](const protocol::SummaryReply& s) -> Status {
        switch (s.run.status) {
          case storage::RunStatus::kRunning:
            return Status::Ok();
          case storage::RunStatus::kComplete:
            finished = protocol::EndRunReply{s.evaluation_json, s.run.frames};
            return Status::Internal("complete");
          default:
            return Status::NotFound("run " + std::to_string(run) + " is " +
                                    std::string(storage::RunStatusName(s.run.status)) +
                                    " while its evaluation was awaited");
        }
      },
      [&](double waited) {
        err << "cdkf submit: waiting for the evaluation of run " << run << " ("
            << static_cast<int>(waited) << " s)\n";
      });
  if (!r.ok() && finished) return *finished;
  return r;
}

// Ends the run, failing over when its server died after the last acknowledgement: no answer,
// or, once its lease ran out, "not in progress" from the server asked. The run is resumed
// elsewhere (nothing is resent) and ended there.
Result<protocol::EndRunReply> EndRunWithFailover(Session& session, const RunStart& start,
                                                 RunStream& stream, std::ostream& err) {
  Result<protocol::EndRunReply> ended = EndRun(session, start, err);
  while (!ended.ok() && stream.CanFailOver() &&
         (ExitCodeOf(ended.status()) == kExitNoServer ||
          ended.status().code() == Status::Code::kNotFound)) {
    if (Status resumed = stream.FailOver(ended.status()); !resumed.ok()) return resumed;
    ended = EndRun(session, start, err);
  }
  return ended;
}

// Prints the run completed and its evaluation: a line and the metrics table, or with --json
// the run as cdkf summary --json has it and its evaluation (schema/json/submit.schema.json).
void PrintSubmitted(Session& session, const ServiceArgs& a, int64_t run, int64_t acked,
                    const protocol::EndRunReply& ended, std::ostream& out) {
  const json evaluation = json::parse(ended.evaluation_json);
  if (a.json) {
    json run_json = {{"id", run}, {"frames", acked}};
    if (Result<protocol::SummaryReply> s = session.Ask(protocol::SummaryRequest{run}); s.ok()) {
      run_json = ReplyJson(*s)["run"];
    }
    out << json{{"run", run_json}, {"evaluation", evaluation}}.dump() << "\n";
    return;
  }
  out << "cdkf submit: run " << run;
  if (!a.name.empty()) out << " '" << Printable(a.name) << "'";
  out << " complete, " << acked << " frames\n";
  PrintEvaluation(evaluation, false, false, out);
}

}  // namespace

namespace {

// Begins the run of `submission` (or resumes --resume), streams its frames with failover, ends it
// and prints its evaluation.
int SubmitRun(const ServiceArgs& a, Submission submission, std::ostream& out, std::ostream& err) {
  int code = 0;
  std::shared_ptr<Session> session = Connect(a, err, "submit", &code);
  if (!session) return code;
  const std::optional<RunStart> start =
      a.resume_run != 0 ? ResumeSubmittedRun(*session, a, submission.frames, err, &code)
                        : BeginSubmittedRun(*session, a, submission, err, &code);
  if (!start) return code;
  RunStream stream(*session, a, *start, std::move(submission.frames), err);
  InterruptGuard interrupt(*session);
  const Status streamed = stream.StreamAll(*start);
  interrupt.Release();
  if (submit_interrupted) {
    err << "cdkf submit: interrupted; " << StillOpen(start->run, stream) << "\n";
    return 130;
  }
  if (!streamed.ok()) return ReportStreamFailure(*session, a, *start, stream, streamed, err);
  Result<protocol::EndRunReply> ended = EndRunWithFailover(*session, *start, stream, err);
  if (!ended.ok()) {
    const int exit = Fail(err, "submit", ended.status());
    if (stream.gone()) SayServerGone(start->run, stream, err);
    return exit;
  }
  // The credential stays: `cdkf tag` and `cdkf delete` of the run present it (cdkf delete
  // forgets it).
  PrintSubmitted(*session, a, start->run, stream.acked(), *ended, out);
  return kExitOk;
}

}  // namespace

// Reads the inputs and submits them.
int RunSubmit(const ServiceArgs& a, std::ostream& out, std::ostream& err) {
  std::optional<Submission> submission = ReadSubmission(a, err);
  if (!submission) return kExitUsage;
  return SubmitRun(a, std::move(*submission), out, err);
}

int RunSubmitData(const ServiceArgs& a, SubmitData data, std::ostream& out, std::ostream& err) {
  Submission s;
  if (std::string why = ReadSubmitOptions(a, &s); !why.empty()) {
    err << "cdkf submit: " << why << "\n";
    return kExitUsage;
  }
  if (data.agents.empty()) {
    err << "cdkf submit: no agents: the ego's detections at least are needed\n";
    return kExitUsage;
  }
  s.agents = std::move(data.agents);
  s.frames = std::move(data.frames);
  WarnSequencesWithoutDetections(s.frames, err);
  return SubmitRun(a, std::move(s), out, err);
}

int RunAbort(const ServiceArgs& a, std::ostream& out, std::ostream& err) {
  int code = 0;
  std::shared_ptr<Session> session = Connect(a, err, "abort", &code);
  if (!session) return code;
  const std::string credential = LoadCredential(a, a.run_id);
  protocol::AbortReply reply;
  code =
      Ask(*session, protocol::AbortRequest{a.run_id, a.reason, credential}, "abort", &reply, err);
  if (code != kExitOk) return code;
  ForgetCredential(a, a.run_id);
  out << "cdkf abort: run " << a.run_id << " aborted\n";
  return kExitOk;
}

int RunStatus(const ServiceArgs& a, std::ostream& out, std::ostream& err) {
  int code = 0;
  std::shared_ptr<Session> session = Connect(a, err, "status", &code);
  if (!session) return code;
  protocol::StatusReply reply;
  code = Ask(*session, protocol::StatusRequest{}, "status", &reply, err);
  if (code != kExitOk) {
    // A script asks whether the server is up: it gets an answer on stdout either way.
    if (a.json) {
      out << json{{"up", false},
                  {"error", code == kExitNoServer ? "no cdkf-server answered" : "error reply"}}
                 .dump()
          << "\n";
    }
    return code;
  }
  const json j = ReplyJson(reply);
  if (a.json) {
    // schema/json/status.schema.json: every duration in ms, named so; a histogram bucket as its
    // upper bound in ms (null: the overflow bucket) and its count.
    json stages = json::object();
    for (const auto& [name, h] : reply.stages) {
      json buckets = json::array();
      for (int k = 0; k < protocol::LatencyHistogram::kBuckets; ++k) {
        const uint64_t n = h.counts[static_cast<size_t>(k)];
        if (n == 0) continue;
        const double upper = protocol::LatencyHistogram::UpperBoundUs(k);
        buckets.push_back(
            {{"upper_ms", std::isfinite(upper) ? json(upper / 1000.0) : json(nullptr)},
             {"count", n}});
      }
      stages[name] = {{"count", h.count},
                      {"mean_ms", h.MeanMs()},
                      {"p50_ms", h.QuantileMs(0.5)},
                      {"p90_ms", h.QuantileMs(0.9)},
                      {"p99_ms", h.QuantileMs(0.99)},
                      {"max_ms", h.max_us / 1000.0},
                      {"buckets", buckets}};
    }
    out << json{{"up", true},
                {"version", reply.version},
                {"wire_version", j.value("wire_version", 0)},
                {"workers", reply.workers},
                {"active_runs", reply.active_runs},
                {"stages", stages}}
               .dump()
        << "\n";
    return kExitOk;
  }
  out << "cdkf-server " << j.value("version", std::string("?")) << " is up; runs in progress: "
      << (j.contains("active_runs") ? j["active_runs"].dump() : std::string("?")) << "\n";
  if (j.contains("stages") && j["stages"].is_object()) {  // servers before stage timing: none
    out << "Time per stage since the server started (a quantile is its histogram bucket's bound, "
           "at most 19 % above it):\n";
    char line[160];
    std::snprintf(line, sizeof(line), "  %-13s %9s %10s %10s %10s %10s %10s\n", "stage", "count",
                  "mean [ms]", "p50 [ms]", "p90 [ms]", "p99 [ms]", "max [ms]");
    out << line;
    auto ms = [](const json& h, const char* k) {
      return h.contains(k) && h[k].is_number() ? h[k].get<double>() : 0.0;
    };
    // In the order a batch passes them, then the EndRun's; stages of a newer server after them.
    std::vector<std::string> order = {"queue", "track",    "commit_queue", "commit",
                                      "batch", "evaluate", "end_run"};
    for (const auto& [name, h] : j["stages"].items())
      if (std::find(order.begin(), order.end(), name) == order.end()) order.push_back(name);
    for (const std::string& name : order) {
      if (!j["stages"].contains(name) || !j["stages"][name].is_object()) continue;
      const json& h = j["stages"][name];
      std::snprintf(line, sizeof(line), "  %-13s %9lld %10.3f %10.3f %10.3f %10.3f %10.3f\n",
                    name.c_str(), static_cast<long long>(h.value("count", int64_t{0})),
                    ms(h, "mean_ms"), ms(h, "p50_ms"), ms(h, "p90_ms"), ms(h, "p99_ms"),
                    ms(h, "max_ms"));
      out << line;
    }
  }
  return kExitOk;
}

void AddDdsOptions(CLI::App* cmd, ConnectionArgs& a) {
  cmd->add_option("--dds-config", a.dds_config,
                  "Cyclone DDS XML configuration (default: loopback)");
  cmd->add_option("--domain", a.domain, "DDS domain id");
  if (const char* env = std::getenv("CDKF_PARTITION"); env != nullptr && *env != '\0') {
    a.partition = env;
  }
  cmd->add_option("--partition", a.partition,
                  "DDS partition (default: $CDKF_PARTITION, else cdkf)");
  if (const char* env = std::getenv("CDKF_IDENTITY"); env != nullptr) a.identity = env;
  cmd->add_option("--identity", a.identity,
                  "This client's identity (default: $CDKF_IDENTITY): it joins the partition "
                  "PARTITION/IDENTITY of a server with --client-partitions; under DDS Security the "
                  "name of its grant");
  cmd->add_option("--timeout", a.timeout_ms, "Milliseconds to wait for the server")
      ->check(CLI::Range(1, 600000));
}

Result<protocol::BeginRunReply> BeginRunOnce(Session& session, protocol::BeginRunRequest begin) {
  if (begin.request_key.empty()) {
    std::random_device random;
    char key[33];
    std::snprintf(key, sizeof key, "%08x%08x%08x%08x", random(), random(), random(), random());
    begin.request_key = key;
  }
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::minutes(1);
  bool resent = false;
  for (;;) {
    Result<protocol::BeginRunReply> begun = session.Ask(begin);
    if (begun.ok()) return begun;
    const Status& why = begun.status();
    if (why.code() == Status::Code::kIoError && !resent) {
      resent = true;  // the reply may have been lost: the same key gets the same run
      continue;
    }
    const size_t at = why.message().rfind("retry in ");
    const double wait_s = at == std::string::npos ? -1 : std::atof(why.message().c_str() + at + 9);
    if (why.code() != Status::Code::kInvalidArgument || wait_s <= 0 ||
        std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s) > give_up) {
      return begun;
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(wait_s));
  }
}

transport::DdsConfig DdsConfigOf(const ConnectionArgs& a) {
  transport::DdsConfig c;
  c.config_path = a.dds_config;
  c.domain = a.domain;
  c.partition =
      a.identity.empty() ? a.partition : transport::ClientPartition(a.partition, a.identity);
  return c;
}

std::shared_ptr<Session> Connect(const ConnectionArgs& a, std::ostream& err, const char* cmd,
                                 int* code) {
  if (a.session) return a.session;
  if (!a.identity.empty()) {
    if (Status s = transport::CheckIdentityName(a.identity, "--identity"); !s.ok()) {
      err << "cdkf " << cmd << ": " << s.message() << "\n";
      *code = kExitUsage;
      return nullptr;
    }
  }
  auto s = Session::Create(DdsConfigOf(a), std::chrono::milliseconds(a.timeout_ms), 2);
  if (!s.ok()) {
    err << "cdkf " << cmd << ": " << s.status().message();
    if (s.status().message().find("Not Allowed By Security") != std::string::npos) {
      err << " (under DDS Security a client may use only the partition of its grant: with "
             "scripts/gen-dds-security.sh's grants, --identity NAME for the NAME of its "
             "certificate)";
    }
    err << "\n";
    *code = kExitUsage;
    return nullptr;
  }
  return std::move(*s);
}

}  // namespace cdkf::client
