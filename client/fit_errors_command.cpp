// cdkf fit-errors: fits the detection localization error model (core/fusion/error_model.h) on
// the training sequences of a data set with ground truth, reports how well it explains held-out
// sequences, and writes the model file the pipeline loads ("error_model" in a configuration).
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "cdkf/dataset/error_model_io.h"
#include "cdkf/dataset/kitti_io.h"
#include "commands.h"

namespace cdkf::client {

namespace {

// The model with range and score switched off: one sigma per component (the comparison that
// says what the features buy).
DetectionErrorModel ConstantOnly(const std::vector<ErrorSample>& samples,
                                 const ErrorFitOptions& options) {
  std::vector<ErrorSample> flat = samples;
  for (ErrorSample& s : flat) {
    s.range = 0;
    s.score = 1;
  }
  Result<DetectionErrorModel> m = FitErrorModel(flat, options);
  return m.ok() ? *m : DetectionErrorModel{};
}

void PrintTable(std::ostream& out, const DetectionErrorModel& model,
                const std::array<ErrorCalibration, 2>& train,
                const std::array<ErrorCalibration, 2>& val,
                const std::array<ErrorCalibration, 2>& val_constant) {
  char line[256];
  const char* who[2] = {"ego", "cooperative"};
  out << "| agent | component | a | b [1/m] | c | rms error (val) | rms sigma (val) | "
         "within 1 sigma (train / val) | NLL val (model / constant) |\n";
  out << "|---|---|---|---|---|---|---|---|---|\n";
  for (int g = 0; g < 2; ++g) {
    const AgentErrorModel& m = g == 0 ? model.ego : model.cooperative;
    for (int k = 0; k < kErrorDim; ++k) {
      std::snprintf(line, sizeof(line),
                    "| %s | %s | %.4f | %.5f | %.4f | %.3f | %.3f | %.3f / %.3f | %.3f / %.3f |\n",
                    who[g], kErrorComponentNames[k], m.line[k].a, m.line[k].b, m.line[k].c,
                    val[g].rms_error[k], val[g].rms_sigma[k], train[g].within_1sigma[k],
                    val[g].within_1sigma[k], val[g].mean_nll[k], val_constant[g].mean_nll[k]);
      out << line;
    }
  }
}

}  // namespace

Result<std::vector<std::string>> SequencesIn(const std::vector<dataset::SeqmapEntry>& seqmap,
                                             const std::string& range, const char* option) {
  const size_t dash = range.find('-');
  if (dash == std::string::npos || dash == 0 || dash + 1 == range.size()) {
    return Status::InvalidArgument(std::string(option) + " '" + range +
                                   "': expected FIRST-LAST, e.g. 0000-0025");
  }
  const std::string lo = range.substr(0, dash), hi = range.substr(dash + 1);
  std::vector<std::string> out;
  for (const auto& e : seqmap)
    if (e.name >= lo && e.name <= hi) out.push_back(e.name);
  if (out.empty())
    return Status::InvalidArgument(std::string(option) + " '" + range +
                                   "': no sequence of the seqmap");
  return out;
}

void AddFitOptions(CLI::App* cmd, std::string* data, std::string* train, std::string* validate,
                   std::string* out, bool* json) {
  cmd->add_option("--data", *data,
                  "Data set in the V2V4Real layout (label/, detection/<agent>/, seqmap.txt)")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--train", *train, "Sequences to fit on, FIRST-LAST")->capture_default_str();
  cmd->add_option("--validate", *validate, "Held-out sequences to report, FIRST-LAST")
      ->capture_default_str();
  cmd->add_option("--out", *out, "Write the model file here (JSON)");
  cmd->add_flag("--json", *json, "Print the model and its calibration as JSON");
}

void RegisterFitErrors(CLI::App& app, FitErrorsArgs& args, int& exit_code) {
  CLI::App* cmd = app.add_subcommand(
      "fit-errors",
      "Fit the detections' localization error model (sigma per box component from agent, range, "
      "score and size) on sequences with ground truth");
  AddFitOptions(cmd, &args.data, &args.train, &args.validate, &args.out, &args.json);
  cmd->add_option("--min-iou", args.min_iou, "3D IoU of a detection-truth match")
      ->check(CLI::Range(0.01, 1.0))
      ->capture_default_str();
  cmd->add_option("--cooperative-range", args.cooperative_range,
                  "Fit a range term for the cooperative agents (false: score only; the data "
                  "set's ranges of those agents are measured from the ego)")
      ->capture_default_str();
  cmd->callback([&args, &exit_code]() { exit_code = RunFitErrors(args, std::cout, std::cerr); });
}

int RunFitErrors(const FitErrorsArgs& args, std::ostream& out, std::ostream& err) {
  auto fail = [&](const Status& st) {
    err << "cdkf fit-errors: " << st.message() << "\n";
    return 2;
  };
  auto seqmap = dataset::ReadSeqmap(args.data + "/seqmap.txt");
  if (!seqmap.ok()) return fail(seqmap.status());
  auto train = SequencesIn(*seqmap, args.train, "--train");
  if (!train.ok()) return fail(train.status());
  auto val = SequencesIn(*seqmap, args.validate, "--validate");
  if (!val.ok()) return fail(val.status());
  auto train_samples = dataset::ErrorSamplesFromDataset(args.data, *train, args.min_iou);
  if (!train_samples.ok()) return fail(train_samples.status());
  auto val_samples = dataset::ErrorSamplesFromDataset(args.data, *val, args.min_iou);
  if (!val_samples.ok()) return fail(val_samples.status());
  ErrorFitOptions options;
  options.cooperative_range = args.cooperative_range;
  Result<DetectionErrorModel> model = FitErrorModel(*train_samples, options);
  if (!model.ok()) return fail(model.status());
  const auto cal_train = CalibrateErrorModel(*model, *train_samples);
  const auto cal_val = CalibrateErrorModel(*model, *val_samples);
  const auto cal_constant =
      CalibrateErrorModel(ConstantOnly(*train_samples, options), *val_samples);

  nlohmann::ordered_json fit = {
      {"data", args.data},
      {"train", args.train},
      {"validate", args.validate},
      {"min_iou", args.min_iou},
      {"trim_sigmas", options.trim_sigmas},
      {"trim_iterations", options.trim_iterations},
      {"cooperative_range", options.cooperative_range},
      {"range_reference",
       "ground-plane distance from the detecting agent's sensor; for data sets without agent "
       "poses (V2V4Real) from the ego"},
      {"train_samples", train_samples->size()},
      {"validate_samples", val_samples->size()}};
  nlohmann::ordered_json calibration;
  const char* who[2] = {"ego", "cooperative"};
  for (int g = 0; g < 2; ++g) {
    nlohmann::ordered_json c;
    for (int k = 0; k < kErrorDim; ++k) {
      c[kErrorComponentNames[k]] = {{"rms_error", cal_val[g].rms_error[k]},
                                    {"rms_sigma", cal_val[g].rms_sigma[k]},
                                    {"within_1sigma", cal_val[g].within_1sigma[k]},
                                    {"nll", cal_val[g].mean_nll[k]},
                                    {"nll_constant", cal_constant[g].mean_nll[k]}};
    }
    calibration[who[g]] = c;
  }
  fit["validation"] = calibration;
  if (!args.out.empty()) {
    Status st = dataset::WriteTextFile(args.out, dataset::ErrorModelToJson(*model, fit.dump()));
    if (!st.ok()) return fail(st);
  }
  if (args.json) {
    out << dataset::ErrorModelToJson(*model, fit.dump());
    return 0;
  }
  out << "cdkf fit-errors: " << train_samples->size() << " matched detections on " << args.train
      << ", " << val_samples->size() << " held out on " << args.validate
      << " (IoU >= " << args.min_iou << ")\n";
  out << "log sigma = a + b range + c (1 - score); l, w, h relative to the box size; NLL per "
         "sample "
         "(lower is better), constant = the same fit without range and score\n\n";
  PrintTable(out, *model, cal_train, cal_val, cal_constant);
  if (!args.out.empty()) out << "\nwrote " << args.out << "\n";
  return 0;
}

}  // namespace cdkf::client
