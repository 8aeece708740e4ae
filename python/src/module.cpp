// _cdkf: the C++ half of the Python package `cdkf` (python/cdkf/__init__.py is the other half,
// and the one users read). Every function runs the code the cdkf commands run (client/offline.h,
// the Run* commands of client/commands.h), with the GIL released while it does, so that what
// Python gets is what the CLI prints or writes, and two Python threads work in parallel.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "cdkf/dataset/agent_delay.h"
#include "cdkf/dataset/config.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/geometry/box.h"
#include "cdkf/protocol/wire_frames.h"
#include "cdkf/tracker/cdkf_pipeline.h"
#include "cdkf/transport/dds.h"
#include "cdkf/version.h"
#include "commands.h"
#include "convert.h"
#include "history.h"
#include "inputs.h"
#include "offline.h"
#include "rpc.h"
#include "service_util.h"

namespace cdkf::python {
namespace {

using dataset::TrackingFileKind;

TrackingFileKind KindOf(const std::string& kind) {
  if (kind == "labels") return TrackingFileKind::kLabels;
  if (kind == "results") return TrackingFileKind::kResults;
  Raise(Status::InvalidArgument("kind: '" + kind + "' is not 'labels' or 'results'"));
}

template <typename T>
T OrRaise(Result<T> r) {
  if (!r.ok()) Raise(r.status());
  return std::move(*r);
}

// ---- Data files ------------------------------------------------------------------------------

Matrix ReadDetections(const std::string& path) {
  Result<std::vector<dataset::DetectionRow>> rows = std::vector<dataset::DetectionRow>{};
  {
    py::gil_scoped_release release;
    rows = dataset::ReadDetections(path);
  }
  return DetectionMatrix(OrRaise(std::move(rows)));
}

py::tuple ReadTracking(const std::string& path, const std::string& kind) {
  const TrackingFileKind k = KindOf(kind);
  TrackingRows rows;
  Status status;
  {
    py::gil_scoped_release release;
    Result<std::vector<eval::TrackingObject>> read = dataset::ReadTrackingFile(path, k);
    if (read.ok()) {
      for (const eval::TrackingObject& o : *read) AppendObject(o, &rows);
    } else {
      status = read.status();
    }
  }
  if (!status.ok()) Raise(status);
  return ToPython(std::move(rows));
}

// Writes the rows after reading them as the file would be read (a row the reader would refuse is
// refused here, naming it), in the format's own layout.
void WriteDetections(const std::string& path, const Matrix& m) {
  const std::vector<std::string> lines = OrRaise(DetectionLines(m, path));
  Status status;
  {
    py::gil_scoped_release release;
    status = [&]() -> Status {
      CDKF_ASSIGN_OR_RETURN(const std::vector<dataset::DetectionRow> rows,
                            dataset::ParseDetections(lines, path));
      std::string text;
      for (const dataset::DetectionRow& r : rows)
        text += dataset::FormatDetectionLine(r.frame, r.detection);
      return dataset::WriteTextFile(path, text);
    }();
  }
  if (!status.ok()) Raise(status);
}

void WriteTracking(const std::string& path, const Matrix& m, const std::vector<std::string>& types,
                   const std::string& kind) {
  const TrackingFileKind k = KindOf(kind);
  const std::vector<std::string> lines = OrRaise(TrackingLines(m, types, k, path));
  Status status;
  {
    py::gil_scoped_release release;
    status = [&]() -> Status {
      CDKF_ASSIGN_OR_RETURN(const std::vector<eval::TrackingObject> objects,
                            dataset::ParseTrackingLines(lines, path, k));
      std::string text;
      for (const eval::TrackingObject& o : objects) text += dataset::FormatTrackingLine(o, k);
      return dataset::WriteTextFile(path, text);
    }();
  }
  if (!status.ok()) Raise(status);
}

std::vector<std::tuple<std::string, int, int>> ReadSeqmap(const py::handle& object) {
  std::vector<std::tuple<std::string, int, int>> out;
  for (const dataset::SeqmapEntry& e : SeqmapOf(object)) out.emplace_back(e.name, e.first, e.last);
  return out;
}

// ---- Configuration ---------------------------------------------------------------------------

// The preset of that name, or the configuration of a JSON text (which wins when not empty).
tracker::CdkfParams ParamsOf(const std::string& preset, const std::string& config_json) {
  if (!config_json.empty()) return OrRaise(dataset::ParseConfig(config_json, "config"));
  return OrRaise(dataset::PresetByName(preset));
}

std::string ConfigJson(const std::string& preset, const std::string& config_json) {
  return dataset::ConfigToJson(ParamsOf(preset, config_json));
}

// Every agent's detections of one sequence by frame (frames[a][f]: frame entry.first + f), as
// dataset::ReadAgentFrames reads folders.
Result<tracker::AgentFrames> AgentFramesOf(const std::vector<Source>& sources,
                                           const dataset::SeqmapEntry& e) {
  tracker::AgentFrames frames;
  for (const Source& src : sources) {
    CDKF_ASSIGN_OR_RETURN(const auto rows, src.Detections(e.name));
    CDKF_ASSIGN_OR_RETURN(auto grouped,
                          dataset::GroupByFrame(rows, e.first, e.last, src.WhereOf(e.name)));
    frames.push_back(std::move(grouped));
  }
  return frames;
}

// ---- Tracking --------------------------------------------------------------------------------

// cdkf track over the agents' sources (aggregate mode): per sequence the tracks as a tracking
// matrix, and with `out` the result files cdkf track writes. Returns (tracks, warnings).
py::tuple Track(const std::string& preset, const std::string& config_json, const py::list& agents,
                const py::handle& seqmap_object, int max_boxes, const std::string& out,
                const std::vector<std::string>& agent_delay,
                const std::vector<std::string>& agent_latency, uint64_t latency_seed,
                bool latency_compensation) {
  tracker::CdkfParams params = ParamsOf(preset, config_json);
  if (!latency_compensation) params.latency.compensation = false;
  const std::vector<dataset::SeqmapEntry> seqmap = SeqmapOf(seqmap_object);
  if (agents.empty()) Raise(Status::InvalidArgument("detections: no agent (the ego at least)"));
  if (max_boxes < 1) Raise(Status::InvalidArgument("max_boxes: must be at least 1"));
  std::vector<Source> sources;
  std::vector<std::string> names;
  for (const py::handle& a : agents) {
    const py::tuple t = a.cast<py::tuple>();
    names.push_back(t[0].cast<std::string>());
    sources.push_back(Source::FromPython(t[1], "detections['" + names.back() + "']", std::nullopt));
  }
  const client::OfflineDelays delays{
      OrRaise(dataset::ParseAgentLinks(agent_delay, agent_latency, names, "agent_delay",
                                       "agent_latency")),
      names, latency_seed};
  std::ostringstream warnings;
  std::vector<TrackingRows> tracks(seqmap.size());
  Status status;
  {
    py::gil_scoped_release release;
    status = [&]() -> Status {
      if (!out.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(out, ec);
        if (ec) return Status::IoError(out + ": cannot create: " + ec.message());
      }
      int next_id = 1;  // AB3DMOT's id counter carries across sequences, as in cdkf track
      for (size_t s = 0; s < seqmap.size(); ++s) {
        const dataset::SeqmapEntry& e = seqmap[s];
        CDKF_ASSIGN_OR_RETURN(tracker::AgentFrames frames, AgentFramesOf(sources, e));
        CDKF_ASSIGN_OR_RETURN(const auto outputs,
                              client::TrackOfflineSequence(params, std::move(frames), delays, e,
                                                           max_boxes, &next_id, warnings));
        std::string text;
        for (size_t f = 0; f < outputs.size(); ++f) {
          const int frame = e.first + static_cast<int>(f);
          for (const tracker::TrackOutput& t : outputs[f]) {
            AppendTrack(frame, t, &tracks[s]);
            if (!out.empty()) text += dataset::FormatResultLine(frame, t);
          }
        }
        if (!out.empty()) {
          CDKF_RETURN_IF_ERROR(dataset::WriteTextFile(
              (std::filesystem::path(out) / (e.name + ".txt")).string(), text));
        }
      }
      return Status::Ok();
    }();
  }
  if (!status.ok()) Raise(status);
  py::dict by_sequence;
  for (size_t s = 0; s < seqmap.size(); ++s)
    by_sequence[py::str(seqmap[s].name)] = ToPython(std::move(tracks[s]));
  return py::make_tuple(by_sequence, warnings.str());
}

// The streaming tracker: one PerClassPipeline, stepped a frame at a time, as cdkf track steps it
// over a sequence. Safe to share between threads (steps are serialized).
class Tracker {
 public:
  // Ids are positive, as in a result file (cdkf track counts from 1).
  static int CheckedFirstId(int first_id) {
    if (first_id < 1) {
      Raise(Status::InvalidArgument("first_id: " + std::to_string(first_id) +
                                    " is not a positive track id"));
    }
    return first_id;
  }

  Tracker(const std::string& preset, const std::string& config_json, int first_id)
      : pipeline_(ParamsOf(preset, config_json), CheckedFirstId(first_id)) {}

  // agents: per agent (detection matrix, pose (tx, tz, yaw) or None, age [s]); frame: the frame
  // number the tracks are labelled with.
  py::tuple Step(const py::list& agents, int frame) {
    std::vector<std::vector<std::string>> lines;
    std::vector<tracker::PlanarTransform> poses;
    std::vector<double> ages;
    for (size_t a = 0; a < agents.size(); ++a) {
      const py::tuple t = agents[a].cast<py::tuple>();
      const std::string where = "frame " + std::to_string(frame) + " agent " + std::to_string(a);
      lines.push_back(OrRaise(DetectionLines(t[0].cast<Matrix>(), where)));
      tracker::PlanarTransform pose;
      if (!t[1].is_none()) {
        const auto p = t[1].cast<std::vector<double>>();
        const auto within = [](double v, double bound) {
          return std::isfinite(v) && std::abs(v) <= bound;
        };
        if (p.size() != 3 || !within(p[0], kMaxBoxCoordinate) || !within(p[1], kMaxBoxCoordinate) ||
            !within(p[2], kMaxBoxYaw)) {
          Raise(Status::InvalidArgument(
              where +
              ": pose: expected (tx, tz, yaw) in the ego frame's ground plane, |tx| and "
              "|tz| at most 1e7 m, |yaw| at most 1e3 rad (the bounds of a box)"));
        }
        pose = {p[0], p[1], p[2]};
      }
      poses.push_back(pose);
      const double age = t[2].cast<double>();
      // The bound the server puts on the wire's ages (transport::ValidateFrameBatch).
      if (!std::isfinite(age) || age < 0 || age > transport::kMaxAgentAge) {
        Raise(Status::InvalidArgument(where + ": age: " + std::to_string(age) +
                                      " s, must be in [0, " +
                                      std::to_string(transport::kMaxAgentAge) +
                                      "] (how long before the frame the boxes were captured)"));
      }
      ages.push_back(age);
    }
    TrackingRows rows;
    Status status;
    int next_id = 0;
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mu_);
      status = [&]() -> Status {
        if (agents_ >= 0 && static_cast<size_t>(agents_) != lines.size()) {
          return Status::InvalidArgument(
              "frame " + std::to_string(frame) + ": " + std::to_string(lines.size()) +
              " agents, the tracker "
              "was stepped with " +
              std::to_string(agents_) + " (the agents of a sequence are fixed, ego first)");
        }
        std::vector<tracker::AgentFrame> step(lines.size());
        for (size_t a = 0; a < lines.size(); ++a) {
          CDKF_ASSIGN_OR_RETURN(
              const auto parsed,
              dataset::ParseDetections(
                  lines[a], "frame " + std::to_string(frame) + " agent " + std::to_string(a)));
          for (const dataset::DetectionRow& r : parsed) step[a].detections.push_back(r.detection);
          step[a].ego_T_agent = poses[a];
          step[a].age = ages[a];
        }
        agents_ = static_cast<int>(lines.size());
        for (const tracker::TrackOutput& t : pipeline_.Step(step)) AppendTrack(frame, t, &rows);
        next_id = pipeline_.next_id();
        return Status::Ok();
      }();
    }
    if (!status.ok()) Raise(status);
    next_id_ = next_id;
    return ToPython(std::move(rows));
  }
  int next_id() const { return next_id_; }

 private:
  std::mutex mu_;
  tracker::PerClassPipeline pipeline_;
  int agents_ = -1;  // the agents of every step, once stepped
  int next_id_ = 1;
};

// ---- Evaluation ------------------------------------------------------------------------------

client::EvalArgs EvalArgsOf(const py::dict& options) {
  client::EvalArgs a;
  a.protocol = options["protocol"].cast<std::string>();
  a.iou = options["iou"].cast<double>();
  a.classes = options["classes"].cast<std::vector<std::string>>();
  a.fixed = options["fixed"].cast<bool>();
  a.per_recall = options["per_recall"].cast<bool>();
  a.metrics = options["metrics"].cast<std::string>();
  a.json = true;
  return a;
}

// cdkf eval --json of results against labels: (document text, warnings).
py::tuple Evaluate(const py::handle& results, const py::handle& labels,
                   const py::handle& seqmap_object, const py::dict& options) {
  client::EvalArgs args = EvalArgsOf(options);
  const Source res = Source::FromPython(results, "results", TrackingFileKind::kResults);
  const Source lab = Source::FromPython(labels, "labels", TrackingFileKind::kLabels);
  std::string seqmap_path;
  std::vector<dataset::SeqmapEntry> seqmap;
  if (py::isinstance<py::str>(seqmap_object) && res.is_folder() && lab.is_folder()) {
    seqmap_path = seqmap_object.cast<std::string>();  // read exactly as cdkf eval reads it
  } else {
    seqmap = SeqmapOf(seqmap_object);
  }
  std::ostringstream warnings;
  std::string document;
  Status status;
  {
    py::gil_scoped_release release;
    status = [&]() -> Status {
      client::EvalSequences in;
      if (!seqmap_path.empty()) {
        CDKF_ASSIGN_OR_RETURN(
            in, client::ReadEvalSequences(lab.folder(), res.folder(), seqmap_path, warnings));
      } else {
        for (const dataset::SeqmapEntry& e : seqmap) {
          eval::SequenceData s;
          s.name = e.name;
          s.num_frames = e.num_frames();
          in.frames += s.num_frames;
          CDKF_ASSIGN_OR_RETURN(s.ground_truth, lab.Tracking(e.name, TrackingFileKind::kLabels));
          if (!res.Has(e.name)) {
            warnings << "cdkf eval: warning: " << res.WhereOf(e.name) << " is missing; sequence "
                     << e.name << " has no tracks\n";
          }
          CDKF_ASSIGN_OR_RETURN(s.results, res.Tracking(e.name, TrackingFileKind::kResults));
          in.sequences.push_back(std::move(s));
        }
      }
      CDKF_ASSIGN_OR_RETURN(const nlohmann::json doc,
                            client::EvaluationDocument(args, in, warnings));
      document = doc.dump();
      return Status::Ok();
    }();
  }
  if (!status.ok()) throw Failure(2, "cdkf eval: " + status.message());
  return py::make_tuple(document, warnings.str());
}

// ---- The service and history commands --------------------------------------------------------

// The arguments of `cdkf <argv>` parsed by the CLI's own options (RegisterService: the same
// checks and messages), without running the command: its name, or "" after writing the CLI's
// message to `err`. With `inputs_given`, submit's --det and --seqmap are not required (the
// caller gives the frames).
std::string ParseCommand(const std::vector<std::string>& argv, bool inputs_given,
                         client::ServiceArgs* args, std::ostream& err) {
  CLI::App app{"cdkf"};
  app.require_subcommand(1);
  int exit_code = 0;
  client::RegisterService(app, *args, exit_code);
  for (CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    sub->callback([] {});  // parse only: the caller runs the command with its own streams
  }
  if (inputs_given) {
    CLI::App* submit = app.get_subcommand("submit");
    submit->get_option("--det")->required(false);
    submit->get_option("--seqmap")->required(false);
  }
  std::vector<std::string> reversed(argv.rbegin(), argv.rend());  // CLI11 takes them so
  try {
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    err << "cdkf" << (argv.empty() ? "" : " " + argv[0]) << ": " << e.what() << "\n";
    return "";
  }
  return argv[0];
}

using Command = int (*)(const client::ServiceArgs&, std::ostream&, std::ostream&);

const std::map<std::string, Command>& Commands() {
  static const std::map<std::string, Command> kCommands = {
      {"submit", client::RunSubmit}, {"runs", client::RunRuns},     {"summary", client::RunSummary},
      {"show", client::RunShow},     {"status", client::RunStatus}, {"compare", client::RunCompare},
      {"export", client::RunExport}, {"abort", client::RunAbort},   {"tag", client::RunTag},
      {"delete", client::RunDelete}, {"tracks", client::RunTracks},
  };
  return kCommands;
}

// A DDS session kept across the calls of one cdkf.Client (joining DDS and finding the server is
// most of a call's time otherwise). The session is not thread-safe: calls through one connection
// take turns.
class Connection {
 public:
  // The connection options of `cdkf status` (argv without the command), checked as it checks
  // them; InputError with its message, or the message of a DDS that cannot be joined.
  explicit Connection(const std::vector<std::string>& options) {
    std::vector<std::string> argv = {"status"};
    argv.insert(argv.end(), options.begin(), options.end());
    std::ostringstream err;
    int code = client::kExitUsage;
    {
      py::gil_scoped_release release;
      client::ServiceArgs args;
      if (ParseCommand(argv, false, &args, err) == "status") {
        session_ = client::Connect(args, err, "status", &code);
      }
    }
    if (!session_) {
      std::string message = err.str();
      while (!message.empty() && message.back() == '\n') message.pop_back();
      throw Failure(code, message);
    }
  }
  // Runs `run` with the session (GIL released, the connection's turn taken); a call that found
  // no server drops the session, so that the next call joins anew.
  int Run(client::ServiceArgs* args, const std::function<int(const client::ServiceArgs&)>& run) {
    std::lock_guard<std::mutex> lock(mu_);
    if (!session_) return -1;
    args->session = session_;
    const int code = run(*args);
    args->session = nullptr;
    if (code == client::kExitNoServer) session_ = nullptr;
    return code;
  }
  bool open() const { return session_ != nullptr; }

 private:
  std::mutex mu_;
  std::shared_ptr<client::Session> session_;
};

// Runs `run` on the connection (-1 when it has lost its session: the caller joins anew) or
// with a session of its own.
int RunWith(Connection* connection, client::ServiceArgs* args,
            const std::function<int(const client::ServiceArgs&)>& run) {
  if (connection != nullptr) return connection->Run(args, run);
  return run(*args);
}

// Runs `cdkf <argv>` in process, its --json given: (exit code, stdout, stderr).
py::tuple RunCommand(const std::vector<std::string>& argv, Connection* connection) {
  std::ostringstream out, err;
  int code = client::kExitUsage;
  {
    py::gil_scoped_release release;
    client::ServiceArgs args;
    const std::string name = ParseCommand(argv, false, &args, err);
    const auto it = Commands().find(name);
    if (it != Commands().end()) {
      code = RunWith(connection, &args,
                     [&](const client::ServiceArgs& a) { return it->second(a, out, err); });
    } else if (!name.empty()) {
      err << "cdkf: '" << name << "' is not a service or history command\n";
    }
  }
  return py::make_tuple(code, out.str(), err.str());
}

// A run's tracks of one sequence (frame -1: every frame) from a database file or a server, as
// the tracking matrix `cdkf export` writes as result lines: (code, (matrix, types) or None, err).
py::tuple RunTracks(const std::vector<std::string>& argv, Connection* connection) {
  std::ostringstream err;
  int code = 0;
  TrackingRows rows;
  {
    py::gil_scoped_release release;
    client::ServiceArgs args;
    if (ParseCommand(argv, false, &args, err) != "tracks") {
      code = client::kExitUsage;
    } else {
      code = RunWith(connection, &args, [&](const client::ServiceArgs& a) {
        int c = 0;
        std::unique_ptr<client::History> history = client::OpenHistory(a, err, "tracks", &c);
        if (!history) return c;
        Result<protocol::TracksReply> reply =
            history->Tracks(protocol::TracksRequest{a.run_id, a.sequence, a.frame});
        if (!reply.ok()) {
          err << "cdkf tracks: " << reply.status().message() << "\n";
          return client::ExitCodeOf(reply.status());
        }
        for (const storage::TrackRow& t : reply->tracks) {
          tracker::TrackOutput o;  // as cdkf export writes it
          o.id = t.track_id;
          o.box = t.box;
          o.info.type = t.type;
          o.info.score = t.score;
          AppendTrack(t.frame, o, &rows);
        }
        return 0;
      });
    }
  }
  if (code != 0) return py::make_tuple(code, py::none(), err.str());
  return py::make_tuple(0, ToPython(std::move(rows)), err.str());
}

// cdkf submit of arrays: agents as (name, source) like Track's, labels a source or None, the
// seqmap a path or entries. (code, stdout, stderr).
py::tuple SubmitArrays(const std::vector<std::string>& argv, const std::string& dataset,
                       const py::list& agents, const py::handle& seqmap_object,
                       const py::handle& labels, Connection* connection) {
  const std::vector<dataset::SeqmapEntry> seqmap = SeqmapOf(seqmap_object);
  std::vector<std::string> names;
  std::vector<Source> sources;
  client::SubmitData data;
  for (const py::handle& a : agents) {
    const py::tuple t = a.cast<py::tuple>();
    names.push_back(t[0].cast<std::string>());
    sources.push_back(Source::FromPython(t[1], "detections['" + names.back() + "']", std::nullopt));
    const std::string folder =
        sources.back().is_folder() ? sources.back().folder() : "(arrays from Python)";
    data.agents.push_back({names.back(), folder, folder});
  }
  std::optional<Source> label_source;
  if (!labels.is_none()) {
    label_source = Source::FromPython(labels, "labels", TrackingFileKind::kLabels);
  }
  std::ostringstream out, err;
  int code = 0;
  {
    py::gil_scoped_release release;
    client::ServiceArgs args;
    if (ParseCommand(argv, true, &args, err) != "submit") {
      code = client::kExitUsage;
    }
    args.seqmap = dataset;  // the data set the run records
    Status built = [&]() -> Status {
      for (const dataset::SeqmapEntry& e : seqmap) {
        CDKF_ASSIGN_OR_RETURN(const tracker::AgentFrames frames, AgentFramesOf(sources, e));
        std::vector<eval::TrackingObject> gt;
        if (label_source) {
          CDKF_ASSIGN_OR_RETURN(gt, label_source->Tracking(e.name, TrackingFileKind::kLabels));
        }
        protocol::AppendWireFrames(names, e, frames, label_source ? &gt : nullptr, &data.frames);
      }
      return Status::Ok();
    }();
    if (code != 0) {
      // the options' message is written
    } else if (!built.ok()) {
      err << "cdkf submit: " << built.message() << "\n";
      code = client::kExitUsage;
    } else {
      code = RunWith(connection, &args, [&](const client::ServiceArgs& a) {
        return client::RunSubmitData(a, std::move(data), out, err);
      });
    }
  }
  return py::make_tuple(code, out.str(), err.str());
}

}  // namespace
}  // namespace cdkf::python

PYBIND11_MODULE(_cdkf, m) {
  namespace py = pybind11;
  using namespace cdkf::python;
  m.doc() = "The C++ half of the cdkf package; use the functions of `cdkf` itself.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Failure& f) {
      const char* name = f.code == 3 ? "NoServerError" : f.code == 4 ? "ServerError" : "InputError";
      py::object cls = py::module_::import("cdkf._errors").attr(name);
      PyErr_SetObject(cls.ptr(), py::str(f.what()).ptr());
    }
  });
  m.attr("__version__") = cdkf::kVersion;
  m.attr("build") = cdkf::kBuild;
  m.def("read_detections", &ReadDetections, py::arg("path"));
  m.def("read_tracking", &ReadTracking, py::arg("path"), py::arg("kind"));
  m.def("write_detections", &WriteDetections, py::arg("path"), py::arg("matrix"));
  m.def("write_tracking", &WriteTracking, py::arg("path"), py::arg("matrix"), py::arg("types"),
        py::arg("kind"));
  m.def("read_seqmap", &ReadSeqmap, py::arg("seqmap"));
  m.def("preset_names", &cdkf::dataset::PresetNames);
  m.def("config_json", &ConfigJson, py::arg("preset"), py::arg("config_json"));
  m.def("track", &Track, py::arg("preset"), py::arg("config_json"), py::arg("agents"),
        py::arg("seqmap"), py::arg("max_boxes"), py::arg("out"), py::arg("agent_delay"),
        py::arg("agent_latency"), py::arg("latency_seed"), py::arg("latency_compensation"));
  py::class_<Tracker>(m, "Tracker")
      .def(py::init<const std::string&, const std::string&, int>(), py::arg("preset"),
           py::arg("config_json"), py::arg("first_id"))
      .def("step", &Tracker::Step, py::arg("agents"), py::arg("frame"))
      .def_property_readonly("next_id", &Tracker::next_id);
  m.def("evaluate", &Evaluate, py::arg("results"), py::arg("labels"), py::arg("seqmap"),
        py::arg("options"));
  py::class_<Connection>(m, "Connection")
      .def(py::init<const std::vector<std::string>&>(), py::arg("options"))
      .def_property_readonly("open", &Connection::open);
  m.def("command", &RunCommand, py::arg("argv"), py::arg("connection") = nullptr);
  m.def("tracks", &RunTracks, py::arg("argv"), py::arg("connection") = nullptr);
  m.def("submit_arrays", &SubmitArrays, py::arg("argv"), py::arg("dataset"), py::arg("agents"),
        py::arg("seqmap"), py::arg("labels"), py::arg("connection") = nullptr);
}
