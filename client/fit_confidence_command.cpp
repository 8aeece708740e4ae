// cdkf fit-confidence: fits the track confidence model (core/tracker/track_confidence.h) on the
// tracks of a candidate configuration over the training sequences of a data set with ground
// truth, reports its calibration on held-out sequences, and writes the model file a
// configuration loads ("confidence": {"model": PATH}).
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/dataset/text_fields.h"
#include "cdkf/dataset/track_confidence_io.h"
#include "commands.h"
#include "confidence_report.h"
#include "progress.h"

namespace cdkf::client {

void RegisterFitConfidence(CLI::App& app, FitConfidenceArgs& args, int& exit_code) {
  CLI::App* cmd = app.add_subcommand(
      "fit-confidence",
      "Fit the track confidence model (the probability that an output track is a true object) "
      "on the tracks of a configuration over sequences with ground truth");
  AddFitOptions(cmd, &args.data, &args.train, &args.validate, &args.out, &args.json);
  cmd->add_option("--preset", args.preset, PresetHelp())
      ->check(CLI::IsMember(dataset::PresetNames()))
      ->capture_default_str();
  cmd->add_option("--config", args.config,
                  "JSON tracker configuration (overrides --preset); its confidence model is "
                  "switched off for the fit")
      ->check(CLI::ExistingFile);
  cmd->add_option("--min-iou", args.min_iou, "3D IoU of a track-truth match (a true track)")
      ->check(CLI::Range(0.01, 1.0))
      ->capture_default_str();
  cmd->add_option("--l2", args.l2, "L2 penalty on the standardized weights (per sample)")
      ->check(CLI::Range(1e-12, 1e3))
      ->capture_default_str();
  cmd->callback(
      [&args, &exit_code]() { exit_code = RunFitConfidence(args, std::cout, std::cerr); });
}

int RunFitConfidence(const FitConfidenceArgs& args, std::ostream& out, std::ostream& err) {
  auto fail = [&](const Status& st) {
    err << "cdkf fit-confidence: " << st.message() << "\n";
    return 2;
  };
  Result<tracker::CdkfParams> params = args.config.empty() ? dataset::PresetByName(args.preset)
                                                           : dataset::LoadConfigFile(args.config);
  if (!params.ok()) return fail(params.status());
  params->confidence = tracker::TrackConfidenceParams{};  // the candidate's own scores and outputs
  auto seqmap = dataset::ReadSeqmap(args.data + "/seqmap.txt");
  if (!seqmap.ok()) return fail(seqmap.status());
  auto train = SequencesIn(*seqmap, args.train, "--train");
  if (!train.ok()) return fail(train.status());
  auto val = SequencesIn(*seqmap, args.validate, "--validate");
  if (!val.ok()) return fail(val.status());
  for (const std::string& v : *val) {
    for (const std::string& t : *train) {
      if (v == t) {
        return fail(Status::InvalidArgument("--validate " + args.validate + " and --train " +
                                            args.train + " share sequence " + v));
      }
    }
  }
  int64_t frames = 0;
  for (const auto& e : *seqmap) {
    for (const auto* list : {&*train, &*val})
      for (const std::string& name : *list) frames += name == e.name ? e.num_frames() : 0;
  }
  Progress progress("cdkf fit-confidence", frames, "frames");
  auto advance = [&progress](int n) { progress.Advance(n); };
  auto train_samples =
      dataset::ConfidenceSamplesFromDataset(args.data, *train, *params, args.min_iou, advance);
  if (!train_samples.ok()) {
    progress.Finish();
    return fail(train_samples.status());
  }
  auto val_samples =
      dataset::ConfidenceSamplesFromDataset(args.data, *val, *params, args.min_iou, advance);
  progress.Finish();
  if (!val_samples.ok()) return fail(val_samples.status());
  tracker::ConfidenceFitOptions options;
  options.l2 = args.l2;
  Result<tracker::TrackConfidenceModel> model =
      tracker::FitTrackConfidence(*train_samples, options);
  if (!model.ok()) return fail(model.status().WithPrefix("--train " + args.train));
  const double base_rate = TrueRate(*train_samples);
  const tracker::ConfidenceCalibration cal_train =
      tracker::CalibrateTrackConfidence(*model, *train_samples, base_rate);
  const tracker::ConfidenceCalibration cal_val =
      tracker::CalibrateTrackConfidence(*model, *val_samples, base_rate);

  const nlohmann::ordered_json fit = {
      {"data", args.data},
      {"train", args.train},
      {"validate", args.validate},
      {"tracks_of", args.config.empty() ? "preset " + args.preset : "config " + args.config},
      {"min_iou", args.min_iou},
      {"l2", args.l2},
      {"label",
       "an output track of a frame is true when it matches a ground-truth box of its "
       "class in that frame (Hungarian on 3D IoU, IoU >= min_iou)"},
      {"train_samples", train_samples->size()},
      {"train_true_rate", base_rate},
      {"train_log_loss", cal_train.log_loss},
      {"validation", CalibrationJson(cal_val)}};
  const std::string text = dataset::TrackConfidenceToJson(*model, fit.dump());
  if (!args.out.empty()) {
    Status st = dataset::WriteTextFile(args.out, text);
    if (!st.ok()) return fail(st);
  }
  if (args.json) {
    out << text;
    return 0;
  }
  out << "cdkf fit-confidence: " << train_samples->size() << " track-frames on " << args.train
      << " (true rate " << base_rate << "), " << val_samples->size() << " held out on "
      << args.validate << "; tracks of "
      << (args.config.empty() ? "preset " + args.preset : "config " + args.config)
      << ", true = matches a ground-truth box at IoU >= " << args.min_iou << "\n\n";
  char line[160];
  out << "| input | mean | scale | weight |\n|---|---|---|---|\n";
  for (int k = 0; k < tracker::kConfidenceDim; ++k) {
    std::snprintf(line, sizeof(line), "| %s | %.4f | %.4f | %.4f |\n",
                  tracker::kConfidenceInputNames[k], model->mean[k], model->scale[k],
                  model->weight[k]);
    out << line;
  }
  std::snprintf(line, sizeof(line), "| bias | | | %.4f |\n", model->bias);
  out << line;
  out << "\nReliability on " << args.validate << " (" << val_samples->size()
      << " track-frames):\n\n";
  PrintCalibration(out, cal_val);
  if (!args.out.empty()) out << "\nwrote " << args.out << "\n";
  return 0;
}

}  // namespace cdkf::client
