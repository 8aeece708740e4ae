// cdkf cv: k-fold cross-validation of tracker configurations over whole sequences of a data set
// (issue 31). Each candidate (a preset, a configuration file, or each point of a parameter grid)
// is tracked on every fold's sequences and evaluated there in both protocols with AB3DMOT's
// metrics and TrackEval's HOTA and IDF1; the table gives each metric's mean and spread (the
// sample standard deviation over the folds). What a candidate learned or fitted is fitted again
// on each fold's training part only: the detection error model (as `cdkf fit-errors` fits it) and
// the learned Kalman filter (by `cdkf-train`, the binary beside this one), so a fold's score never
// comes from a model that saw its sequences.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/dataset/config.h"
#include "cdkf/dataset/error_model_io.h"
#include "cdkf/dataset/eval_json.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/dataset/learned_kf_io.h"
#include "cdkf/dataset/rng.h"
#include "cdkf/dataset/track_confidence_io.h"
#include "cdkf/eval/trackeval.h"
#include "cdkf/eval/tracking_eval.h"
#include "commands.h"
#include "confidence_report.h"
#include "config_grid.h"
#include "table.h"

namespace cdkf::client {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The metrics the table shows, per protocol (keys of SummaryToJson and TrackEvalToJson).
constexpr const char* kTableMetrics[] = {"samota", "amota", "amotp", "mota", "mt",
                                         "ids",    "hota",  "deta",  "assa", "idf1"};
constexpr const char* kProtocols[] = {"ab3dmot", "3d"};

struct Candidate {
  std::string name;  // the preset, the file, or the grid point's label
  json config;       // the full configuration (ConfigToJson)
  bool uses_error_model = false;
  bool learned = false;        // tracker.motion learned
  bool noise_weights = false;  // its learned gain takes the measurement noise
  bool confidence = false;     // a track confidence model (tracker/track_confidence.h)
};

struct Fold {
  std::vector<size_t> test;   // indices into the sequences
  std::vector<size_t> train;  // the others
  int64_t frames = 0;         // [count] frames of its test sequences
};

// What was fitted on a fold's training part (paths in the work folder; "" = not needed).
struct FoldModels {
  std::string error_model;
  std::string weights;        // the learned filter without noise input
  std::string noise_weights;  // with it (trained with the fold's error model)
};

// The data set: sequences with their labels and every agent's detections, read once.
struct Data {
  std::vector<dataset::SeqmapEntry> seqmap;
  std::vector<std::vector<eval::TrackingObject>> labels;  // per sequence
  std::vector<tracker::AgentFrames> agents;               // per sequence [agent][frame]
  std::vector<std::string> agent_names;                   // ego first
};

// Folds of whole sequences: shuffled by `seed` (dataset::Rng, the same on any machine), then
// each sequence to the fold with the fewest frames so far, so folds hold about as many frames.
std::vector<Fold> MakeFolds(const std::vector<dataset::SeqmapEntry>& seqmap, int k, uint64_t seed) {
  std::vector<size_t> order(seqmap.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  dataset::Rng rng(seed);
  for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[rng.UniformInt(i)]);
  std::vector<Fold> folds(static_cast<size_t>(k));
  for (size_t i : order) {
    Fold* least = &folds[0];
    for (Fold& f : folds)
      if (f.frames < least->frames ||
          (f.frames == least->frames && f.test.size() < least->test.size()))
        least = &f;
    least->test.push_back(i);
    least->frames += seqmap[i].num_frames();
  }
  for (Fold& f : folds) {
    std::sort(f.test.begin(), f.test.end());
    for (size_t i = 0; i < seqmap.size(); ++i)
      if (!std::binary_search(f.test.begin(), f.test.end(), i)) f.train.push_back(i);
  }
  return folds;
}

Result<Data> ReadData(const CvArgs& a) {
  Data d;
  CDKF_ASSIGN_OR_RETURN(std::vector<dataset::SeqmapEntry> all,
                        dataset::ReadSeqmap(a.data + "/seqmap.txt"));
  if (a.sequences.empty()) {
    d.seqmap = all;
  } else {
    CDKF_ASSIGN_OR_RETURN(const std::vector<std::string> names,
                          SequencesIn(all, a.sequences, "--sequences"));
    for (const dataset::SeqmapEntry& e : all)
      if (std::find(names.begin(), names.end(), e.name) != names.end()) d.seqmap.push_back(e);
  }
  if (static_cast<int>(d.seqmap.size()) < a.folds) {
    return Status::InvalidArgument(std::to_string(d.seqmap.size()) + " sequences" +
                                   (a.sequences.empty() ? "" : " in " + a.sequences) +
                                   " cannot make " + std::to_string(a.folds) +
                                   " folds of whole sequences (--folds)");
  }
  std::vector<std::string> names = a.agents;
  if (names.empty()) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(a.data + "/detection", ec))
      if (e.is_directory()) names.push_back(e.path().filename().string());
    if (ec) return Status::InvalidArgument(a.data + "/detection: " + ec.message());
    std::sort(names.begin(), names.end(), [](const std::string& x, const std::string& y) {
      return (x == "ego") != (y == "ego") ? x == "ego" : x < y;  // the ego first
    });
  }
  if (names.empty()) return Status::InvalidArgument(a.data + "/detection: no agent folder");
  std::vector<std::string> dirs;
  for (const std::string& n : names) {
    const std::string dir = a.data + "/detection/" + n;
    if (!fs::is_directory(dir)) {
      return Status::InvalidArgument("--agents: " + dir + " is not a directory");
    }
    dirs.push_back(dir);
  }
  d.agent_names = names;
  for (const dataset::SeqmapEntry& e : d.seqmap) {
    CDKF_ASSIGN_OR_RETURN(auto labels,
                          dataset::ReadTrackingFile(a.data + "/label/" + e.name + ".txt",
                                                    dataset::TrackingFileKind::kLabels));
    d.labels.push_back(std::move(labels));
    CDKF_ASSIGN_OR_RETURN(tracker::AgentFrames frames, dataset::ReadAgentFrames(dirs, e));
    d.agents.push_back(std::move(frames));
  }
  return d;
}

Result<Candidate> MakeCandidate(std::string name, const tracker::CdkfParams& params) {
  Candidate c;
  c.name = std::move(name);
  c.config = json::parse(dataset::ConfigToJson(params));
  c.uses_error_model = c.config.value("error_model", std::string("none")) != "none";
  const json& tracker = c.config["tracker"];
  c.learned = tracker.value("motion", std::string("cv")) == "learned";
  c.confidence = c.config.contains("confidence") &&
                 c.config["confidence"].value("model", std::string("none")) != "none";
  if (c.learned) {
    const std::string weights = tracker.value("weights", std::string("builtin"));
    CDKF_ASSIGN_OR_RETURN(filter::LearnedKfWeights w,
                          weights == "builtin"         ? dataset::BuiltinLearnedKf()
                          : weights == "builtin-noise" ? dataset::BuiltinLearnedKfNoise()
                                                       : dataset::ReadLearnedKf(weights));
    c.noise_weights = w.NoiseInput();
  }
  return c;
}

Result<std::vector<Candidate>> Candidates(const CvArgs& a) {
  std::vector<Candidate> out;
  for (const std::string& p : a.presets) {
    CDKF_ASSIGN_OR_RETURN(tracker::CdkfParams params, dataset::PresetByName(p));
    CDKF_ASSIGN_OR_RETURN(Candidate c, MakeCandidate(p, params));
    out.push_back(std::move(c));
  }
  for (const std::string& f : a.configs) {
    CDKF_ASSIGN_OR_RETURN(tracker::CdkfParams params, dataset::LoadConfigFile(f));
    CDKF_ASSIGN_OR_RETURN(Candidate c, MakeCandidate(f, params));
    out.push_back(std::move(c));
  }
  if (!a.grid.empty()) {
    CDKF_ASSIGN_OR_RETURN(std::vector<GridPoint> points, ReadGrid(a.grid));
    for (const GridPoint& p : points) {
      CDKF_ASSIGN_OR_RETURN(tracker::CdkfParams params, dataset::ParseConfig(p.config, a.grid));
      CDKF_ASSIGN_OR_RETURN(Candidate c, MakeCandidate(p.preset + ": " + p.label, params));
      out.push_back(std::move(c));
    }
  }
  if (out.empty()) {
    CDKF_ASSIGN_OR_RETURN(tracker::CdkfParams params, dataset::PresetByName("cdkf"));
    CDKF_ASSIGN_OR_RETURN(Candidate c, MakeCandidate("cdkf", params));
    out.push_back(std::move(c));
  }
  return out;
}

std::string Names(const Data& d, const std::vector<size_t>& idx, const char* sep) {
  std::string s;
  for (size_t i : idx) s += (s.empty() ? "" : sep) + d.seqmap[i].name;
  return s;
}

// The cdkf-train beside this program (build/bin, or an installed bin folder); "" when none.
std::string TrainerPath() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return "";
  const fs::path trainer = self.parent_path() / "cdkf-train";
  return fs::exists(trainer, ec) ? trainer.string() : "";
}

// Runs `argv` (argv[0] a path) with its output into the file `log`; its exit status, or an
// IoError when it cannot be started.
Result<int> RunProgram(const std::vector<std::string>& argv, const std::string& log) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  std::vector<char*> args;
  for (const std::string& x : argv) args.push_back(const_cast<char*>(x.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0].c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return Status::IoError(argv[0] + ": cannot start: " + std::strerror(rc));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Fits what the candidates need on fold `k`'s training part, into `dir`.
Result<FoldModels> FitFold(const CvArgs& a, const Data& d, const Fold& fold, size_t k,
                           bool need_error_model, bool need_weights, bool need_noise_weights,
                           const std::string& dir, std::ostream& err) {
  FoldModels m;
  std::vector<std::string> train;
  for (size_t i : fold.train) train.push_back(d.seqmap[i].name);
  const std::string what = "fold " + std::to_string(k + 1);
  if (need_error_model || need_noise_weights) {
    CDKF_ASSIGN_OR_RETURN(std::vector<ErrorSample> samples,
                          dataset::ErrorSamplesFromDataset(a.data, train));
    ErrorFitOptions options;
    options.cooperative_range = false;  // as cdkf fit-errors fits models/error_model.json
    Result<DetectionErrorModel> model = FitErrorModel(samples, options);
    if (!model.ok()) return model.status().WithPrefix(what + ": fit the error model");
    m.error_model = dir + "/error_model.json";
    const json fit = {{"by", "cdkf cv"}, {"train", train}};
    CDKF_RETURN_IF_ERROR(
        dataset::WriteTextFile(m.error_model, dataset::ErrorModelToJson(*model, fit.dump())));
  }
  // The learned filter: cdkf-train on the training part, choosing its epoch on every fifth of
  // those sequences (by name), never on the fold's own.
  std::vector<std::string> fit, choose;
  for (size_t i = 0; i < train.size(); ++i) (i % 5 == 4 ? choose : fit).push_back(train[i]);
  if (choose.empty() && fit.size() >= 2) {  // fewer than five: the last one
    choose.push_back(fit.back());
    fit.pop_back();
  }
  auto join = [](const std::vector<std::string>& v) {
    std::string s;
    for (const std::string& x : v) s += (s.empty() ? "" : ",") + x;
    return s;
  };
  for (const bool noise : {false, true}) {
    if (!(noise ? need_noise_weights : need_weights)) continue;
    if (choose.empty()) {
      return Status::InvalidArgument(what + ": a training part of " + std::to_string(train.size()) +
                                     " sequence cannot refit the learned filter (it needs one to "
                                     "train on and one to choose the epoch on): use fewer folds");
    }
    const std::string trainer = TrainerPath();
    if (trainer.empty()) {
      return Status::InvalidArgument(
          "a candidate uses the learned filter, and cdkf-train (which refits it on each fold's "
          "training part) is not built beside cdkf (it needs libtorch); give --refit "
          "error-model to keep the candidates' weights, which then may have seen the folds' "
          "sequences");
    }
    const std::string out = dir + (noise ? "/learned_kf_noise.bin" : "/learned_kf.bin");
    const std::string log = out + ".log";
    std::vector<std::string> argv = {trainer,
                                     "--data",
                                     a.data,
                                     "--out",
                                     out,
                                     "--seed",
                                     std::to_string(a.seed),
                                     "--epochs",
                                     std::to_string(a.train_epochs),
                                     "--threads",
                                     std::to_string(std::max(1, a.jobs)),
                                     "--train-sequences",
                                     join(fit),
                                     "--val-sequences",
                                     join(choose)};
    if (noise) {
      argv.push_back("--error-model");
      argv.push_back(m.error_model);
    }
    err << "cdkf cv: " << what << ": training the learned filter" << (noise ? " (noise-aware)" : "")
        << " on " << fit.size() << " sequences (epoch chosen on " << choose.size() << "), "
        << a.train_epochs << " epochs; log " << log << "\n";
    CDKF_ASSIGN_OR_RETURN(const int code, RunProgram(argv, log));
    if (code != 0) {
      std::ifstream in(log);
      std::stringstream tail;
      tail << in.rdbuf();
      std::string text = tail.str();
      if (text.size() > 600) text = text.substr(text.size() - 600);
      return Status::IoError(what + ": cdkf-train failed (exit " + std::to_string(code) +
                             "): " + text);
    }
    (noise ? m.noise_weights : m.weights) = out;
  }
  return m;
}

// The candidate's configuration with the fold's fitted models in place of its own; its track
// confidence model (when it has one and models are refitted) is fitted on the fold's training
// part from the tracks of this configuration with the confidence off, into `dir`, and its
// calibration on the fold's test part goes to *calibration.
Result<tracker::CdkfParams> FoldConfig(const Candidate& c, const FoldModels& m, bool refit_models,
                                       bool refit_weights, const CvArgs& a, const Data& d,
                                       const Fold& fold, const std::string& dir,
                                       std::optional<tracker::ConfidenceCalibration>* calibration) {
  json config = c.config;
  if (refit_models && c.uses_error_model) config["error_model"] = m.error_model;
  if (refit_weights && c.learned) {
    config["tracker"]["weights"] = c.noise_weights ? m.noise_weights : m.weights;
  }
  config.erase("error_model_sha256");
  if (config.contains("tracker")) config["tracker"].erase("weights_sha256");
  if (config.contains("confidence")) config["confidence"].erase("model_sha256");
  if (refit_models && c.confidence) {
    json off = config;
    off.erase("confidence");
    CDKF_ASSIGN_OR_RETURN(tracker::CdkfParams tracking,
                          dataset::ParseConfig(off.dump(), "candidate " + c.name));
    std::vector<std::string> train;
    for (size_t i : fold.train) train.push_back(d.seqmap[i].name);
    CDKF_ASSIGN_OR_RETURN(std::vector<tracker::ConfidenceSample> samples,
                          dataset::ConfidenceSamplesFromDataset(a.data, train, tracking, a.iou));
    Result<tracker::TrackConfidenceModel> model = tracker::FitTrackConfidence(samples);
    if (!model.ok())
      return model.status().WithPrefix("candidate " + c.name + ": fit the confidence");
    // Its calibration on the fold's held-out sequences, against the training true rate.
    std::vector<std::string> test;
    for (size_t i : fold.test) test.push_back(d.seqmap[i].name);
    CDKF_ASSIGN_OR_RETURN(std::vector<tracker::ConfidenceSample> held_out,
                          dataset::ConfidenceSamplesFromDataset(a.data, test, tracking, a.iou));
    *calibration = tracker::CalibrateTrackConfidence(*model, held_out, TrueRate(samples));
    std::string file = c.name;
    for (char& ch : file)
      if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
    file = dir + "/confidence-" + file.substr(0, 80) + ".json";
    const json fit = {{"by", "cdkf cv"}, {"train", train}};
    CDKF_RETURN_IF_ERROR(
        dataset::WriteTextFile(file, dataset::TrackConfidenceToJson(*model, fit.dump())));
    config["confidence"]["model"] = file;
  }
  return dataset::ParseConfig(config.dump(), "candidate " + c.name);
}

// Tracks the fold's sequences and evaluates them: {"ab3dmot": {...}, "3d": {...}}, each with
// AB3DMOT's metrics (SummaryToJson) and TrackEval's HOTA and identity metrics.
Result<json> ScoreFold(const tracker::CdkfParams& params, const Data& d, const Fold& fold,
                       const CvArgs& a) {
  std::vector<eval::SequenceData> sequences;
  int next_id = 1;  // carried across sequences, as cdkf track does
  for (size_t i : fold.test) {
    const dataset::SeqmapEntry& e = d.seqmap[i];
    eval::SequenceData s;
    s.name = e.name;
    s.num_frames = e.num_frames();
    s.ground_truth = d.labels[i];
    const auto outputs = tracker::TrackSequence(params, d.agents[i], &next_id);
    for (size_t f = 0; f < outputs.size(); ++f)
      for (const tracker::TrackOutput& t : outputs[f])
        s.results.push_back(dataset::ToResultObject(e.first + static_cast<int>(f), t));
    sequences.push_back(std::move(s));
  }
  eval::TrackEvalOptions te;
  te.object_class = a.object_class;
  te.clear = false;
  CDKF_ASSIGN_OR_RETURN(eval::TrackEvalSplit split, eval::EvaluateTrackEval(sequences, te));
  const json trackeval = dataset::TrackEvalToJson(split.overall, true, true, false);
  json out;
  for (const char* p : kProtocols) {
    eval::EvalOptions options;
    CDKF_ASSIGN_OR_RETURN(options.protocol, eval::ParseProtocol(p));
    options.min_iou = a.iou;
    options.object_class = a.object_class;
    CDKF_ASSIGN_OR_RETURN(eval::EvalSummary summary, eval::EvaluateTracking(sequences, options));
    json m = dataset::SummaryToJson(summary, false);
    m.update(trackeval);
    out[p] = std::move(m);
  }
  return out;
}

double Round2(double v) { return std::round(v * 100.0) / 100.0; }

// Mean and sample standard deviation over the folds of every numeric metric.
void Aggregate(const std::vector<json>& folds, json* mean, json* spread) {
  *mean = json::object();
  *spread = json::object();
  for (const char* p : kProtocols) {
    json mp = json::object(), sp = json::object();
    for (const auto& [key, first] : folds[0][p].items()) {
      if (!first.is_number() || key.find("_exact") != std::string::npos) continue;
      double sum = 0;
      for (const json& f : folds) sum += f[p][key].get<double>();
      const double n = static_cast<double>(folds.size());
      const double mu = sum / n;
      double ss = 0;
      for (const json& f : folds) ss += std::pow(f[p][key].get<double>() - mu, 2);
      mp[key] = Round2(mu);
      sp[key] = Round2(folds.size() > 1 ? std::sqrt(ss / (n - 1)) : 0.0);
    }
    (*mean)[p] = std::move(mp);
    (*spread)[p] = std::move(sp);
  }
}

std::string MeanAndSpread(const json& mean, const json& spread, const char* key) {
  if (!mean.contains(key)) return "n/a";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.2f ± %.2f", mean[key].get<double>(), spread[key].get<double>());
  return buf;
}

// Which models are refitted on each fold's training part (--refit), and which of them some
// candidate needs: the error model, the learned filter's weights, its noise weights.
struct Refits {
  bool models = false;   // --refit all or error-model
  bool weights = false;  // --refit all
  bool error_model = false, filter = false, noise_filter = false;
  bool any() const { return error_model || filter || noise_filter; }
};
Refits RefitsOf(const CvArgs& a, const std::vector<Candidate>& candidates) {
  Refits r;
  r.models = a.refit != "none";
  r.weights = a.refit == "all";
  for (const Candidate& c : candidates) {
    r.error_model = r.error_model || (r.models && c.uses_error_model);
    r.filter = r.filter || (r.weights && c.learned && !c.noise_weights);
    r.noise_filter = r.noise_filter || (r.weights && c.learned && c.noise_weights);
  }
  return r;
}

// A temporary folder, removed with what it holds when this goes ("" for none).
struct RemovedAtExit {
  std::string dir;
  ~RemovedAtExit() {
    std::error_code ec;
    if (!dir.empty()) fs::remove_all(dir, ec);
  }
};

// The work folder of the refitted models: --work-dir, else a new temporary one (*temporary).
Result<std::string> MakeWorkFolder(const CvArgs& a, bool* temporary) {
  *temporary = a.work_dir.empty();
  if (!*temporary) return a.work_dir;
  std::string pattern = (fs::temp_directory_path() / "cdkf-cv-XXXXXX").string();
  if (::mkdtemp(pattern.data()) == nullptr) {
    return Status::IoError("cannot create a temporary folder under " +
                           fs::temp_directory_path().string());
  }
  return pattern;
}

// The folder of fold k's models under the work folder.
std::string FoldDir(const std::string& work, size_t k) {
  return work + "/fold-" + std::to_string(k + 1);
}

// Creates each fold's folder and refits there the models some candidate needs.
Result<std::vector<FoldModels>> FitFolds(const CvArgs& a, const Data& d,
                                         const std::vector<Fold>& folds, const Refits& refits,
                                         const std::string& work, std::ostream& err) {
  std::vector<FoldModels> models(folds.size());
  for (size_t k = 0; k < folds.size(); ++k) {
    const std::string dir = FoldDir(work, k);
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) return Status::IoError(dir + ": cannot create: " + ec.message());
    if (!refits.any()) continue;
    CDKF_ASSIGN_OR_RETURN(models[k], FitFold(a, d, folds[k], k, refits.error_model, refits.filter,
                                             refits.noise_filter, dir, err));
  }
  return models;
}

// The scores of every (candidate, fold), candidate-major, and the calibration of each fold's
// refitted confidence model.
struct Scores {
  std::vector<json> metrics;
  std::vector<std::optional<tracker::ConfidenceCalibration>> calibrations;
};

// Scores every (candidate, fold), `--jobs` at a time, with progress on stderr; the first
// failure names its candidate and fold.
Result<Scores> ScoreAll(const CvArgs& a, const Data& d, const std::vector<Candidate>& candidates,
                        const std::vector<Fold>& folds, const std::vector<FoldModels>& models,
                        const Refits& refits, const std::string& work, std::ostream& err) {
  const size_t n_jobs = candidates.size() * folds.size();
  std::vector<Result<json>> scores(n_jobs, Status::Internal("not scored"));
  Scores s;
  s.calibrations.resize(n_jobs);
  std::atomic<size_t> next{0}, done{0};
  std::mutex err_mu;
  auto worker = [&] {
    for (size_t j; (j = next.fetch_add(1)) < n_jobs;) {
      const Candidate& c = candidates[j / folds.size()];
      const size_t k = j % folds.size();
      Result<tracker::CdkfParams> params =
          FoldConfig(c, models[k], refits.models, refits.weights, a, d, folds[k], FoldDir(work, k),
                     &s.calibrations[j]);
      scores[j] = params.ok() ? ScoreFold(*params, d, folds[k], a) : Result<json>(params.status());
      std::lock_guard<std::mutex> l(err_mu);
      err << "cdkf cv: " << ++done << "/" << n_jobs << ": " << c.name << ", fold " << k + 1 << " ("
          << folds[k].test.size() << " sequences)\n";
    }
  };
  std::vector<std::thread> threads;
  for (int t = 0; t < std::min<int>(a.jobs, static_cast<int>(n_jobs)); ++t)
    threads.emplace_back(worker);
  for (std::thread& t : threads) t.join();
  for (size_t j = 0; j < n_jobs; ++j) {
    if (!scores[j].ok()) {
      return scores[j].status().WithPrefix(candidates[j / folds.size()].name + ", fold " +
                                           std::to_string(j % folds.size() + 1));
    }
    s.metrics.push_back(*scores[j]);
  }
  return s;
}

// The folds as --json has them: each one's test sequences and frames.
json FoldsJson(const Data& d, const std::vector<Fold>& folds) {
  json folds_json = json::array();
  for (size_t k = 0; k < folds.size(); ++k) {
    json test = json::array();
    for (size_t i : folds[k].test) test.push_back(d.seqmap[i].name);
    folds_json.push_back({{"fold", k + 1}, {"test", test}, {"frames", folds[k].frames}});
  }
  return folds_json;
}

// The candidates as --json has them: each one's configuration, what was refitted, each fold's
// metrics (and calibration), their mean and spread; per candidate with a refitted confidence
// model its calibration over the held-out folds in (*pooled)[c].
json CandidatesJson(const std::vector<Candidate>& candidates, size_t n_folds, const Scores& s,
                    const Refits& refits,
                    std::vector<std::optional<tracker::ConfidenceCalibration>>* pooled) {
  json cands = json::array();
  pooled->assign(candidates.size(), std::nullopt);
  for (size_t c = 0; c < candidates.size(); ++c) {
    const Candidate& cand = candidates[c];
    std::vector<json> per_fold;
    std::vector<tracker::ConfidenceCalibration> held_out;
    json fold_rows = json::array();
    for (size_t k = 0; k < n_folds; ++k) {
      const size_t j = c * n_folds + k;
      per_fold.push_back(s.metrics[j]);
      fold_rows.push_back({{"fold", k + 1}, {"metrics", per_fold.back()}});
      if (s.calibrations[j]) {
        held_out.push_back(*s.calibrations[j]);
        fold_rows.back()["calibration"] = CalibrationJson(*s.calibrations[j]);
      }
    }
    json mean, spread;
    Aggregate(per_fold, &mean, &spread);
    if (!held_out.empty()) (*pooled)[c] = tracker::PoolCalibrations(held_out);
    cands.push_back({{"name", cand.name},
                     {"config", cand.config},
                     {"refitted",
                      {{"error_model", refits.models && cand.uses_error_model},
                       {"learned_filter", refits.weights && cand.learned},
                       {"confidence", refits.models && cand.confidence}}},
                     {"folds", fold_rows},
                     {"mean", mean},
                     {"spread", spread}});
    if ((*pooled)[c]) cands.back()["calibration"] = CalibrationJson(*(*pooled)[c]);
  }
  return cands;
}

// The table: a row per candidate and protocol (mean ± sd), with --per-fold each fold's row.
void PrintCvTable(const CvArgs& a, const json& cands, std::ostream& out) {
  std::vector<Table::Column> columns = {{"candidate", true}, {"protocol", true}};
  if (a.per_fold) columns.push_back({"fold", true});
  for (const char* key : kTableMetrics) {
    const auto m =
        std::find_if(std::begin(dataset::kSummaryMetrics), std::end(dataset::kSummaryMetrics),
                     [&](const dataset::MetricInfo& i) { return std::string(i.key) == key; });
    columns.push_back({m != std::end(dataset::kSummaryMetrics) ? m->label : key});
  }
  Table table(columns);
  for (const json& c : cands) {
    for (const char* p : kProtocols) {
      std::vector<std::string> cells = {c["name"], p};
      if (a.per_fold) cells.push_back("mean ± sd");
      for (const char* key : kTableMetrics)
        cells.push_back(MeanAndSpread(c["mean"][p], c["spread"][p], key));
      table.Add(cells);
      if (!a.per_fold) continue;
      for (const json& f : c["folds"]) {
        std::vector<std::string> row = {c["name"], p, std::to_string(f["fold"].get<int>())};
        for (const char* key : kTableMetrics) {
          const json& v = f["metrics"][p].contains(key) ? f["metrics"][p][key] : json();
          char buf[32];
          std::snprintf(buf, sizeof buf, v.is_number_integer() ? "%.0f" : "%.2f",
                        v.is_number() ? v.get<double>() : NAN);
          row.push_back(buf);
        }
        table.Add(row);
      }
    }
  }
  table.Print(out);
}

// The cross-validation as text: the folds, the table, the pooled confidence calibrations and
// what became of the learned filter's weights.
void PrintCv(const CvArgs& a, const Data& d, const std::vector<Candidate>& candidates,
             const std::vector<Fold>& folds, const Refits& refits, int64_t frames,
             const json& cands,
             const std::vector<std::optional<tracker::ConfidenceCalibration>>& pooled,
             std::ostream& out) {
  out << "cdkf cv: " << folds.size() << " folds of " << d.seqmap.size() << " sequences (" << frames
      << " frames, seed " << a.seed << "), class " << a.object_class << ", 3D IoU >= " << a.iou
      << ", refit " << a.refit << "\n";
  for (size_t k = 0; k < folds.size(); ++k) {
    out << "  fold " << k + 1 << ": " << Names(d, folds[k].test, " ") << " (" << folds[k].frames
        << " frames)\n";
  }
  PrintCvTable(a, cands, out);
  out << "(mean ± sample standard deviation over the folds; percentages but IDS; MOTA, MT and "
         "IDS at each fold's best threshold; HOTA, DetA, AssA and IDF1 are TrackEval's, the same "
         "in both protocols)\n";
  for (size_t c = 0; c < candidates.size(); ++c) {
    if (!pooled[c]) continue;
    out << "\nThe confidence model of " << candidates[c].name
        << " on the held-out folds (each fold's model fitted on its training part; "
        << pooled[c]->samples << " track-frames):\n";
    PrintCalibration(out, *pooled[c]);
  }
  if (refits.weights && (refits.filter || refits.noise_filter)) {
    out << "(the learned filter was trained again on each fold's training part with cdkf-train)\n";
  } else if (std::any_of(candidates.begin(), candidates.end(),
                         [](const Candidate& c) { return c.learned; })) {
    out << "(the learned filter's weights were kept as given: they may have been trained on "
           "the folds' sequences)\n";
  }
}

}  // namespace

void RegisterCv(CLI::App& app, CvArgs& args, int& exit_code) {
  CLI::App* cmd = app.add_subcommand(
      "cv",
      "Cross-validate tracker configurations over folds of whole sequences: each metric's mean "
      "and spread in both protocols, HOTA and IDF1; fitted models refitted on each fold's "
      "training part");
  cmd->add_option("--data", args.data,
                  "Data set in the V2V4Real layout: seqmap.txt, label/, detection/<agent>/")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--sequences", args.sequences,
                  "Only the sequences FIRST-LAST (names, inclusive), e.g. 0000-0025");
  cmd->add_option("--agents", args.agents,
                  "Agents (folders under detection/, ego first; default: all, the ego first)")
      ->delimiter(',');
  cmd->add_option("--preset", args.presets, "A candidate preset (repeatable)")
      ->check(CLI::IsMember(dataset::PresetNames()));
  cmd->add_option("--config", args.configs, "A candidate configuration file (repeatable)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--config-grid", args.grid,
                  "Every point of a parameter grid as a candidate (the file of cdkf sweep)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--folds", args.folds, "Folds of whole sequences")->check(CLI::Range(2, 100));
  cmd->add_option("--seed", args.seed, "Seed of the folds (and of refitted models)");
  cmd->add_option("--refit", args.refit,
                  "all: refit the error model and the learned filter on each fold's training "
                  "part; error-model: only the error model (the filter's weights as given); "
                  "none: the candidates' models as given")
      ->check(CLI::IsMember({"all", "error-model", "none"}));
  cmd->add_option("--train-epochs", args.train_epochs,
                  "Epochs of each refit of the learned filter (cdkf-train)")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--iou", args.iou, "3D IoU threshold of a match (inclusive)")
      ->check(CLI::Range(1e-9, 1.0));
  cmd->add_option("--class", args.object_class, "Object class to evaluate")
      ->check(CLI::IsMember({"car", "pedestrian", "cyclist"}));
  cmd->add_option("--jobs", args.jobs, "Candidates and folds scored in parallel")
      ->check(CLI::Range(1, 64));
  cmd->add_option("--work-dir", args.work_dir,
                  "Keep the refitted models in this folder (default: a temporary one, removed)");
  cmd->add_flag("--per-fold", args.per_fold, "Also print each fold's metrics");
  cmd->add_flag("--json", args.json, "Print one JSON object (schema/json/cv.schema.json)");
  cmd->callback([&args, &exit_code]() { exit_code = RunCv(args, std::cout, std::cerr); });
}

// Reads the candidates and the data, cuts the folds, refits the models on each fold's training
// part, scores every (candidate, fold) and prints the means and spreads.
int RunCv(const CvArgs& a, std::ostream& out, std::ostream& err) {
  auto fail = [&](const Status& st) {
    err << "cdkf cv: " << st.message() << "\n";
    return 2;
  };
  Result<std::vector<Candidate>> candidates = Candidates(a);
  if (!candidates.ok()) return fail(candidates.status());
  Result<Data> data = ReadData(a);
  if (!data.ok()) return fail(data.status());
  const Data& d = *data;
  const std::vector<Fold> folds = MakeFolds(d.seqmap, a.folds, a.seed);
  const Refits refits = RefitsOf(a, *candidates);
  bool temporary = false;
  Result<std::string> work = MakeWorkFolder(a, &temporary);
  if (!work.ok()) return fail(work.status());
  const RemovedAtExit cleanup{temporary ? *work : ""};
  Result<std::vector<FoldModels>> models = FitFolds(a, d, folds, refits, *work, err);
  if (!models.ok()) return fail(models.status());
  Result<Scores> scores = ScoreAll(a, d, *candidates, folds, *models, refits, *work, err);
  if (!scores.ok()) return fail(scores.status());
  int64_t frames = 0;
  for (const dataset::SeqmapEntry& e : d.seqmap) frames += e.num_frames();
  std::vector<std::optional<tracker::ConfidenceCalibration>> pooled;
  const json cands = CandidatesJson(*candidates, folds.size(), *scores, refits, &pooled);
  if (a.json) {  // schema/json/cv.schema.json
    out << json{{"data", a.data},     {"agents", d.agent_names}, {"sequences", d.seqmap.size()},
                {"frames", frames},   {"seed", a.seed},          {"refit", a.refit},
                {"iou", a.iou},       {"class", a.object_class}, {"folds", FoldsJson(d, folds)},
                {"candidates", cands}}
               .dump()
        << "\n";
    return 0;
  }
  PrintCv(a, d, *candidates, folds, refits, frames, cands, pooled, out);
  return 0;
}

}  // namespace cdkf::client
