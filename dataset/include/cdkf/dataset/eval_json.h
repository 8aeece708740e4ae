// AB3DMOT evaluation results as JSON (what `cdkf eval --json` prints and the server stores).
// Percentages are the original's printed 4-decimal fractions times 100 (0.9084 -> 90.84);
// non-finite values become null.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "cdkf/eval/trackeval.h"
#include "cdkf/eval/tracking_eval.h"

namespace cdkf::dataset {

// The metrics of a summary that commands report, compare and filter by, in their order.
enum class Better { kHigher, kLower, kNeither };
struct MetricInfo {
  const char* key;    // the key of SummaryToJson
  const char* label;  // a table's column heading
  bool percent;       // [%] when true, else a count
  Better better;
};
inline constexpr MetricInfo kSummaryMetrics[] = {
    {"samota", "sAMOTA", true, Better::kHigher},
    {"amota", "AMOTA", true, Better::kHigher},
    {"amotp", "AMOTP", true, Better::kHigher},
    {"mota", "MOTA", true, Better::kHigher},
    {"motp", "MOTP", true, Better::kHigher},
    {"mt", "MT", true, Better::kHigher},
    {"ml", "ML", true, Better::kLower},
    {"ids", "IDS", false, Better::kLower},
    {"frag", "FRAG", false, Better::kLower},
    {"tp", "TP", false, Better::kNeither},
    {"fp", "FP", false, Better::kLower},
    {"fn", "FN", false, Better::kLower},
    {"recall", "Recall", true, Better::kHigher},
    {"precision", "Prec", true, Better::kHigher},
    // TrackEval's (TrackEvalToJson): HOTA, DetA, AssA, LocA as means over the alphas, IDF1.
    {"hota", "HOTA", true, Better::kHigher},
    {"deta", "DetA", true, Better::kHigher},
    {"assa", "AssA", true, Better::kHigher},
    {"loca", "LocA", true, Better::kHigher},
    {"idf1", "IDF1", true, Better::kHigher},
};
// The metric of `key`, null for none.
const MetricInfo* FindMetric(std::string_view key);
// The keys, separated by spaces.
std::string MetricList();

// The printed percentage of a fraction (rounded like AB3DMOT's '%.4f', times 100).
double PercentOfPrinted(double fraction);
// The JSON number of a fraction as the summaries write percentages: PercentOfPrinted at 2
// decimals (84.4, not 84.39999999999999); null when not finite.
nlohmann::json PercentJson(double fraction);

// One recall-sweep row / pass.
nlohmann::json PassToJson(const eval::PassMetrics& m);

// The summary: samota amota amotp mota motp mt ml ids frag tp fp fn recall precision
// best_threshold and the unrounded averages; with `per_recall` also "sweep".
nlohmann::json SummaryToJson(const eval::EvalSummary& s, bool per_recall);

// TrackEval's metrics as the summaries write them (percentages at 2 decimals): with `hota` hota
// deta assa loca detre detpr assre asspr (each the mean over the 19 alphas), with `identity` idf1
// idr idp; with `per_alpha` also "hota_alpha": {"alpha", "hota", "deta", "assa", "loca"}, arrays
// of 19 unrounded fractions.
nlohmann::json TrackEvalToJson(const eval::TrackEvalSummary& s, bool hota, bool identity,
                               bool per_alpha);

// The mean of several classes' summaries (SummaryToJson, plus cdkf eval's coverage fields when
// present): each percentage and its unrounded _exact averaged (a percentage at 2 decimals), null
// when a class has it null; the counts (ids frag tp fp fn coverage_gt) summed. REQUIRES: at
// least one summary.
nlohmann::json MeanOverClasses(const std::vector<nlohmann::json>& classes);

// The evaluation document of a run, as cdkf-server stores it and cdkf summary / report / gate
// read it: {"iou": iou, "overall": {protocol: summary}, "per_sequence": {sequence: {protocol:
// summary}}} (summaries without the sweep). `by_protocol[i]` is the evaluation of `sequences` in
// protocol eval::kReportedProtocols[i]. With `trackeval` (the same sequences), every summary also
// gets its HOTA and identity keys (TrackEvalToJson; they do not depend on the protocol or iou).
nlohmann::json EvaluationDocument(const std::vector<eval::SequenceData>& sequences,
                                  const std::vector<eval::SplitEvaluation>& by_protocol, double iou,
                                  const eval::TrackEvalSplit* trackeval = nullptr);

// The classes an evaluation of `sequences` covers, as cdkf-server chooses them: each of car,
// pedestrian, cyclist (in that order) that some result box has and the ground truth has a box
// of; car when there is none.
std::vector<std::string> ClassesToEvaluate(const std::vector<eval::SequenceData>& sequences);

// The evaluation document of one or several classes from each class's EvaluationDocument
// (`docs[i]` is that of `classes[i]`). One class: its document. Several: "overall" and
// "per_sequence" hold the mean over the classes (MeanOverClasses) and "classes" holds each,
// {class: {"overall", "per_sequence"}}. Both get "class", the classes joined by ','.
// REQUIRES: classes.size() == docs.size() >= 1, the documents of the same sequences and iou.
nlohmann::json ClassesDocument(const std::vector<std::string>& classes,
                               std::vector<nlohmann::json> docs);

}  // namespace cdkf::dataset
