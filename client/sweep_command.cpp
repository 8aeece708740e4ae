// cdkf sweep: one run per configuration of a parameter grid, submitted to cdkf-server a few at a
// time, and the table of their evaluations once all are done (the everyday reason a lab runs a
// shared service). The grid file:
//
//   {"preset": "cdkf", "grid": {"tracker.min_hits": [1, 2], "clustering.eps_m": [1.0, 1.5]}}
//
// Each run's configuration is the preset's full configuration with one value per grid key set
// (a dotted path into the configuration JSON, dataset/config.h); every configuration is checked
// here, before anything is sent.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <sstream>
#include <thread>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/dataset/config.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/protocol/wire_frames.h"
#include "cdkf/storage/run_store.h"
#include "cdkf/version.h"
#include "commands.h"
#include "config_grid.h"
#include "credentials.h"
#include "printable.h"
#include "service_util.h"
#include "source_commit.h"
#include "table.h"

namespace cdkf::client {

namespace {

using nlohmann::json;

struct Outcome {
  int64_t run = 0;
  json evaluation;  // null on failure
  std::string error;
};

// Begins, streams and ends one run; its credential is kept like cdkf submit's, so that this
// user's `cdkf tag` and `cdkf delete` of the sweep's runs work from another process.
Outcome SubmitOne(Session& session, const protocol::BeginRunRequest& begin,
                  std::vector<transport::Frame> frames, const ServiceArgs& a, std::ostream& err,
                  std::mutex* err_mu) {
  Outcome o;
  Result<protocol::BeginRunReply> begun = BeginRunOnce(session, begin);
  if (!begun.ok()) return {0, nullptr, begun.status().message()};
  o.run = begun->run_id;
  if (!begun->credential.empty()) {
    if (Status saved = SaveCredential(a, o.run, begun->credential); !saved.ok()) {
      std::lock_guard<std::mutex> l(*err_mu);
      err << "cdkf sweep: warning: " << saved.message() << " (run " << o.run
          << " can be tagged or deleted only by this process)\n";
    }
  }
  const Status streamed =
      session.Stream(protocol::CutIntoBatches(std::move(frames), a.batch_frames, 0, o.run),
                     a.window, [](const protocol::BatchAck&, size_t) {});
  if (!streamed.ok()) {
    (void)session.Ask(protocol::AbortRequest{
        o.run, "cdkf sweep gave up: " + streamed.message().substr(0, 200), begun->credential});
    o.error = streamed.message();
    return o;
  }
  Result<protocol::EndRunReply> ended =
      session.Ask(protocol::EndRunRequest{o.run, begun->credential});
  if (!ended.ok()) {
    o.error = ended.status().message();
    return o;
  }
  o.evaluation = dataset::ParseJsonOrDiscarded(ended->evaluation_json);
  return o;
}

// The metrics of `protocol` in a run's evaluation document; null when it has none (a run that
// failed, or was not evaluated). Never adds to the document.
const json& MetricsOf(const json& evaluation, const std::string& protocol) {
  static const json kNone;
  if (!evaluation.is_object()) return kNone;
  const auto overall = evaluation.find("overall");
  if (overall == evaluation.end() || !overall->is_object()) return kNone;
  const auto m = overall->find(protocol);
  return m == overall->end() ? kNone : *m;
}

std::string Number(const json& m, const char* key) {
  if (!m.is_object() || !m.contains(key) || !m[key].is_number()) return "n/a";
  char buf[32];
  std::snprintf(buf, sizeof buf, m[key].is_number_integer() ? "%.0f" : "%.2f",
                m[key].get<double>());
  return buf;
}

// The tags of every run of a sweep: the user's --tag, and the group: "sweep" (the sweep's
// --name), "sweep.id" (random, one per sweep: two sweeps of one name stay apart) and
// "sweep.base" (the grid's preset). `cdkf runs --tag sweep.id=ID` lists the group.
Result<std::map<std::string, std::string>> SweepTags(const SweepArgs& s, const std::string& id,
                                                     const std::string& base) {
  CDKF_ASSIGN_OR_RETURN(auto tags, ParseTagAssignments(s.service.tags));
  for (const char* key : {"sweep", "sweep.id", "sweep.base", "sweep.point"}) {
    if (tags.count(key)) {
      return Status::InvalidArgument(std::string("--tag ") + key +
                                     ": cdkf sweep sets this tag itself (the run's group)");
    }
  }
  tags["sweep"] = s.service.name;
  tags["sweep.id"] = id;
  tags["sweep.base"] = base;
  return tags;
}

std::string NewSweepId() {
  std::random_device rd;
  char id[24];
  std::snprintf(id, sizeof id, "%08x%08x", rd(), rd());
  return id;
}

// What a sweep submits, read and checked before anything is sent.
struct SweepInputs {
  std::vector<GridPoint> points;
  std::map<std::string, std::string> tags;  // every run's, with the group's
  std::vector<AgentInput> agents;
  std::vector<transport::Frame> frames;
};

// Reads the grid, the tags, the note and the data. nullopt after printing why.
std::optional<SweepInputs> ReadSweepInputs(const SweepArgs& s, const std::string& sweep_id,
                                           std::ostream& err) {
  const ServiceArgs& a = s.service;
  const auto fail = [&](const std::string& message) -> std::optional<SweepInputs> {
    err << "cdkf sweep: " << message << "\n";
    return std::nullopt;
  };
  SweepInputs in;
  Result<std::vector<GridPoint>> points = ReadGrid(s.grid);
  if (!points.ok()) return fail(points.status().message());
  in.points = std::move(*points);
  Result<std::map<std::string, std::string>> tags =
      SweepTags(s, sweep_id, in.points.front().preset);
  if (!tags.ok()) return fail(tags.status().message());
  in.tags = std::move(*tags);
  if (Status note = storage::ValidateNote(a.note, "--note"); !note.ok()) {
    return fail(note.message());
  }
  if (s.protocol != "3d" && s.protocol != "ab3dmot") {
    return fail("--protocol must be 3d or ab3dmot");
  }
  Result<std::vector<AgentInput>> agents = ParseAgents(a.det);
  if (!agents.ok()) return fail(agents.status().message());
  in.agents = std::move(*agents);
  std::vector<protocol::WireAgent> wire_agents;
  for (const AgentInput& ag : in.agents) wire_agents.push_back({ag.name, ag.dir});
  Result<std::vector<dataset::SeqmapEntry>> seqmap = dataset::ReadSeqmap(a.seqmap);
  if (!seqmap.ok()) return fail(seqmap.status().message());
  Result<std::vector<transport::Frame>> frames =
      protocol::BuildWireFrames(wire_agents, *seqmap, a.labels);
  if (!frames.ok()) return fail(frames.status().message());
  in.frames = std::move(*frames);
  return in;
}

// The BeginRun of grid point `i`: named by the prefix and the point, tagged with the group.
protocol::BeginRunRequest BeginOfPoint(const SweepArgs& s, const SweepInputs& in, size_t i) {
  const ServiceArgs& a = s.service;
  protocol::BeginRunRequest begin;
  begin.name = a.name + " " + in.points[i].label;
  begin.config = in.points[i].config;
  // Listed by the grid file, as cdkf submit --config lists a run of a configuration file.
  begin.preset = "config:" + std::filesystem::path(s.grid).filename().string();
  begin.dataset = a.seqmap;
  begin.protocol = s.protocol;
  begin.tags = in.tags;
  begin.tags["sweep.point"] = in.points[i].label.substr(0, storage::kMaxTagValueBytes);
  begin.note = a.note;
  begin.client_version = kVersion;
  begin.source_commit = SourceCommit();
  begin.agents = AgentSources(in.agents);
  return begin;
}

// Submits every grid point: --parallel sessions take the points in turn (the servers spread
// the runs), each run's outcome said on stderr as it ends. nullopt when a session cannot be
// made (*code is then its exit code).
std::optional<std::vector<Outcome>> SubmitAll(const SweepArgs& s, const SweepInputs& in,
                                              std::ostream& err, int* code) {
  const std::vector<GridPoint>& points = in.points;
  std::vector<Outcome> outcomes(points.size());
  std::atomic<size_t> next{0}, done{0};
  std::mutex print_mu;
  std::vector<std::shared_ptr<Session>> sessions;
  for (int i = 0; i < std::max(1, std::min<int>(s.parallel, points.size())); ++i) {
    std::shared_ptr<Session> session = Connect(s.service, err, "sweep", code);
    if (!session) return std::nullopt;
    sessions.push_back(std::move(session));
  }
  std::vector<std::thread> workers;
  for (std::shared_ptr<Session>& session : sessions) {
    workers.emplace_back([&, session = session.get()] {
      for (size_t i = next++; i < points.size(); i = next++) {
        outcomes[i] =
            SubmitOne(*session, BeginOfPoint(s, in, i), in.frames, s.service, err, &print_mu);
        std::lock_guard<std::mutex> l(print_mu);
        std::string why;
        err << "cdkf sweep: " << ++done << "/" << points.size() << " run " << outcomes[i].run
            << " (" << Printable(points[i].label) << "): "
            << (!outcomes[i].error.empty() ? "failed: " + outcomes[i].error
                : NotEvaluated(outcomes[i].evaluation, &why)
                    ? "not evaluated (" + why + ")"
                    : "sAMOTA " + Number(MetricsOf(outcomes[i].evaluation, s.protocol), "samota"))
            << "\n";
      }
    });
  }
  for (std::thread& t : workers) t.join();
  return outcomes;
}

// The points' order in the results: best first by sAMOTA; failed runs last.
std::vector<size_t> BestFirst(const std::vector<Outcome>& outcomes, const std::string& protocol) {
  std::vector<size_t> order(outcomes.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto samota = [&](size_t i) {
    const json& m = MetricsOf(outcomes[i].evaluation, protocol);
    return m.is_object() && m.contains("samota") && m["samota"].is_number()
               ? m["samota"].get<double>()
               : -1.0;
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t x, size_t y) { return samota(x) > samota(y); });
  return order;
}

// schema/json/sweep.schema.json: best sAMOTA first, failed runs last.
void PrintSweepJson(const SweepArgs& s, const SweepInputs& in, const std::string& sweep_id,
                    const std::vector<Outcome>& outcomes, const std::vector<size_t>& order,
                    std::ostream& out) {
  json rows = json::array();
  for (size_t i : order) {
    json params = json::object();
    for (const auto& [k, v] : in.points[i].values) params[k] = v;
    rows.push_back({{"run", {{"id", outcomes[i].run}}},
                    {"params", params},
                    {"evaluation", outcomes[i].evaluation},
                    {"error", outcomes[i].error.empty() ? json() : json(outcomes[i].error)}});
  }
  out << json{{"protocol", s.protocol},
              {"sweep", {{"id", sweep_id}, {"name", s.service.name}}},
              {"runs", rows}}
             .dump()
      << "\n";
}

// The table every command prints (client/table.h), with the configuration last, and how to
// list the sweep's runs.
void PrintSweepTable(const SweepArgs& s, const SweepInputs& in, const std::string& sweep_id,
                     const std::vector<Outcome>& outcomes, const std::vector<size_t>& order,
                     std::ostream& out) {
  std::vector<Table::Column> columns = {{"run"}};
  for (const Table::Column& c : MetricColumns()) columns.push_back(c);
  columns.push_back({"configuration (protocol " + s.protocol + ")", true});
  Table table(columns);
  for (size_t i : order) {
    const Outcome& o = outcomes[i];
    std::string why;
    std::vector<std::string> cells = {std::to_string(o.run)};
    for (std::string& c : MetricCells(MetricsOf(o.evaluation, s.protocol)))
      cells.push_back(std::move(c));
    cells.push_back(Printable(in.points[i].label) + (!o.error.empty() ? "  (failed)"
                                                     : NotEvaluated(o.evaluation, &why)
                                                         ? "  (not evaluated: no ground truth)"
                                                         : ""));
    table.Add(std::move(cells));
  }
  table.Print(out);
  out << "sweep " << Printable(s.service.name) << " (id " << sweep_id
      << "): cdkf runs --tag sweep.id=" << sweep_id << " lists its runs\n";
}

}  // namespace

// Reads the grid and the data, submits a run per grid point, and prints their evaluations best
// first.
int RunSweep(const SweepArgs& s, std::ostream& out, std::ostream& err) {
  const std::string sweep_id = NewSweepId();
  const std::optional<SweepInputs> in = ReadSweepInputs(s, sweep_id, err);
  if (!in) return kExitUsage;
  int code = kExitOk;
  const std::optional<std::vector<Outcome>> outcomes = SubmitAll(s, *in, err, &code);
  if (!outcomes) return code;
  const std::vector<size_t> order = BestFirst(*outcomes, s.protocol);
  if (s.service.json) {
    PrintSweepJson(s, *in, sweep_id, *outcomes, order, out);
  } else {
    PrintSweepTable(s, *in, sweep_id, *outcomes, order, out);
  }
  int failed = 0;
  for (const Outcome& o : *outcomes) failed += o.error.empty() ? 0 : 1;
  if (failed > 0) {
    err << "cdkf sweep: " << failed << " of " << in->points.size() << " runs failed\n";
    return kExitServerError;
  }
  return kExitOk;
}

void RegisterSweep(CLI::App& app, SweepArgs& s, int& exit_code) {
  CLI::App* cmd = app.add_subcommand(
      "sweep", "Submit one run per configuration of a parameter grid and print their evaluations");
  cmd->add_option("--config-grid", s.grid,
                  "JSON grid: {\"preset\": NAME, \"grid\": {\"section.key\": [values, ...], ...}}")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--det", s.service.det, "Agent detections NAME=DIR (repeatable; ego first)")
      ->required();
  cmd->add_option("--labels", s.service.labels, "Ground-truth label folder")->required();
  cmd->add_option("--seqmap", s.service.seqmap, "Seqmap file")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--name", s.service.name, "Prefix of the runs' names")->required();
  cmd->add_option("--parallel", s.parallel, "Runs submitted at once")->check(CLI::Range(1, 64));
  cmd->add_option("--protocol", s.protocol, "Protocol of the table: 3d or ab3dmot");
  cmd->add_option("--batch", s.service.batch_frames, "Frames per batch")
      ->check(CLI::Range(1, 4096));
  cmd->add_option("--window", s.service.window, "Batches in flight per run")
      ->check(CLI::Range(1, 256));
  cmd->add_flag("--json", s.service.json, "Print JSON instead of a table");
  cmd->add_option("--tag", s.service.tags,
                  "Tag every run KEY=VALUE (repeatable); the runs also carry the group's tags "
                  "sweep (--name), sweep.id, sweep.base (the grid's preset) and sweep.point");
  cmd->add_option("--note", s.service.note, "A note on every run (cdkf show prints it)");
  cmd->add_option("--credentials", s.service.credential_dir,
                  "Folder of the run credentials this client keeps (as cdkf submit's)");
  AddDdsOptions(cmd, s.service);
  cmd->callback([&s, &exit_code]() { exit_code = RunSweep(s, std::cout, std::cerr); });
}

}  // namespace cdkf::client
