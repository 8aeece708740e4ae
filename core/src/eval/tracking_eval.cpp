#include "cdkf/eval/tracking_eval.h"

#include <algorithm>
#include <functional>
#include <memory>
#include <utility>

#include "eval/tracking_eval_internal.h"

namespace cdkf::eval {

using internal::Prepare;
using internal::Prepared;
using internal::ResetPasses;
using internal::RunPass;
using internal::Sequence;
using internal::SumTotals;

Result<Protocol> ParseProtocol(const std::string& name) {
  for (Protocol p : kReportedProtocols)
    if (name == ProtocolName(p)) return p;
  return Status::InvalidArgument("protocol must be 3d or ab3dmot, got '" + name + "'");
}

void RecallThresholds(std::vector<double> scores, int64_t num_gt, int num_sample_points,
                      std::vector<double>* thresholds, std::vector<double>* recalls) {
  thresholds->clear();
  recalls->clear();
  std::sort(scores.begin(), scores.end(), std::greater<double>());
  const double n = static_cast<double>(num_gt);
  const size_t count = scores.size();
  double current_recall = 0;
  for (size_t i = 0; i < count; ++i) {
    const double l_recall = static_cast<double>(i + 1) / n;
    const double r_recall = i + 1 < count ? static_cast<double>(i + 2) / n : l_recall;
    if ((r_recall - current_recall) < (current_recall - l_recall) && i + 1 < count) continue;
    thresholds->push_back(scores[i]);
    recalls->push_back(current_recall);
    current_recall += 1 / (num_sample_points - 1.0);
  }
  if (!thresholds->empty()) {  // the recall-0 point is dropped
    thresholds->erase(thresholds->begin());
    recalls->erase(recalls->begin());
  }
}

Status CheckEvalOptions(const EvalOptions& options) {
  if (!(options.min_iou > 0 && options.min_iou <= 1)) {
    return Status::InvalidArgument("iou threshold must be in (0, 1], got " +
                                   std::to_string(options.min_iou));
  }
  if (options.num_sample_points < 2) {
    return Status::InvalidArgument("num_sample_points must be at least 2");
  }
  if (options.object_class != "car" && options.object_class != "pedestrian" &&
      options.object_class != "cyclist") {
    return Status::InvalidArgument("unknown object class '" + options.object_class +
                                   "' (expected car, pedestrian or cyclist)");
  }
  return Status::Ok();
}

namespace {

// The first pass, the recall sweep and the final pass on prepared (or reset) data.
EvalSummary Evaluate(Prepared& p, const EvalOptions& options) {
  EvalSummary out;
  out.dropped_result_boxes = p.dropped;
  std::vector<double> scores;
  const PassMetrics first = RunPass(p, options, -10000, 1.0, &scores);
  if (p.stopped) return out;
  out.num_gt = first.tp + first.fn;

  std::vector<double> thresholds, recalls;
  RecallThresholds(scores, out.num_gt, options.num_sample_points, &thresholds, &recalls);
  double best_mota = 0, best_threshold = -10000;
  double smota_sum = 0, mota_sum = 0, motp_sum = 0;
  for (size_t i = 0; i < thresholds.size(); ++i) {
    PassMetrics m = RunPass(p, options, thresholds[i], recalls[i], nullptr);
    if (p.stopped) return out;
    smota_sum += m.smota;
    mota_sum += m.mota;
    motp_sum += m.motp;
    if (m.mota > best_mota) {
      best_mota = m.mota;
      best_threshold = thresholds[i];
    }
    out.sweep.push_back(m);
  }
  const double denom = options.num_sample_points - 1.0;
  out.samota = smota_sum / denom;
  out.amota = mota_sum / denom;
  out.amotp = motp_sum / denom;
  out.best = RunPass(p, options, best_threshold, 1.0, nullptr);
  return out;
}

}  // namespace

Result<MarkedEvaluation> EvaluateWithMarks(const std::vector<SequenceData>& sequences,
                                           const EvalOptions& options) {
  CDKF_RETURN_IF_ERROR(CheckEvalOptions(options));
  CDKF_ASSIGN_OR_RETURN(Prepared prepared, Prepare(sequences, options));
  MarkedEvaluation out;
  out.summary = Evaluate(prepared, options);
  if (prepared.stopped) return Status::InvalidArgument(kStopped);
  out.sequences = internal::MarksOfLastPass(prepared, sequences, options);
  return out;
}

Result<EvalSummary> EvaluateTracking(const std::vector<SequenceData>& sequences,
                                     const EvalOptions& options) {
  CDKF_RETURN_IF_ERROR(CheckEvalOptions(options));
  CDKF_ASSIGN_OR_RETURN(Prepared prepared, Prepare(sequences, options));
  EvalSummary summary = Evaluate(prepared, options);
  if (prepared.stopped) return Status::InvalidArgument(kStopped);
  return summary;
}

struct PreparedSplit::Impl {
  Prepared prepared;
  EvalOptions options;
};

PreparedSplit::PreparedSplit(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
PreparedSplit::PreparedSplit(const PreparedSplit& o) : impl_(std::make_unique<Impl>(*o.impl_)) {}
PreparedSplit::PreparedSplit(PreparedSplit&&) noexcept = default;
PreparedSplit& PreparedSplit::operator=(PreparedSplit&&) noexcept = default;
PreparedSplit::~PreparedSplit() = default;

Result<PreparedSplit> PrepareSplit(const std::vector<SequenceData>& sequences,
                                   const EvalOptions& options) {
  CDKF_RETURN_IF_ERROR(CheckEvalOptions(options));
  CDKF_ASSIGN_OR_RETURN(Prepared prepared, Prepare(sequences, options));
  auto impl = std::make_unique<PreparedSplit::Impl>();
  impl->prepared = std::move(prepared);
  impl->options = options;
  return PreparedSplit(std::move(impl));
}

SplitEvaluation EvaluatePrepared(PreparedSplit& split, Protocol protocol) {
  Prepared& p = split.impl_->prepared;
  EvalOptions opt = split.impl_->options;
  opt.protocol = protocol;
  SplitEvaluation e;
  ResetPasses(&p);  // passes change the boxes' scores and flags: each evaluation starts afresh
  p.stopped = false;
  e.overall = Evaluate(p, opt);
  e.stopped = p.stopped;
  if (e.stopped) return e;
  if (p.sequences.size() == 1) {
    // The sequence alone is the same evaluation from the same state (Prepare's totals are its
    // own, and ResetPasses ran): the same numbers, not evaluated twice.
    e.per_sequence.push_back(e.overall);
    return e;
  }
  for (Sequence& seq : p.sequences) {
    Prepared one;  // the sequence alone, moved in and back (a sequence can be large)
    one.sequences.push_back(std::move(seq));
    SumTotals(&one);
    ResetPasses(&one);
    e.per_sequence.push_back(Evaluate(one, opt));
    seq = std::move(one.sequences.front());
    if (one.stopped) {
      e.stopped = true;
      return e;
    }
  }
  return e;
}

Result<std::vector<SplitEvaluation>> EvaluateSplit(const std::vector<SequenceData>& sequences,
                                                   const EvalOptions& options,
                                                   const std::vector<Protocol>& protocols) {
  CDKF_ASSIGN_OR_RETURN(PreparedSplit prepared, PrepareSplit(sequences, options));
  std::vector<SplitEvaluation> out;
  for (Protocol protocol : protocols) {
    out.push_back(EvaluatePrepared(prepared, protocol));
    if (out.back().stopped) return Status::InvalidArgument(kStopped);
  }
  return out;
}

}  // namespace cdkf::eval