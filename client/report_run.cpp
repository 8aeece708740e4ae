#include "report_run.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <ostream>
#include <sstream>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/eval_json.h"
#include "cdkf/dataset/text_fields.h"
#include "cdkf/eval/trackeval.h"
#include "rpc.h"
#include "service_util.h"

namespace cdkf::client::report {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

Sequence SequenceOf(dataset::SeqmapEntry entry) {
  Sequence s;
  s.entry = std::move(entry);
  return s;
}

std::vector<eval::SequenceData> EvalData(const std::vector<Sequence>& seqs) {
  std::vector<eval::SequenceData> all;
  for (const Sequence& s : seqs) {
    eval::SequenceData d;
    d.name = s.entry.name;
    d.num_frames = s.entry.num_frames();
    d.ground_truth = s.ground_truth;
    d.results = s.results;
    all.push_back(std::move(d));
  }
  return all;
}

// One AB3DMOT-style evaluation per class (dataset::ClassesToEvaluate, as the server chooses them)
// and protocol over all sequences (with the sweep) and per sequence, laid out like the server's
// stored evaluation (dataset::ClassesDocument). `sweeps` gets {protocol: rows} with one class,
// {class: {protocol: rows}} with several; `alphas` TrackEval's HOTA, DetA, AssA and LocA per alpha
// ({"alpha", "hota", ...}, of every protocol: HOTA has no threshold), {class: ...} with several.
Status Evaluate(const std::vector<Sequence>& seqs, double iou, json* evaluation, json* sweeps,
                json* alphas) {
  const std::vector<eval::SequenceData> all = EvalData(seqs);
  const std::vector<eval::Protocol> protocols(std::begin(eval::kReportedProtocols),
                                              std::end(eval::kReportedProtocols));
  const std::vector<std::string> classes = dataset::ClassesToEvaluate(all);
  std::vector<json> docs;
  for (const std::string& c : classes) {
    eval::EvalOptions opt;
    opt.min_iou = iou;
    opt.object_class = c;
    CDKF_ASSIGN_OR_RETURN(std::vector<eval::SplitEvaluation> split,
                          eval::EvaluateSplit(all, opt, protocols));
    json& sweep = classes.size() == 1 ? *sweeps : (*sweeps)[c];
    for (size_t i = 0; i < protocols.size(); ++i)
      sweep[kProtocols[i]] = dataset::SummaryToJson(split[i].overall, true)["sweep"];
    eval::TrackEvalOptions te;
    te.object_class = c;
    te.clear = false;
    CDKF_ASSIGN_OR_RETURN(eval::TrackEvalSplit trackeval, eval::EvaluateTrackEval(all, te));
    (classes.size() == 1 ? *alphas : (*alphas)[c]) =
        dataset::TrackEvalToJson(trackeval.overall, true, false, true)["hota_alpha"];
    docs.push_back(dataset::EvaluationDocument(all, split, iou, &trackeval));
  }
  *evaluation = dataset::ClassesDocument(classes, std::move(docs));
  return Status::Ok();
}

// The evaluator's marks of every box, class by class (a box takes the marks of the evaluation
// of its own class; DontCare and the other classes stay not evaluated).
Status Mark(std::vector<Sequence>* seqs, double iou, eval::Protocol protocol) {
  const std::vector<eval::SequenceData> all = EvalData(*seqs);
  for (Sequence& s : *seqs) {
    s.result_marks.assign(s.results.size(), eval::BoxMark::kNotEvaluated);
    s.result_match.assign(s.results.size(), -1);
    s.id_switch.assign(s.results.size(), 0);
    s.gt_marks.assign(s.ground_truth.size(), eval::BoxMark::kNotEvaluated);
    s.gt_match.assign(s.ground_truth.size(), -1);
  }
  for (const std::string& c : dataset::ClassesToEvaluate(all)) {
    eval::EvalOptions opt;
    opt.min_iou = iou;
    opt.object_class = c;
    opt.protocol = protocol;
    CDKF_ASSIGN_OR_RETURN(eval::MarkedEvaluation m, eval::EvaluateWithMarks(all, opt));
    for (size_t i = 0; i < seqs->size(); ++i) {
      Sequence& s = (*seqs)[i];
      const eval::SequenceMarks& k = m.sequences[i];
      for (size_t r = 0; r < s.results.size(); ++r) {
        if (s.results[r].type != c || k.results[r] == eval::BoxMark::kNotEvaluated) continue;
        s.result_marks[r] = k.results[r];
        s.result_match[r] = k.matched_gt[r];
        s.id_switch[r] = k.id_switch[r];
      }
      for (size_t g = 0; g < s.ground_truth.size(); ++g) {
        if (k.ground_truth[g] == eval::BoxMark::kNotEvaluated) continue;
        if (s.gt_marks[g] != eval::BoxMark::kNotEvaluated && s.ground_truth[g].type != c) continue;
        s.gt_marks[g] = k.ground_truth[g];
        s.gt_match[g] = k.matched_track[g];
      }
    }
  }
  return Status::Ok();
}

// The tracker's input after fusion and clustering at every frame of the sequence when `params`
// tracks its input frames: the pipeline's own record of its stages.
std::vector<std::vector<tracker::Detection>> RepresentativesOf(
    const tracker::CdkfParams& params, const std::vector<std::vector<tracker::AgentFrame>>& in) {
  tracker::PerClassPipeline pipeline(params, 1);
  pipeline.RecordStages(true);
  std::vector<std::vector<tracker::Detection>> out;
  for (const std::vector<tracker::AgentFrame>& frame : in) {
    pipeline.Step(frame);
    out.push_back(pipeline.last_measurements());
  }
  return out;
}

Look TrackLook(const Sequence& s, size_t r) {
  if (s.result_marks.empty()) return Look::kTrackUnmarked;
  if (s.id_switch[r]) return Look::kTrackIdSwitch;
  switch (s.result_marks[r]) {
    case eval::BoxMark::kTruePositive:
      return Look::kTrackTp;
    case eval::BoxMark::kFalsePositive:
      return Look::kTrackFp;
    case eval::BoxMark::kBelowThreshold:
      return Look::kTrackBelow;
    default:
      return Look::kTrackIgnored;
  }
}

Look GtLook(const Sequence& s, size_t g) {
  if (s.gt_marks.empty()) return Look::kGtUnmarked;
  switch (s.gt_marks[g]) {
    case eval::BoxMark::kTruePositive:
      return Look::kGtTracked;
    case eval::BoxMark::kMissed:
      return Look::kGtMissed;
    default:
      return Look::kGtIgnored;
  }
}

}  // namespace

std::string Fixed(double v, int decimals) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

// The classes of an evaluation document: those under "classes" in the order of "class", or the
// one "class" names (car for a document from before classes).
std::vector<std::string> ClassesOfDocument(const json& e) {
  std::vector<std::string> out;
  std::stringstream ss(e.is_object() && e.contains("class") && e["class"].is_string()
                           ? e["class"].get<std::string>()
                           : std::string("car"));
  for (std::string c; std::getline(ss, c, ',');) {
    if (!c.empty()) out.push_back(c);
  }
  if (out.empty()) out.push_back("car");
  return out;
}

Result<std::vector<FrameRef>> ParseFrames(const std::string& spec,
                                          const std::vector<Sequence>& seqs) {
  std::vector<FrameRef> frames;
  if (spec.empty()) {  // the middle frame of each of the first four sequences
    for (size_t i = 0; i < seqs.size() && i < 4; ++i) {
      const auto& e = seqs[i].entry;
      frames.push_back({e.name, e.first + e.num_frames() / 2});
    }
    return frames;
  }
  std::stringstream ss(spec);
  for (std::string item; std::getline(ss, item, ',');) {
    const std::string t(dataset::Trim(item));
    const size_t colon = t.rfind(':');
    auto bad = [&](const std::string& why) {
      return Status::InvalidArgument("--frames '" + t + "': " + why);
    };
    if (colon == std::string::npos || colon == 0 || colon + 1 == t.size()) {
      return bad("expected SEQ:FRAME, e.g. 0000:20");
    }
    const std::string name = t.substr(0, colon), number = t.substr(colon + 1);
    char* end = nullptr;
    const long f = std::strtol(number.c_str(), &end, 10);
    if (end != number.c_str() + number.size() || f < 0 || f > 999999) {
      return bad("'" + number + "' is not a frame number");
    }
    const Sequence* seq = nullptr;
    for (const Sequence& s : seqs)
      if (s.entry.name == name) seq = &s;
    if (seq == nullptr) return bad("no sequence '" + name + "'");
    if (f < seq->entry.first || f > seq->entry.last) {
      return bad("frame " + number + " is outside sequence " + name + " (" +
                 std::to_string(seq->entry.first) + ".." + std::to_string(seq->entry.last) + ")");
    }
    frames.push_back({name, static_cast<int>(f)});
  }
  return frames;
}

// What a run's view of a frame shows.
FrameScene SceneAt(const ReportRun& run, const Sequence& s, int frame) {
  FrameScene scene;
  scene.sequence = s.entry.name;
  scene.frame = frame;
  scene.has_ground_truth = run.have_labels;
  for (size_t g = 0; g < s.ground_truth.size(); ++g) {
    const eval::TrackingObject& o = s.ground_truth[g];
    if (o.frame != frame || o.type == "dontcare") continue;
    scene.boxes.push_back(
        {GtLook(s, g), o.box, -1, o.track_id, s.gt_match.empty() ? -1 : s.gt_match[g], 0});
  }
  for (size_t r = 0; r < s.results.size(); ++r) {
    const eval::TrackingObject& o = s.results[r];
    if (o.frame != frame) continue;
    scene.boxes.push_back({TrackLook(s, r), o.box, -1, o.track_id,
                           s.result_match.empty() ? -1 : s.result_match[r], o.score});
  }
  const size_t f = static_cast<size_t>(frame - s.entry.first);
  if (f < s.inputs.size()) {
    scene.agents = run.agents;
    scene.agents.resize(s.inputs[f].size());
    for (size_t a = 0; a < s.inputs[f].size(); ++a) {
      if (scene.agents[a].empty()) scene.agents[a] = std::to_string(a);
      const tracker::AgentFrame& af = s.inputs[f][a];
      for (const tracker::Detection& d : af.detections) {
        scene.boxes.push_back(
            {Look::kDetection, af.ego_T_agent.Apply(d.box), static_cast<int>(a), -1, -1, d.score});
      }
    }
  }
  if (f < s.representatives.size()) {
    scene.has_representatives = true;
    for (const tracker::Detection& d : s.representatives[f])
      scene.boxes.push_back({Look::kRepresentative, d.box, -1, -1, -1, d.score});
  }
  return scene;
}

const Sequence* FindSequence(const ReportRun& run, const std::string& name) {
  for (const Sequence& s : run.seqs)
    if (s.entry.name == name) return &s;
  return nullptr;
}

Status WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << text;
  f.close();
  if (!f) return Status::IoError(path.string() + ": cannot write the file");
  return Status::Ok();
}

// Splits "NAME=DIR" (or a bare DIR, named by its last component).
std::pair<std::string, std::string> NamedFolder(const std::string& spec) {
  const size_t eq = spec.find('=');
  if (eq != std::string::npos && eq > 0) return {spec.substr(0, eq), spec.substr(eq + 1)};
  std::string name = fs::path(spec).lexically_normal().filename().string();
  if (name.empty() || name == ".") {
    name = fs::path(spec).lexically_normal().parent_path().filename().string();
  }
  return {name.empty() ? spec : name, spec};
}

// The sequences and result files of a run from `results_dir`: the seqmap's, else `names` with
// the frame range their tracks cover.
Status ReadResults(const std::vector<dataset::SeqmapEntry>& seqmap,
                   const std::vector<std::string>& names, ReportRun* run) {
  if (!seqmap.empty()) {
    for (const auto& e : seqmap) run->seqs.push_back(SequenceOf(e));
  } else {
    for (const std::string& n : names) run->seqs.push_back(SequenceOf({n, 0, 0}));
  }
  for (Sequence& s : run->seqs) {
    CDKF_ASSIGN_OR_RETURN(
        s.results,
        dataset::ReadTrackingFile((fs::path(run->results_dir) / (s.entry.name + ".txt")).string(),
                                  dataset::TrackingFileKind::kResults));
    if (seqmap.empty() && !s.results.empty()) {
      s.entry.first = s.entry.last = s.results.front().frame;
      for (const auto& o : s.results) {
        s.entry.first = std::min(s.entry.first, o.frame);
        s.entry.last = std::max(s.entry.last, o.frame);
      }
    }
  }
  return Status::Ok();
}

// --labels and --det (the options' inputs) for every sequence of `run`.
Status ReadOptionInputs(const ReportArgs& a, const std::vector<AgentInput>& agents,
                        ReportRun* run) {
  std::vector<std::string> dirs;
  for (const AgentInput& ag : agents) {
    run->agents.push_back(ag.name);
    dirs.push_back(ag.dir);
  }
  for (Sequence& s : run->seqs) {
    if (!a.labels.empty()) {
      CDKF_ASSIGN_OR_RETURN(
          s.ground_truth,
          dataset::ReadTrackingFile((fs::path(a.labels) / (s.entry.name + ".txt")).string(),
                                    dataset::TrackingFileKind::kLabels));
    }
    if (!dirs.empty()) {
      CDKF_ASSIGN_OR_RETURN(tracker::AgentFrames per_agent,
                            dataset::ReadAgentFrames(dirs, s.entry));
      s.inputs.assign(static_cast<size_t>(s.entry.num_frames()),
                      std::vector<tracker::AgentFrame>(dirs.size()));
      for (size_t a2 = 0; a2 < dirs.size(); ++a2)
        for (size_t f = 0; f < s.inputs.size(); ++f)
          s.inputs[f][a2].detections = std::move(per_agent[a2][f]);
    }
  }
  run->have_labels = !a.labels.empty();
  std::string note;
  if (!a.labels.empty()) note = "labels " + a.labels;
  for (const AgentInput& ag : agents)
    note += (note.empty() ? "" : ", ") + ("agent " + ag.name + "=" + ag.dir);
  run->inputs_note = note.empty() ? "none given (no ground truth, no detections)" : note;
  return Status::Ok();
}

// A stored run's input frames, as the server stored them, for every sequence of `run`: the
// ground truth (where a frame had it) and every agent's detections with its pose.
Status UseStoredInputs(std::vector<storage::FrameInput> frames, ReportRun* run) {
  std::map<std::string, Sequence*> by_name;
  for (Sequence& s : run->seqs) by_name[s.entry.name] = &s;
  // Without a seqmap the frame range is the stored frames'.
  if (!run->have_seqmap) {
    std::map<std::string, std::pair<int, int>> range;
    for (const storage::FrameInput& f : frames) {
      auto [it, inserted] = range.emplace(f.sequence, std::make_pair(f.frame, f.frame));
      it->second.first = std::min(it->second.first, f.frame);
      it->second.second = std::max(it->second.second, f.frame);
    }
    for (const auto& [name, r] : range)
      if (!by_name.count(name)) run->seqs.push_back(SequenceOf({name, r.first, r.second}));
    by_name.clear();
    for (Sequence& s : run->seqs) {
      by_name[s.entry.name] = &s;
      const auto r = range.find(s.entry.name);
      if (r == range.end()) continue;
      if (s.results.empty()) s.entry = {s.entry.name, r->second.first, r->second.second};
      s.entry.first = std::min(s.entry.first, r->second.first);
      s.entry.last = std::max(s.entry.last, r->second.second);
    }
  }
  size_t agents = 0;
  bool any_gt = false;
  for (Sequence& s : run->seqs) s.inputs.assign(static_cast<size_t>(s.entry.num_frames()), {});
  for (storage::FrameInput& f : frames) {
    auto it = by_name.find(f.sequence);
    if (it == by_name.end()) continue;
    Sequence& s = *it->second;
    if (f.frame < s.entry.first || f.frame > s.entry.last) continue;
    agents = std::max(agents, f.agents.size());
    s.inputs[static_cast<size_t>(f.frame - s.entry.first)] = std::move(f.agents);
    if (f.has_ground_truth) {
      any_gt = true;
      for (eval::TrackingObject& o : f.ground_truth) {
        o.frame = f.frame;
        s.ground_truth.push_back(std::move(o));
      }
    }
  }
  for (Sequence& s : run->seqs)
    for (auto& frame : s.inputs) frame.resize(agents);
  if (run->agents.size() < agents) run->agents.resize(agents);
  run->have_labels = any_gt;
  run->inputs_note = "the run's stored input frames (" + std::to_string(frames.size()) +
                     " frames; " + std::to_string(agents) + " agents" +
                     (any_gt ? ", with ground truth)" : ", no ground truth)");
  return Status::Ok();
}

// The configuration that draws the representatives: --config, --preset, a result folder's
// config.json or a stored run's configuration, else its preset or cdkf.
Status ChooseParams(const ReportArgs& a, ReportRun* run, std::ostream& err) {
  Result<tracker::CdkfParams> params = Status::Internal("unset");
  if (!a.config.empty()) {
    params = dataset::LoadConfigFile(a.config);
    run->params_note = "config " + a.config;
  } else if (const fs::path file = fs::path(run->results_dir) / "config.json";
             run->run_id == 0 && a.preset.empty() && fs::is_regular_file(file)) {
    // A result folder's own configuration, where it keeps one (cdkf track --print-config).
    params = dataset::LoadConfigFile(file.string());
    run->params_note = "config " + file.string();
  } else if (run->run_id != 0 && a.preset.empty() && run->run.contains("config") &&
             run->run["config"].is_object()) {
    params = dataset::ParseConfig(run->run["config"].dump(),
                                  "run " + std::to_string(run->run_id) + "'s stored configuration");
    run->params_note = "the run's configuration";
  } else {
    std::string name = !a.preset.empty()  ? a.preset
                       : run->run_id != 0 ? run->run.value("preset", "")
                                          : "cdkf";
    params = dataset::PresetByName(name);
    if (!params.ok() && a.preset.empty()) {
      err << kPrefix << "warning: run " << run->run_id << "'s preset '" << name
          << "' is not a named preset; the representatives use preset cdkf (give --preset or "
             "--config)\n";
      name = "cdkf";
      params = dataset::PresetByName(name);
    }
    run->params_note = "preset " + name;
  }
  if (!params.ok()) return params.status();
  run->params = *params;
  return Status::Ok();
}

// The stored run: its record and evaluation, its tracks written under `dir` as result files.
int FetchRun(History& history, int64_t id, const std::string& dir, ReportRun* run,
             std::vector<std::string>* names, std::ostream& err) {
  Result<protocol::SummaryReply> reply = history.Summary(id);
  if (!reply.ok()) {
    err << kPrefix << reply.status().message() << "\n";
    return ExitCodeOf(reply.status());
  }
  const json summary = ReplyJson(*reply);
  run->run = summary["run"];
  run->evaluation = summary["evaluation"];
  const json& e = run->evaluation;
  if (std::string why; NotEvaluated(e, &why)) {
    err << kPrefix << "run " << id << " was not evaluated (" << why
        << "): a report needs its metrics\n";
    return kExitUsage;
  }
  if (!e.is_object() || !e.contains("per_sequence")) {
    err << kPrefix << "run " << id << " is " << run->run.value("status", "")
        << ": it has no stored evaluation (not complete)\n";
    return kExitServerError;
  }
  if (run->run.contains("agents") && run->run["agents"].is_array()) {
    for (const json& ag : run->run["agents"]) run->agents.push_back(ag.value("name", ""));
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    err << kPrefix << dir << ": cannot create: " << ec.message() << "\n";
    return kExitUsage;
  }
  for (const auto& [name, v] : e["per_sequence"].items()) {
    Result<protocol::TracksReply> tracks = history.Tracks(protocol::TracksRequest{id, name, -1});
    if (!tracks.ok()) {
      err << kPrefix << tracks.status().message() << "\n";
      return ExitCodeOf(tracks.status());
    }
    std::string text;
    for (const storage::TrackRow& t : tracks->tracks) {  // as cdkf export writes them
      tracker::TrackOutput o;
      o.id = t.track_id;
      o.box = t.box;
      o.info.type = t.type;
      o.info.score = t.score;
      text += dataset::FormatResultLine(t.frame, o);
    }
    if (Status st = dataset::WriteTextFile(dir + "/" + name + ".txt", text); !st.ok()) {
      err << kPrefix << st.message() << "\n";
      return kExitUsage;
    }
    names->push_back(name);
  }
  return kExitOk;
}

// Evaluation, marks and representatives of a loaded run.
Status Analyse(const ReportArgs& a, eval::Protocol protocol, ReportRun* run, std::ostream& err) {
  const bool stored = run->run_id != 0;
  run->can_sweep = run->have_labels;
  const double iou = stored ? run->evaluation.value("iou", 0.25) : a.iou;
  if (!stored) {
    CDKF_RETURN_IF_ERROR(Evaluate(run->seqs, iou, &run->evaluation, &run->sweeps, &run->alphas));
  } else if (run->can_sweep) {
    json local = nullptr;
    CDKF_RETURN_IF_ERROR(Evaluate(run->seqs, iou, &local, &run->sweeps, &run->alphas));
    for (const char* p : kProtocols) {
      if (run->evaluation["overall"].contains(p) &&
          local["overall"][p]["samota"] != run->evaluation["overall"][p]["samota"]) {
        err << kPrefix << "warning: run " << run->run_id << ", protocol " << p
            << ": the tracks evaluate to sAMOTA " << local["overall"][p]["samota"].dump()
            << " against the ground truth, the stored evaluation says "
            << run->evaluation["overall"][p]["samota"].dump()
            << " (other labels or seqmap than the run's?)\n";
      }
    }
  }
  if (run->have_labels) CDKF_RETURN_IF_ERROR(Mark(&run->seqs, iou, protocol));
  for (Sequence& s : run->seqs)
    if (!s.inputs.empty()) s.representatives = RepresentativesOf(run->params, s.inputs);
  return Status::Ok();
}

}  // namespace cdkf::client::report
