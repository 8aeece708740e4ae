#include "cdkf/eval/trackeval.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <utility>

#include "cdkf/assoc/sparse_assignment.h"
#include "cdkf/geometry/iou.h"

namespace cdkf::eval {

namespace {

// numpy's float eps, with which TrackEval widens its thresholds.
constexpr double kEps = std::numeric_limits<double>::epsilon();

// numpy's pairwise_sum of a[0, n) (n <= 128: one block of 8 accumulators).
double PairwiseSum(const double* a, size_t n) {
  if (n < 8) {
    double res = 0.;
    for (size_t i = 0; i < n; ++i) res += a[i];
    return res;
  }
  if (n > 128) {
    size_t n2 = n / 2;
    n2 -= n2 % 8;
    return PairwiseSum(a, n2) + PairwiseSum(a + n2, n - n2);
  }
  double r[8];
  for (size_t j = 0; j < 8; ++j) r[j] = a[j];
  size_t i = 8;
  for (; i < n - (n % 8); i += 8)
    for (size_t j = 0; j < 8; ++j) r[j] += a[i + j];
  double res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
  for (; i < n; ++i) res += a[i];
  return res;
}

// Relabels ids to their rank among the sorted distinct ids.
std::map<int, int> Ranks(const std::set<int>& ids) {
  std::map<int, int> rank;
  int next = 0;
  for (int id : ids) rank.emplace(id, next++);
  return rank;
}

// Entry (row, col) of the timestep's similarity matrix (its non-zero entries are row-major).
double SimilarityAt(const Timestep& t, int row, int col) {
  auto it = std::lower_bound(t.similarities.begin(), t.similarities.end(), std::pair{row, col},
                             [](const SimilarityEntry& e, const std::pair<int, int>& key) {
                               return std::pair{e.gt, e.tracker} < key;
                             });
  return it != t.similarities.end() && it->gt == row && it->tracker == col ? it->similarity : 0.0;
}

void HotaFinalFields(HotaMetrics* r) {
  for (int a = 0; a < kNumAlphas; ++a) {
    const double tp = r->tp[a], fn = r->fn[a], fp = r->fp[a];
    r->det_re[a] = tp / std::max(1.0, tp + fn);
    r->det_pr[a] = tp / std::max(1.0, tp + fp);
    r->det_a[a] = tp / std::max(1.0, tp + fn + fp);
    r->hota[a] = std::sqrt(r->det_a[a] * r->ass_a[a]);
    r->owta[a] = std::sqrt(r->det_re[a] * r->ass_a[a]);
  }
  r->hota0 = r->hota[0];
  r->loc_a0 = r->loc_a[0];
  r->hota_loc_a0 = r->hota0 * r->loc_a0;
}

void ClearFinalFields(ClearMetrics* r) {
  const double n_ids = static_cast<double>(r->mt + r->ml + r->pt);
  const double tp = static_cast<double>(r->tp), fn = static_cast<double>(r->fn);
  const double fp = static_cast<double>(r->fp), idsw = static_cast<double>(r->idsw);
  const double gt = std::max(1.0, tp + fn);
  r->mtr = static_cast<double>(r->mt) / std::max(1.0, n_ids);
  r->mlr = static_cast<double>(r->ml) / std::max(1.0, n_ids);
  r->ptr = static_cast<double>(r->pt) / std::max(1.0, n_ids);
  r->recall = tp / gt;
  r->precision = tp / std::max(1.0, tp + fp);
  r->moda = static_cast<double>(r->tp - r->fp) / gt;
  r->mota = static_cast<double>(r->tp - r->fp - r->idsw) / gt;
  r->motp = r->motp_sum / std::max(1.0, tp);
  r->smota = (r->motp_sum - fp - idsw) / gt;
  r->f1 = tp / std::max(1.0, tp + 0.5 * fn + 0.5 * fp);
  r->fp_per_frame = fp / std::max(1.0, static_cast<double>(r->frames));
  const double safe_log_idsw = r->idsw > 0 ? std::log10(idsw) : 0.0;
  r->motal = (static_cast<double>(r->tp - r->fp) - safe_log_idsw) / gt;
}

void IdentityFinalFields(IdentityMetrics* r) {
  const double tp = static_cast<double>(r->idtp), fn = static_cast<double>(r->idfn);
  const double fp = static_cast<double>(r->idfp);
  r->idr = tp / std::max(1.0, tp + fn);
  r->idp = tp / std::max(1.0, tp + fp);
  r->idf1 = tp / std::max(1.0, tp + 0.5 * fp + 0.5 * fn);
}

}  // namespace

PerAlpha HotaAlphas() {
  PerAlpha a{};
  for (int i = 0; i < kNumAlphas; ++i) a[i] = 0.05 + i * 0.05;
  return a;
}

double AlphaMean(const PerAlpha& values) {
  return PairwiseSum(values.data(), values.size()) / static_cast<double>(kNumAlphas);
}

Result<SimilaritySequence> BuildSimilarity(const SequenceData& sequence,
                                           const std::string& object_class) {
  SimilaritySequence out;
  out.name = sequence.name;
  const int n_frames = std::max(sequence.num_frames, 0);
  out.timesteps.resize(static_cast<size_t>(n_frames));
  // Boxes per frame in file order, and the distinct ids of each side.
  std::vector<std::vector<const TrackingObject*>> gt(n_frames), tr(n_frames);
  std::set<int> gt_ids, tr_ids;
  auto collect = [&](const std::vector<TrackingObject>& objects, const char* side,
                     std::vector<std::vector<const TrackingObject*>>* frames,
                     std::set<int>* ids) -> Status {
    std::set<std::pair<int, int>> seen;
    for (const TrackingObject& o : objects) {
      if (o.type != object_class) continue;
      if (o.frame < 0) {
        return Status::InvalidArgument("sequence " + sequence.name + ": " + side + " frame " +
                                       std::to_string(o.frame) + " is negative");
      }
      if (o.frame >= n_frames) continue;
      if (!seen.insert({o.frame, o.track_id}).second) {
        return Status::InvalidArgument(
            "sequence " + sequence.name + ": " + side + " id " + std::to_string(o.track_id) +
            " occurs more than once in frame " + std::to_string(o.frame));
      }
      (*frames)[o.frame].push_back(&o);
      ids->insert(o.track_id);
    }
    return Status::Ok();
  };
  CDKF_RETURN_IF_ERROR(collect(sequence.ground_truth, "ground truth", &gt, &gt_ids));
  CDKF_RETURN_IF_ERROR(collect(sequence.results, "result", &tr, &tr_ids));
  const std::map<int, int> gt_rank = Ranks(gt_ids), tr_rank = Ranks(tr_ids);
  out.num_gt_ids = static_cast<int>(gt_ids.size());
  out.num_tracker_ids = static_cast<int>(tr_ids.size());

  std::vector<PreparedBox> gt_boxes, tr_boxes;
  for (int f = 0; f < n_frames; ++f) {
    Timestep& t = out.timesteps[f];
    gt_boxes.clear();
    tr_boxes.clear();
    for (const TrackingObject* o : gt[f]) {
      t.gt_ids.push_back(gt_rank.at(o->track_id));
      gt_boxes.emplace_back(o->box);
    }
    for (const TrackingObject* o : tr[f]) {
      t.tracker_ids.push_back(tr_rank.at(o->track_id));
      tr_boxes.emplace_back(o->box);
    }
    out.num_gt_dets += static_cast<int64_t>(gt_boxes.size());
    out.num_tracker_dets += static_cast<int64_t>(tr_boxes.size());
    for (size_t g = 0; g < gt_boxes.size(); ++g)
      for (size_t k = 0; k < tr_boxes.size(); ++k) {
        const double s = Iou3d(gt_boxes[g], tr_boxes[k]);
        if (s > 0) t.similarities.push_back({static_cast<int>(g), static_cast<int>(k), s});
      }
  }
  return out;
}

HotaMetrics EvaluateHota(const SimilaritySequence& data) {
  HotaMetrics res;
  if (data.num_tracker_dets == 0 || data.num_gt_dets == 0) {
    // TrackEval returns at once, without the derived fields.
    const double n =
        static_cast<double>(data.num_tracker_dets == 0 ? data.num_gt_dets : data.num_tracker_dets);
    (data.num_tracker_dets == 0 ? res.fn : res.fp).fill(n);
    res.loc_a.fill(1.0);
    res.loc_a0 = 1.0;
    return res;
  }
  const size_t n_gt = static_cast<size_t>(data.num_gt_ids);
  const size_t n_tr = static_cast<size_t>(data.num_tracker_ids);

  // First pass: the similarity-normalised potential matches of every id pair (sparse: only pairs
  // with a non-zero similarity somewhere), and the number of boxes of every id.
  std::vector<double> gt_id_count(n_gt, 0.0), tr_id_count(n_tr, 0.0);
  std::map<std::pair<int, int>, double> potential;
  std::vector<double> row_sum, col_sum;
  for (const Timestep& t : data.timesteps) {
    row_sum.assign(t.gt_ids.size(), 0.0);
    col_sum.assign(t.tracker_ids.size(), 0.0);
    for (const SimilarityEntry& e : t.similarities) {
      row_sum[e.gt] += e.similarity;
      col_sum[e.tracker] += e.similarity;
    }
    for (const SimilarityEntry& e : t.similarities) {
      const double denom = col_sum[e.tracker] + row_sum[e.gt] - e.similarity;
      if (denom > 0) potential[{t.gt_ids[e.gt], t.tracker_ids[e.tracker]}] += e.similarity / denom;
    }
    for (int id : t.gt_ids) gt_id_count[id] += 1;
    for (int id : t.tracker_ids) tr_id_count[id] += 1;
  }
  // The global alignment score of a pair without potential matches is 0.
  auto alignment = [&](int g, int k) {
    auto it = potential.find({g, k});
    if (it == potential.end()) return 0.0;
    return it->second / (gt_id_count[g] + tr_id_count[k] - it->second);
  };

  const PerAlpha alphas = HotaAlphas();
  // matches[(gt id, tracker id)][a]: the timesteps in which the pair is matched at alpha a.
  std::map<std::pair<int, int>, std::array<int, kNumAlphas>> matches;
  std::vector<CandidatePair> pairs;
  std::vector<Assignment> assigned;
  std::vector<std::pair<Assignment, double>> matched;
  SparseAssignmentWorkspace ws;
  for (const Timestep& t : data.timesteps) {
    const double n_g = static_cast<double>(t.gt_ids.size());
    const double n_t = static_cast<double>(t.tracker_ids.size());
    if (t.gt_ids.empty() || t.tracker_ids.empty()) {
      for (int a = 0; a < kNumAlphas; ++a) {
        res.fp[a] += n_t;
        res.fn[a] += n_g;
      }
      continue;
    }
    // linear_sum_assignment(-alignment * similarity): the entries that are 0 cost 0, so only the
    // positive ones can change the optimum (SparseAssignment with missing cost 0).
    pairs.clear();
    for (const SimilarityEntry& e : t.similarities) {
      const double score = alignment(t.gt_ids[e.gt], t.tracker_ids[e.tracker]) * e.similarity;
      if (score > 0) pairs.push_back({e.gt, e.tracker, -score});
    }
    SparseAssignment(static_cast<int>(t.gt_ids.size()), static_cast<int>(t.tracker_ids.size()),
                     pairs, 0.0, &ws, &assigned);
    // The similarity of each assigned pair, in row order (the order TrackEval sums them in).
    matched.clear();
    for (const Assignment& m : assigned) matched.push_back({m, SimilarityAt(t, m.row, m.col)});
    for (int a = 0; a < kNumAlphas; ++a) {
      int num = 0;
      double loc = 0;  // Python's sum() over the matched similarities, from 0
      for (const auto& [m, s] : matched) {
        if (!(s >= alphas[a] - kEps)) continue;
        ++num;
        loc += s;
        ++matches[{t.gt_ids[m.row], t.tracker_ids[m.col]}][a];
      }
      res.tp[a] += num;
      res.fn[a] += n_g - num;
      res.fp[a] += n_t - num;
      if (num > 0) res.loc_a[a] += loc;
    }
  }

  for (int a = 0; a < kNumAlphas; ++a) {
    double ass_a = 0, ass_re = 0, ass_pr = 0;
    for (const auto& [key, counts] : matches) {  // row-major, as np.sum over the matrix
      const double mc = counts[a];
      if (mc == 0) continue;
      const double g = gt_id_count[key.first], k = tr_id_count[key.second];
      ass_a += mc * (mc / std::max(1.0, g + k - mc));
      ass_re += mc * (mc / std::max(1.0, g));
      ass_pr += mc * (mc / std::max(1.0, k));
    }
    const double tp = std::max(1.0, res.tp[a]);
    res.ass_a[a] = ass_a / tp;
    res.ass_re[a] = ass_re / tp;
    res.ass_pr[a] = ass_pr / tp;
    res.loc_a[a] = std::max(1e-10, res.loc_a[a]) / std::max(1e-10, res.tp[a]);
  }
  HotaFinalFields(&res);
  return res;
}

HotaMetrics CombineHota(const std::vector<HotaMetrics>& all) {
  HotaMetrics res;
  for (int a = 0; a < kNumAlphas; ++a) {
    double tp = 0, fn = 0, fp = 0, ass_a = 0, ass_re = 0, ass_pr = 0, loc = 0;
    for (const HotaMetrics& r : all) {
      tp += r.tp[a];
      fn += r.fn[a];
      fp += r.fp[a];
    }
    for (const HotaMetrics& r : all) {
      ass_re += r.ass_re[a] * r.tp[a];
      ass_pr += r.ass_pr[a] * r.tp[a];
      ass_a += r.ass_a[a] * r.tp[a];
      loc += r.loc_a[a] * r.tp[a];
    }
    res.tp[a] = tp;
    res.fn[a] = fn;
    res.fp[a] = fp;
    res.ass_re[a] = ass_re / std::max(1.0, tp);
    res.ass_pr[a] = ass_pr / std::max(1.0, tp);
    res.ass_a[a] = ass_a / std::max(1.0, tp);
    res.loc_a[a] = std::max(1e-10, loc) / std::max(1e-10, tp);
  }
  HotaFinalFields(&res);
  return res;
}

ClearMetrics EvaluateClear(const SimilaritySequence& data, double threshold) {
  ClearMetrics res;
  if (data.num_tracker_dets == 0) {  // TrackEval returns at once, without the derived fields
    res.fn = data.num_gt_dets;
    res.ml = data.num_gt_ids;
    res.mlr = 1.0;
    return res;
  }
  if (data.num_gt_dets == 0) {
    res.fp = data.num_tracker_dets;
    res.mlr = 1.0;
    return res;
  }
  const size_t n_gt = static_cast<size_t>(data.num_gt_ids);
  std::vector<int64_t> gt_id_count(n_gt, 0), gt_matched_count(n_gt, 0), gt_frag_count(n_gt, 0);
  // -1 stands for numpy's NaN: no tracker id yet.
  std::vector<int> prev_tracker_id(n_gt, -1);           // last ever matched (IDSW)
  std::vector<int> prev_timestep_tracker_id(n_gt, -1);  // matched in the previous timestep
  std::vector<char> not_previously_tracked(n_gt);
  std::vector<CandidatePair> pairs;
  std::vector<Assignment> assigned;
  SparseAssignmentWorkspace ws;
  for (const Timestep& t : data.timesteps) {
    if (t.gt_ids.empty()) {
      res.fp += static_cast<int64_t>(t.tracker_ids.size());
      continue;
    }
    if (t.tracker_ids.empty()) {
      res.fn += static_cast<int64_t>(t.gt_ids.size());
      for (int id : t.gt_ids) ++gt_id_count[id];
      continue;
    }
    // Scores 1000 * continuity + similarity; pairs below the threshold score 0 and a pair is
    // kept only when its score is > eps, so only the pairs above the threshold take part.
    pairs.clear();
    for (const SimilarityEntry& e : t.similarities) {
      if (e.similarity < threshold - kEps) continue;
      const bool same = t.tracker_ids[e.tracker] == prev_timestep_tracker_id[t.gt_ids[e.gt]];
      const double score = 1000.0 * (same ? 1.0 : 0.0) + e.similarity;
      if (score > kEps) pairs.push_back({e.gt, e.tracker, -score});
    }
    SparseAssignment(static_cast<int>(t.gt_ids.size()), static_cast<int>(t.tracker_ids.size()),
                     pairs, 0.0, &ws, &assigned);
    double motp = 0;  // Python's sum() of the matched similarities
    for (const Assignment& m : assigned) {
      const int g = t.gt_ids[m.row], k = t.tracker_ids[m.col];
      if (prev_tracker_id[g] >= 0 && prev_tracker_id[g] != k) ++res.idsw;
      motp += SimilarityAt(t, m.row, m.col);
    }
    for (int id : t.gt_ids) ++gt_id_count[id];
    for (size_t g = 0; g < n_gt; ++g) not_previously_tracked[g] = prev_timestep_tracker_id[g] < 0;
    std::fill(prev_timestep_tracker_id.begin(), prev_timestep_tracker_id.end(), -1);
    for (const Assignment& m : assigned) {
      const int g = t.gt_ids[m.row], k = t.tracker_ids[m.col];
      ++gt_matched_count[g];
      prev_tracker_id[g] = k;
      prev_timestep_tracker_id[g] = k;
    }
    for (size_t g = 0; g < n_gt; ++g)
      if (not_previously_tracked[g] && prev_timestep_tracker_id[g] >= 0) ++gt_frag_count[g];
    const int64_t num = static_cast<int64_t>(assigned.size());
    res.tp += num;
    res.fn += static_cast<int64_t>(t.gt_ids.size()) - num;
    res.fp += static_cast<int64_t>(t.tracker_ids.size()) - num;
    if (num > 0) res.motp_sum += motp;
  }
  for (size_t g = 0; g < n_gt; ++g) {
    if (gt_id_count[g] > 0) {
      const double ratio =
          static_cast<double>(gt_matched_count[g]) / static_cast<double>(gt_id_count[g]);
      if (ratio > 0.8) {
        ++res.mt;
      } else if (ratio >= 0.2) {
        ++res.pt;
      }
    }
    if (gt_frag_count[g] > 0) res.frag += gt_frag_count[g] - 1;
  }
  res.ml = data.num_gt_ids - res.mt - res.pt;
  res.frames = static_cast<int64_t>(data.timesteps.size());
  ClearFinalFields(&res);
  return res;
}

ClearMetrics CombineClear(const std::vector<ClearMetrics>& all) {
  ClearMetrics res;
  for (const ClearMetrics& r : all) {
    res.tp += r.tp;
    res.fn += r.fn;
    res.fp += r.fp;
    res.idsw += r.idsw;
    res.mt += r.mt;
    res.pt += r.pt;
    res.ml += r.ml;
    res.frag += r.frag;
    res.frames += r.frames;
    res.motp_sum += r.motp_sum;
  }
  ClearFinalFields(&res);
  return res;
}

IdentityMetrics EvaluateIdentity(const SimilaritySequence& data, double threshold) {
  IdentityMetrics res;
  if (data.num_tracker_dets == 0) {  // TrackEval returns at once, without the derived fields
    res.idfn = data.num_gt_dets;
    return res;
  }
  if (data.num_gt_dets == 0) {
    res.idfp = data.num_tracker_dets;
    return res;
  }
  // The pairs' potential matches (timesteps with similarity >= threshold).
  std::map<std::pair<int, int>, int64_t> potential;
  for (const Timestep& t : data.timesteps)
    for (const SimilarityEntry& e : t.similarities)
      if (e.similarity >= threshold) ++potential[{t.gt_ids[e.gt], t.tracker_ids[e.tracker]}];
  // identity.py minimises IDFN + IDFP over the (gt ids + tracker ids)^2 matrix; assigning gt g to
  // tracker k saves 2 * potential(g, k) over leaving both unmatched, so IDTP is the largest total
  // potential of a matching of the id pairs (integers: every optimum gives the same counts).
  std::vector<CandidatePair> pairs;
  for (const auto& [key, count] : potential)
    pairs.push_back({key.first, key.second, -static_cast<double>(count)});
  const std::vector<Assignment> assigned =
      SparseAssignment(data.num_gt_ids, data.num_tracker_ids, pairs, 0.0);
  int64_t idtp = 0;
  for (const Assignment& m : assigned) idtp += potential.at({m.row, m.col});
  res.idtp = idtp;
  res.idfn = data.num_gt_dets - idtp;
  res.idfp = data.num_tracker_dets - idtp;
  IdentityFinalFields(&res);
  return res;
}

IdentityMetrics CombineIdentity(const std::vector<IdentityMetrics>& all) {
  IdentityMetrics res;
  for (const IdentityMetrics& r : all) {
    res.idtp += r.idtp;
    res.idfn += r.idfn;
    res.idfp += r.idfp;
  }
  IdentityFinalFields(&res);
  return res;
}

Result<TrackEvalSplit> EvaluateTrackEval(const std::vector<SequenceData>& sequences,
                                         const TrackEvalOptions& options) {
  for (const auto& [name, value] : {std::pair{"clear threshold", options.clear_threshold},
                                    std::pair{"identity threshold", options.identity_threshold}})
    if (!(value > 0 && value <= 1)) {
      return Status::InvalidArgument(std::string(name) + " must be in (0, 1], got " +
                                     std::to_string(value));
    }
  TrackEvalSplit out;
  out.per_sequence.resize(sequences.size());
  for (size_t s = 0; s < sequences.size(); ++s) {
    CDKF_ASSIGN_OR_RETURN(SimilaritySequence data,
                          BuildSimilarity(sequences[s], options.object_class));
    TrackEvalSummary& r = out.per_sequence[s];
    if (options.hota) r.hota = EvaluateHota(data);
    if (options.clear) r.clear = EvaluateClear(data, options.clear_threshold);
    if (options.identity) r.identity = EvaluateIdentity(data, options.identity_threshold);
  }
  // Combined in sorted name order, as TrackEval's evaluator does.
  std::vector<size_t> order(sequences.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return sequences[a].name < sequences[b].name; });
  std::vector<HotaMetrics> hota;
  std::vector<ClearMetrics> clear;
  std::vector<IdentityMetrics> identity;
  for (size_t i : order) {
    hota.push_back(out.per_sequence[i].hota);
    clear.push_back(out.per_sequence[i].clear);
    identity.push_back(out.per_sequence[i].identity);
  }
  if (options.hota) out.overall.hota = CombineHota(hota);
  if (options.clear) out.overall.clear = CombineClear(clear);
  if (options.identity) out.overall.identity = CombineIdentity(identity);
  return out;
}

}  // namespace cdkf::eval
