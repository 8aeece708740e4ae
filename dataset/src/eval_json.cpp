#include "cdkf/dataset/eval_json.h"

#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

namespace cdkf::dataset {

namespace {

nlohmann::json Number(double v) {
  if (!std::isfinite(v)) return nullptr;
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.2f", v);
  return nlohmann::json::parse(buf);
}

nlohmann::json Pct(double fraction) { return Number(PercentOfPrinted(fraction)); }

}  // namespace

const MetricInfo* FindMetric(std::string_view key) {
  for (const MetricInfo& m : kSummaryMetrics)
    if (key == m.key) return &m;
  return nullptr;
}

std::string MetricList() {
  std::string s;
  for (const MetricInfo& m : kSummaryMetrics) s += (s.empty() ? "" : " ") + std::string(m.key);
  return s;
}

double PercentOfPrinted(double fraction) {
  if (!std::isfinite(fraction)) return fraction;
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.4f", fraction);
  return std::stod(buf) * 100.0;
}

nlohmann::json PercentJson(double fraction) { return Pct(fraction); }

nlohmann::json PassToJson(const eval::PassMetrics& m) {
  return {{"threshold", m.threshold},
          {"recall", m.recall_point},
          {"smota", Pct(m.smota)},
          {"mota", Pct(m.mota)},
          {"motp", Pct(m.motp)},
          {"tp", m.tp},
          {"fp", m.fp},
          {"fn", m.fn},
          {"ids", m.ids},
          {"frag", m.frag},
          {"recall_achieved", Pct(m.recall)},
          {"precision", Pct(m.precision)},
          {"f1", Pct(m.f1)},
          {"mt", Pct(m.mt)},
          {"ml", Pct(m.ml)},
          {"far", m.far}};
}

nlohmann::json SummaryToJson(const eval::EvalSummary& s, bool per_recall) {
  const eval::PassMetrics& b = s.best;
  nlohmann::json j = {{"samota", Pct(s.samota)},
                      {"amota", Pct(s.amota)},
                      {"amotp", Pct(s.amotp)},
                      {"mota", Pct(b.mota)},
                      {"motp", Pct(b.motp)},
                      {"mt", Pct(b.mt)},
                      {"ml", Pct(b.ml)},
                      {"ids", b.ids},
                      {"frag", b.frag},
                      {"tp", b.tp},
                      {"fp", b.fp},
                      {"fn", b.fn},
                      {"recall", Pct(b.recall)},
                      {"precision", Pct(b.precision)},
                      {"best_threshold", b.threshold},
                      {"samota_exact", s.samota},
                      {"amota_exact", s.amota},
                      {"amotp_exact", s.amotp}};
  if (per_recall) {
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& m : s.sweep) rows.push_back(PassToJson(m));
    j["sweep"] = rows;
  }
  return j;
}

nlohmann::json TrackEvalToJson(const eval::TrackEvalSummary& s, bool hota, bool identity,
                               bool per_alpha) {
  nlohmann::json j = nlohmann::json::object();
  const eval::HotaMetrics& h = s.hota;
  if (hota) {
    for (const auto& [key, values] :
         {std::pair{"hota", &h.hota}, std::pair{"deta", &h.det_a}, std::pair{"assa", &h.ass_a},
          std::pair{"loca", &h.loc_a}, std::pair{"detre", &h.det_re}, std::pair{"detpr", &h.det_pr},
          std::pair{"assre", &h.ass_re}, std::pair{"asspr", &h.ass_pr}})
      j[key] = Pct(eval::AlphaMean(*values));
  }
  if (identity) {
    j["idf1"] = Pct(s.identity.idf1);
    j["idr"] = Pct(s.identity.idr);
    j["idp"] = Pct(s.identity.idp);
  }
  if (hota && per_alpha) {
    auto array = [](const eval::PerAlpha& a) { return nlohmann::json(a); };
    j["hota_alpha"] = {{"alpha", array(eval::HotaAlphas())},
                       {"hota", array(h.hota)},
                       {"deta", array(h.det_a)},
                       {"assa", array(h.ass_a)},
                       {"loca", array(h.loc_a)}};
  }
  return j;
}

nlohmann::json EvaluationDocument(const std::vector<eval::SequenceData>& sequences,
                                  const std::vector<eval::SplitEvaluation>& by_protocol, double iou,
                                  const eval::TrackEvalSplit* trackeval) {
  nlohmann::json doc = {{"iou", iou},
                        {"overall", nlohmann::json::object()},
                        {"per_sequence", nlohmann::json::object()}};
  for (size_t i = 0; i < by_protocol.size(); ++i) {
    const char* p = eval::ProtocolName(eval::kReportedProtocols[i]);
    doc["overall"][p] = SummaryToJson(by_protocol[i].overall, false);
    if (trackeval) doc["overall"][p].update(TrackEvalToJson(trackeval->overall, true, true, false));
    for (size_t k = 0; k < sequences.size(); ++k) {
      nlohmann::json& one = doc["per_sequence"][sequences[k].name][p];
      one = SummaryToJson(by_protocol[i].per_sequence[k], false);
      if (trackeval) one.update(TrackEvalToJson(trackeval->per_sequence[k], true, true, false));
    }
  }
  return doc;
}

nlohmann::json MeanOverClasses(const std::vector<nlohmann::json>& classes) {
  nlohmann::json mean = nlohmann::json::object();
  for (const char* k :
       {"samota",      "amota",       "amotp",     "mota",     "motp",          "mt",
        "ml",          "recall",      "precision", "coverage", "mean_best_iou", "samota_exact",
        "amota_exact", "amotp_exact", "hota",      "deta",     "assa",          "loca",
        "detre",       "detpr",       "assre",     "asspr",    "idf1",          "idr",
        "idp"}) {
    double sum = 0;
    bool all = true, any = false;
    for (const nlohmann::json& c : classes) any = any || c.contains(k);
    if (!any) continue;  // a field none of them has (cdkf eval's coverage in a stored document)
    for (const nlohmann::json& c : classes) {
      if (!c.contains(k) || !c[k].is_number()) {
        all = false;
        break;
      }
      sum += c[k].get<double>();
    }
    const double m = sum / static_cast<double>(classes.size());
    const bool exact = std::string(k).find("_exact") != std::string::npos;
    mean[k] = !all    ? nlohmann::json(nullptr)
              : exact ? nlohmann::json(m)
                      : nlohmann::json(std::round(m * 100) / 100);
  }
  for (const char* k : {"ids", "frag", "tp", "fp", "fn", "coverage_gt"}) {
    bool any = false;
    for (const nlohmann::json& c : classes) any = any || c.contains(k);
    if (!any) continue;
    int64_t sum = 0;
    for (const nlohmann::json& c : classes)
      if (c.contains(k) && c[k].is_number_integer()) sum += c[k].get<int64_t>();
    mean[k] = sum;
  }
  return mean;
}

std::vector<std::string> ClassesToEvaluate(const std::vector<eval::SequenceData>& sequences) {
  std::vector<std::string> classes;
  for (const char* c : {"car", "pedestrian", "cyclist"}) {
    bool tracked = false, labelled = false;
    for (const eval::SequenceData& sd : sequences) {
      for (const eval::TrackingObject& o : sd.results) tracked = tracked || o.type == c;
      for (const eval::TrackingObject& o : sd.ground_truth) labelled = labelled || o.type == c;
    }
    if (tracked && labelled) classes.push_back(c);
  }
  if (classes.empty()) classes.push_back("car");
  return classes;
}

nlohmann::json ClassesDocument(const std::vector<std::string>& classes,
                               std::vector<nlohmann::json> docs) {
  std::string class_list;
  for (const std::string& c : classes) class_list += (class_list.empty() ? "" : ",") + c;
  if (docs.size() == 1) {
    nlohmann::json doc = std::move(docs[0]);
    doc["class"] = class_list;
    return doc;
  }
  nlohmann::json doc = {{"iou", docs[0]["iou"]},
                        {"overall", nlohmann::json::object()},
                        {"per_sequence", nlohmann::json::object()},
                        {"classes", nlohmann::json::object()},
                        {"class", class_list}};
  for (eval::Protocol protocol : eval::kReportedProtocols) {
    const char* p = eval::ProtocolName(protocol);
    std::vector<nlohmann::json> overall;
    for (const nlohmann::json& d : docs) overall.push_back(d["overall"][p]);
    doc["overall"][p] = MeanOverClasses(overall);
    for (const auto& [name, unused] : docs[0]["per_sequence"].items()) {
      std::vector<nlohmann::json> one;
      for (const nlohmann::json& d : docs) one.push_back(d["per_sequence"][name][p]);
      doc["per_sequence"][name][p] = MeanOverClasses(one);
    }
  }
  for (size_t i = 0; i < classes.size(); ++i) {
    doc["classes"][classes[i]] = {{"overall", std::move(docs[i]["overall"])},
                                  {"per_sequence", std::move(docs[i]["per_sequence"])}};
  }
  return doc;
}

}  // namespace cdkf::dataset
