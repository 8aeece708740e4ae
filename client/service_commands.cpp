// cdkf submit / runs / summary / status: the client side of cdkf-server (Cyclone DDS).
#include <cstdio>
#include <filesystem>
#include <iostream>

#include <nlohmann/json.hpp>

#include "cdkf/dataset/kitti_io.h"
#include "cdkf/dataset/text_fields.h"
#include "commands.h"
#include "progress.h"
#include "rpc.h"

namespace cdkf::client {

namespace {

using nlohmann::json;

transport::DdsConfig Dds(const ServiceArgs& a) {
  transport::DdsConfig c;
  c.config_path = a.dds_config;
  c.domain = a.domain;
  c.partition = a.partition;
  return c;
}

int Fail(std::ostream& err, const char* cmd, const RpcError& e) {
  err << "cdkf " << cmd << ": " << e.message << "\n";
  return e.exit_code;
}

void AddServiceOptions(CLI::App* cmd, ServiceArgs& a) {
  cmd->add_option("--dds-config", a.dds_config, "Cyclone DDS XML configuration (default: loopback)");
  cmd->add_option("--domain", a.domain, "DDS domain id");
  cmd->add_option("--partition", a.partition, "DDS partition");
  cmd->add_option("--timeout", a.timeout_ms, "Milliseconds to wait for the server")->check(CLI::Range(1, 600000));
  cmd->add_flag("--json", a.json, "Print JSON instead of a table");
}

std::unique_ptr<Session> Connect(const ServiceArgs& a, std::ostream& err, const char* cmd, int* code) {
  auto s = Session::Create(Dds(a), std::chrono::milliseconds(a.timeout_ms), 2);
  if (!s.ok()) {
    err << "cdkf " << cmd << ": " << s.status().message() << "\n";
    *code = kExitUsage;
    return nullptr;
  }
  return std::move(*s);
}

void PrintEvaluation(const json& e, std::ostream& out) {
  out << " protocol  sAMOTA   AMOTA   AMOTP    MOTA    MOTP      MT      ML     IDS      TP      FP      FN\n";
  for (const char* p : {"3d", "ab3dmot"}) {
    if (!e.contains("overall") || !e["overall"].contains(p)) continue;
    const json& m = e["overall"][p];
    auto num = [&](const char* k) { return m[k].is_null() ? std::string("n/a") : m[k].dump(); };
    char line[256];
    std::snprintf(line, sizeof(line), " %-8s %7s %7s %7s %7s %7s %7s %7s %7s %7s %7s %7s\n", p,
                  num("samota").c_str(), num("amota").c_str(), num("amotp").c_str(),
                  num("mota").c_str(), num("motp").c_str(), num("mt").c_str(), num("ml").c_str(),
                  num("ids").c_str(), num("tp").c_str(), num("fp").c_str(), num("fn").c_str());
    out << line;
  }
}

}  // namespace

void RegisterService(CLI::App& app, ServiceArgs& a, int& exit_code) {
  CLI::App* submit = app.add_subcommand("submit", "Stream a data set to cdkf-server as a new run");
  submit->add_option("--det", a.det, "Agent detections NAME=DIR (repeatable; ego first)")->required();
  submit->add_option("--labels", a.labels, "Ground-truth label folder (scores the run)");
  submit->add_option("--seqmap", a.seqmap, "Seqmap file")->required()->check(CLI::ExistingFile);
  submit->add_option("--preset", a.preset, "Tracker preset");
  submit->add_option("--config", a.config, "JSON tracker configuration file")->check(CLI::ExistingFile);
  submit->add_option("--name", a.name, "Run name")->required();
  submit->add_option("--batch", a.batch_frames, "Frames per batch")->check(CLI::Range(1, 4096));
  submit->add_option("--window", a.window, "Batches in flight")->check(CLI::Range(1, 256));
  AddServiceOptions(submit, a);
  submit->callback([&] { exit_code = RunSubmit(a, std::cout, std::cerr); });

  CLI::App* runs = app.add_subcommand("runs", "List the runs stored by cdkf-server");
  runs->add_option("--name", a.name, "Keep runs whose name contains this");
  runs->add_option("--preset", a.preset_filter, "Keep runs of this preset");
  AddServiceOptions(runs, a);
  runs->callback([&] { exit_code = RunRuns(a, std::cout, std::cerr); });

  CLI::App* summary = app.add_subcommand("summary", "A run's evaluation summary");
  summary->add_option("run", a.run_id, "Run id")->required();
  AddServiceOptions(summary, a);
  summary->callback([&] { exit_code = RunSummary(a, std::cout, std::cerr); });

  CLI::App* status = app.add_subcommand("status", "Is cdkf-server up; its version and runs in progress");
  AddServiceOptions(status, a);
  status->callback([&] { exit_code = RunStatus(a, std::cout, std::cerr); });
}

int RunSubmit(const ServiceArgs& a, std::ostream& out, std::ostream& err) {
  // Read everything first: bad input is reported before anything is sent.
  std::vector<std::string> dirs, names;
  for (const std::string& spec : a.det) {
    const size_t eq = spec.find('=');
    if (eq == std::string::npos || eq == 0 || !std::filesystem::is_directory(spec.substr(eq + 1))) {
      err << "cdkf submit: --det '" << spec << "': expected NAME=DIR with an existing DIR\n";
      return kExitUsage;
    }
    names.push_back(spec.substr(0, eq));
    dirs.push_back(spec.substr(eq + 1));
  }
  auto seqmap = dataset::ReadSeqmap(a.seqmap);
  if (!seqmap.ok()) {
    err << "cdkf submit: " << seqmap.status().message() << "\n";
    return kExitUsage;
  }
  std::string config_text;
  if (!a.config.empty()) {
    auto lines = dataset::ReadLines(a.config);
    if (!lines.ok()) {
      err << "cdkf submit: " << lines.status().message() << "\n";
      return kExitUsage;
    }
    for (const auto& l : *lines) config_text += l + "\n";
  }
  std::vector<transport::FrameBatch> batches;
  int64_t total_frames = 0;
  transport::FrameBatch cur;
  auto flush = [&] {
    if (cur.frames.empty()) return;
    cur.batch = static_cast<int64_t>(batches.size());
    batches.push_back(std::move(cur));
    cur = transport::FrameBatch();
  };
  for (const auto& e : *seqmap) {
    auto frames = dataset::ReadAgentFrames(dirs, e);
    if (!frames.ok()) {
      err << "cdkf submit: " << frames.status().message() << "\n";
      return kExitUsage;
    }
    std::vector<std::vector<eval::TrackingObject>> gt(e.num_frames());
    if (!a.labels.empty()) {
      auto labels = dataset::ReadTrackingFile(a.labels + "/" + e.name + ".txt",
                                              dataset::TrackingFileKind::kLabels);
      if (!labels.ok()) {
        err << "cdkf submit: " << labels.status().message() << "\n";
        return kExitUsage;
      }
      for (const auto& o : *labels)
        if (o.frame >= e.first && o.frame <= e.last) gt[o.frame - e.first].push_back(o);
    }
    for (int f = 0; f < e.num_frames(); ++f) {
      transport::Frame fr;
      fr.sequence = e.name;
      fr.frame = e.first + f;
      fr.timestamp = 0.1 * fr.frame;
      for (size_t ag = 0; ag < dirs.size(); ++ag) {
        transport::AgentFrame af;
        af.agent = names[ag];
        af.ego_T_agent = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  // already in the ego frame
        for (const auto& d : (*frames)[ag][f]) af.detections.push_back({d.box, d.score, d.type});
        fr.agents.push_back(std::move(af));
      }
      fr.has_ground_truth = !a.labels.empty();
      for (const auto& o : gt[f])
        if (o.type != "dontcare") fr.ground_truth.push_back({o.box, o.track_id, o.type});
      cur.frames.push_back(std::move(fr));
      ++total_frames;
      if (static_cast<int>(cur.frames.size()) >= a.batch_frames) flush();
    }
  }
  flush();

  int code = 0;
  std::unique_ptr<Session> session = Connect(a, err, "submit", &code);
  if (!session) return code;
  RpcError error;
  transport::Request begin;
  begin.kind = static_cast<int32_t>(transport::RequestKind::kBeginRun);
  json body = {{"name", a.name}, {"preset", a.preset}, {"dataset", a.seqmap}, {"protocol", "3d"}};
  if (!config_text.empty()) body["config"] = config_text;
  begin.body = body.dump();
  transport::Reply reply;
  if (!session->Call(begin, &reply, &error)) return Fail(err, "submit", error);
  const int64_t run = reply.run_id;
  for (auto& b : batches) b.run_id = run;
  Progress progress("cdkf submit run " + std::to_string(run), total_frames, "frames");
  int64_t acked = 0;
  const bool streamed = session->Stream(std::move(batches), a.window, [&](const transport::Reply& r) {
    acked = std::max<int64_t>(acked, r.last_frame_committed);
    progress.Advance(r.last_frame_committed - progress.done());
  }, &error);
  progress.Finish();
  if (!streamed) return Fail(err, "submit", error);
  transport::Request end;
  end.kind = static_cast<int32_t>(transport::RequestKind::kEndRun);
  end.run_id = run;
  if (!session->Call(end, &reply, &error)) return Fail(err, "submit", error);
  const json evaluation = json::parse(reply.body);
  if (a.json) {
    out << json{{"run_id", run}, {"frames", acked}, {"evaluation", evaluation}}.dump() << "\n";
  } else {
    out << "cdkf submit: run " << run << " '" << a.name << "' complete, " << acked << " frames\n";
    PrintEvaluation(evaluation, out);
  }
  return kExitOk;
}

int RunRuns(const ServiceArgs& a, std::ostream& out, std::ostream& err) {
  int code = 0;
  std::unique_ptr<Session> session = Connect(a, err, "runs", &code);
  if (!session) return code;
  transport::Request req;
  req.kind = static_cast<int32_t>(transport::RequestKind::kQueryRuns);
  req.body = json{{"name", a.name}, {"preset", a.preset_filter}}.dump();
  transport::Reply reply;
  RpcError error;
  if (!session->Call(req, &reply, &error)) return Fail(err, "runs", error);
  const json runs = json::parse(reply.body);
  if (a.json) {
    out << runs.dump() << "\n";
    return kExitOk;
  }
  out << "    id  status       preset        frames  created                   name\n";
  for (const json& r : runs) {
    char line[512];
    std::snprintf(line, sizeof(line), "%6lld  %-11s  %-12s  %6lld  %-24s  %s\n",
                  static_cast<long long>(r["id"].get<int64_t>()), r["status"].get<std::string>().c_str(),
                  r["preset"].get<std::string>().c_str(), static_cast<long long>(r["frames"].get<int64_t>()),
                  r["created"].get<std::string>().c_str(), r["name"].get<std::string>().c_str());
    out << line;
  }
  return kExitOk;
}

int RunSummary(const ServiceArgs& a, std::ostream& out, std::ostream& err) {
  int code = 0;
  std::unique_ptr<Session> session = Connect(a, err, "summary", &code);
  if (!session) return code;
  transport::Request req;
  req.kind = static_cast<int32_t>(transport::RequestKind::kSummary);
  req.run_id = a.run_id;
  transport::Reply reply;
  RpcError error;
  if (!session->Call(req, &reply, &error)) return Fail(err, "summary", error);
  const json j = json::parse(reply.body);
  if (a.json) {
    out << j.dump() << "\n";
    return kExitOk;
  }
  const json& r = j["run"];
  out << "run " << r["id"] << " '" << r["name"].get<std::string>() << "': " << r["status"].get<std::string>()
      << ", preset " << r["preset"].get<std::string>() << ", " << r["frames"] << " frames\n";
  if (j["evaluation"].is_null()) {
    out << "(no evaluation yet)\n";
  } else {
    PrintEvaluation(j["evaluation"], out);
  }
  return kExitOk;
}

int RunStatus(const ServiceArgs& a, std::ostream& out, std::ostream& err) {
  int code = 0;
  std::unique_ptr<Session> session = Connect(a, err, "status", &code);
  if (!session) return code;
  transport::Request req;
  req.kind = static_cast<int32_t>(transport::RequestKind::kStatus);
  transport::Reply reply;
  RpcError error;
  if (!session->Call(req, &reply, &error)) return Fail(err, "status", error);
  const json j = json::parse(reply.body);
  if (a.json) {
    out << j.dump() << "\n";
  } else {
    out << "cdkf-server " << j["version"].get<std::string>() << " is up; runs in progress: "
        << j["active_runs"].dump() << "\n";
  }
  return kExitOk;
}

}  // namespace cdkf::client
