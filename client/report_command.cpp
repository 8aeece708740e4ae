// cdkf report: a self-contained HTML page (inline CSS and SVG, nothing fetched from a network)
// about a run stored by cdkf-server or about result files, with one .svg file per plot beside it
// for CI artefacts:
//   index.html            run information, overall summary (both protocols), per-sequence tables,
//                         the recall sweeps plotted (sMOTA and MOTA against recall), and
//                         bird's-eye-view plots of chosen frames (ground truth, each agent's
//                         detections, the fused representatives, the tracks with their ids)
//   sweep-<protocol>.svg  the sweep plots (several classes: sweep-<class>-<protocol>.svg)
//   bev-<seq>-<frame>.svg the bird's-eye views
//   summary.json          {"run", "evaluation", "sweep"}: usable as a cdkf gate --baseline; the
//                         sweep is {protocol: rows}, with several classes {class: {protocol: rows}}
//   results/              (server form) the run's tracks as result files, as cdkf export writes
//
// Classes: the evaluation covers the classes cdkf-server evaluates (dataset::ClassesToEvaluate);
// the page names the class, and with several the summary and per-sequence tables hold their
// mean and are followed by each class's. The server form writes each track with its stored
// class; tracks a server before schema 5 stored carry none: they are written as the evaluated
// class, and a run of several classes of such a server gets no sweep.
//
// The server form takes the run's stored evaluation for the tables and re-evaluates its exported
// tracks against --labels for the sweep, which the server does not store. The representatives
// are what the pipeline itself gave its tracker at each drawn frame (PerClassPipeline's
// last_measurements, the "representatives" of cdkf track --dump-stages), from tracking the
// frame's sequence with the run's configuration on the --det boxes (in the ego frame, as cdkf
// track and cdkf submit read them): every stage and rule of that configuration, no copy of them.
// The output depends only on the inputs (no clock), so the same inputs give the same bytes.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/eval_json.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/dataset/text_fields.h"
#include "cdkf/eval/trackeval.h"
#include "cdkf/eval/tracking_eval.h"
#include "cdkf/tracker/cdkf_pipeline.h"
#include "commands.h"
#include "rpc.h"
#include "service_util.h"
#include "svg_plot.h"

namespace cdkf::client {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kPrefix = "cdkf report: ";
// The protocols' names in the order of eval::kReportedProtocols.
constexpr const char* kProtocols[] = {eval::ProtocolName(eval::kReportedProtocols[0]),
                                      eval::ProtocolName(eval::kReportedProtocols[1])};
// Columns of the summary tables: key, heading.
constexpr std::pair<const char*, const char*> kColumns[] = {
    {"samota", "sAMOTA"}, {"amota", "AMOTA"},
    {"amotp", "AMOTP"},   {"mota", "MOTA"},
    {"motp", "MOTP"},     {"mt", "MT"},
    {"ml", "ML"},         {"ids", "IDS"},
    {"frag", "FRAG"},     {"tp", "TP"},
    {"fp", "FP"},         {"fn", "FN"},
    {"recall", "Recall"}, {"precision", "Precision"},
    {"hota", "HOTA"},     {"deta", "DetA"},
    {"assa", "AssA"},     {"idf1", "IDF1"}};
// Colours of the agents' detections, in --det order (then repeating).
constexpr const char* kAgentColors[] = {"#1f77b4", "#2ca02c", "#17becf",
                                        "#bcbd22", "#8c564b", "#e377c2"};
constexpr const char* kGtColor = "#000000";
constexpr const char* kRepColor = "#9467bd";
constexpr const char* kTrackColor = "#d62728";

std::string H(const std::string& s) { return XmlEscape(s); }

// One number format: counts as integers, every other value with two decimals.
std::string Cell(const json& block, const char* key) {
  if (!block.is_object() || !block.contains(key) || !block[key].is_number()) return "n/a";
  const json& v = block[key];
  if (v.is_number_integer()) return v.dump();
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.2f", v.get<double>());
  return buf;
}

struct Sequence {
  dataset::SeqmapEntry entry;
  std::vector<eval::TrackingObject> ground_truth;  // empty without --labels
  std::vector<eval::TrackingObject> results;
};

struct FrameRef {
  std::string sequence;
  int frame = 0;
};

// One AB3DMOT-style evaluation per class (dataset::ClassesToEvaluate, as the server chooses them)
// and protocol over all sequences (with the sweep) and per sequence, laid out like the server's
// stored evaluation (dataset::ClassesDocument). `sweeps` gets {protocol: rows} with one class,
// {class: {protocol: rows}} with several; `alphas` TrackEval's HOTA, DetA, AssA and LocA per alpha
// ({"alpha", "hota", ...}, of every protocol: HOTA has no threshold), {class: ...} with several.
Status Evaluate(const std::vector<Sequence>& seqs, double iou, json* evaluation, json* sweeps,
                json* alphas) {
  std::vector<eval::SequenceData> all;
  for (const Sequence& s : seqs) {
    eval::SequenceData d;
    d.name = s.entry.name;
    d.num_frames = s.entry.num_frames();
    d.ground_truth = s.ground_truth;
    d.results = s.results;
    all.push_back(std::move(d));
  }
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
  const json e = dataset::ClassesDocument(classes, std::move(docs));
  if (evaluation != nullptr) *evaluation = e;
  return Status::Ok();
}

// The classes of an evaluation document: those under "classes" in the order of "class", or the
// one "class" names (car for a document from before classes).
std::vector<std::string> ClassesOfDocument(const json& e) {
  std::vector<std::string> out;
  std::stringstream ss(e.contains("class") && e["class"].is_string()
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

std::vector<SvgPlot::Point> Footprint(const Box3D& b) {
  std::vector<SvgPlot::Point> pts;
  for (const Eigen::Vector2d& c : FootprintCcw(b)) pts.emplace_back(c.x(), c.y());
  return pts;
}

// The centre of the box and the middle of its front edge (local +x), to show the heading.
std::vector<SvgPlot::Point> Heading(const Box3D& b) {
  return {{b.x, b.z}, {b.x + 0.5 * b.l * std::cos(b.yaw), b.z - 0.5 * b.l * std::sin(b.yaw)}};
}

std::string Fixed(double v, int decimals) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

// The tracker's input after fusion and clustering at the given frames (indices into the
// sequence) when `params` tracks the whole sequence: the pipeline's own record of its stages.
std::map<size_t, std::vector<tracker::Detection>> RepresentativesAt(
    const tracker::CdkfParams& params, const tracker::AgentFrames& per_agent,
    const std::set<size_t>& frames) {
  std::map<size_t, std::vector<tracker::Detection>> out;
  int next_id = 1;
  tracker::TrackSequence(params, per_agent, &next_id,
                         [&](size_t f, const tracker::PerClassPipeline& pipeline) {
                           if (frames.count(f)) out[f] = pipeline.last_measurements();
                         });
  return out;
}

// The bird's-eye view (x, z ground plane, ego frame) of one frame. `per_agent` and
// `representatives` (RepresentativesAt) are null without --det.
std::string BevSvg(const std::string& id, const FrameRef& fr, const Sequence& seq,
                   const std::vector<std::string>& agent_names,
                   const tracker::AgentFrames* per_agent,
                   const std::vector<tracker::Detection>* representatives, bool have_labels,
                   int* counts) {
  std::vector<Box3D> gt, tracks_box;
  std::vector<int> gt_ids, track_ids;
  std::vector<double> track_scores;
  for (const auto& o : seq.ground_truth)
    if (o.frame == fr.frame && o.type != "dontcare")
      gt.push_back(o.box), gt_ids.push_back(o.track_id);
  for (const auto& o : seq.results) {
    if (o.frame != fr.frame) continue;
    tracks_box.push_back(o.box);
    track_ids.push_back(o.track_id);
    track_scores.push_back(o.score);
  }
  std::vector<tracker::AgentFrame> frame;
  std::vector<tracker::Detection> reps;
  if (per_agent != nullptr) {
    const size_t f = static_cast<size_t>(fr.frame - seq.entry.first);
    for (const auto& agent : *per_agent) {
      tracker::AgentFrame af;
      af.detections = agent[f];
      frame.push_back(std::move(af));
    }
    if (representatives != nullptr) reps = *representatives;
  }

  // Limits: every drawn corner and the ego origin, with a margin.
  double x0 = 0, x1 = 0, z0 = 0, z1 = 0;
  auto extend = [&](const Box3D& b) {
    for (const auto& [x, z] : Footprint(b)) {
      x0 = std::min(x0, x), x1 = std::max(x1, x), z0 = std::min(z0, z), z1 = std::max(z1, z);
    }
  };
  for (const Box3D& b : gt) extend(b);
  for (const Box3D& b : tracks_box) extend(b);
  for (const auto& af : frame)
    for (const auto& d : af.detections) extend(d.box);
  for (const auto& d : reps) extend(d.box);
  SvgPlot plot(id, 900, 620);
  plot.SetTitle("Sequence " + fr.sequence + ", frame " + std::to_string(fr.frame) +
                ": bird's-eye view (ego frame)");
  plot.SetAxisLabels("x [m] (forward)", "z [m] (lateral, left)");
  plot.SetLimits(x0 - 5, x1 + 5, z0 - 5, z1 + 5, true);

  SvgStyle gt_style{kGtColor, 2.0, "none", 1.0, ""};
  if (have_labels) {
    plot.AddLegend("ground truth (" + std::to_string(gt.size()) + ")", gt_style);
    for (size_t i = 0; i < gt.size(); ++i) {
      plot.Polygon(Footprint(gt[i]), gt_style, "gt",
                   "ground truth id " + std::to_string(gt_ids[i]));
    }
  }
  for (size_t a = 0; a < frame.size(); ++a) {
    SvgStyle s{kAgentColors[a % std::size(kAgentColors)], 1.2, "none", 1.0, "4 3"};
    plot.AddLegend("agent " + agent_names[a] + " detections (" +
                       std::to_string(frame[a].detections.size()) + ")",
                   s);
    for (const auto& d : frame[a].detections) {
      plot.Polygon(Footprint(d.box), s, "det det-" + std::to_string(a),
                   "agent " + agent_names[a] + ", score " + Fixed(d.score, 3));
    }
  }
  if (per_agent != nullptr) {
    SvgStyle s{kRepColor, 1.5, kRepColor, 0.25, ""};
    plot.AddLegend("fused representatives (" + std::to_string(reps.size()) + ")", s);
    for (const auto& d : reps) {
      plot.Polygon(Footprint(d.box), s, "rep",
                   "representative, score " + Fixed(d.score, 3) + " at x " + Fixed(d.box.x, 2) +
                       " m, z " + Fixed(d.box.z, 2) + " m");
    }
  }
  SvgStyle ts{kTrackColor, 2.2, "none", 1.0, ""};
  plot.AddLegend("tracks with ids (" + std::to_string(tracks_box.size()) + ")", ts);
  for (size_t i = 0; i < tracks_box.size(); ++i) {
    const std::string tip =
        "track " + std::to_string(track_ids[i]) + ", score " + Fixed(track_scores[i], 3);
    plot.Polygon(Footprint(tracks_box[i]), ts, "track", tip);
    plot.Polyline(Heading(tracks_box[i]), ts, "track-heading");
    const Box3D& b = tracks_box[i];
    plot.Text({b.x + 0.6 * std::max(b.l, b.w), b.z + 0.6 * std::max(b.l, b.w)},
              std::to_string(track_ids[i]), kTrackColor, 12, "track-id");
  }
  plot.Marker({0, 0}, 4, SvgStyle{"#333333", 1, "#333333", 1.0, ""}, "ego", "ego origin");
  counts[0] = static_cast<int>(gt.size());
  counts[1] = 0;
  for (const auto& af : frame) counts[1] += static_cast<int>(af.detections.size());
  counts[2] = static_cast<int>(reps.size());
  counts[3] = static_cast<int>(tracks_box.size());
  return plot.Render();
}

// The sweep plot `sweep-<tag>` of `what` ("protocol 3d", "class car, protocol 3d").
// TrackEval's HOTA, DetA and AssA against the localization threshold alpha (the 19 alphas).
std::string AlphaSvg(const std::string& tag, const std::string& what, const json& a) {
  SvgPlot plot("alpha-" + tag, 900, 420);
  plot.SetTitle("HOTA, DetA and AssA against alpha, " + what);
  plot.SetAxisLabels("alpha (localization threshold)", "[%]");
  plot.SetLimits(0, 1, 0, 100, false);
  const struct {
    const char* key;
    const char* label;
    SvgStyle style;
  } lines[] = {{"hota", "HOTA", {"#1f77b4", 2.0, "none", 1.0, ""}},
               {"deta", "DetA", {"#2ca02c", 2.0, "none", 1.0, "6 3"}},
               {"assa", "AssA", {"#d62728", 2.0, "none", 1.0, "2 2"}}};
  const json& alpha = a.contains("alpha") ? a["alpha"] : json::array();
  for (const auto& l : lines) {
    std::vector<SvgPlot::Point> points;
    if (a.contains(l.key)) {
      for (size_t i = 0; i < alpha.size() && i < a[l.key].size(); ++i)
        points.emplace_back(alpha[i].get<double>(), 100.0 * a[l.key][i].get<double>());
    }
    plot.AddLegend(l.label, l.style);
    plot.Polyline(points, l.style, l.key);
    for (const auto& p : points) {
      plot.Marker(p, 2.5, SvgStyle{l.style.stroke, 1, l.style.stroke, 1.0, ""},
                  std::string(l.key) + "-point",
                  std::string("alpha ") + Fixed(p.first, 2) + ": " + l.label + " " +
                      Fixed(p.second, 2));
    }
  }
  return plot.Render();
}

std::string SweepSvg(const std::string& tag, const std::string& what, const json& rows) {
  SvgPlot plot("sweep-" + tag, 900, 420);
  plot.SetTitle("Recall sweep, " + what + ": sMOTA and MOTA against recall");
  plot.SetAxisLabels("recall", "[%]");
  double lo = 0;
  std::vector<SvgPlot::Point> smota, mota;
  for (const json& r : rows) {
    const double rec = r["recall"].get<double>();
    if (r["smota"].is_number()) smota.emplace_back(rec, r["smota"].get<double>());
    if (r["mota"].is_number()) mota.emplace_back(rec, r["mota"].get<double>());
  }
  for (const auto& p : smota) lo = std::min(lo, p.second);
  for (const auto& p : mota) lo = std::min(lo, p.second);
  plot.SetLimits(0, 1, std::floor(lo / 10) * 10, 100, false);
  const SvgStyle ss{"#1f77b4", 2.0, "none", 1.0, ""}, ms{"#ff7f0e", 2.0, "none", 1.0, "6 3"};
  plot.AddLegend("sMOTA", ss);
  plot.AddLegend("MOTA", ms);
  plot.Polyline(smota, ss, "smota");
  plot.Polyline(mota, ms, "mota");
  for (const auto& p : smota) {
    plot.Marker(p, 2.5, SvgStyle{ss.stroke, 1, ss.stroke, 1.0, ""}, "smota-point",
                "recall " + Fixed(p.first, 3) + ": sMOTA " + Fixed(p.second, 2));
  }
  for (const auto& p : mota) {
    plot.Marker(p, 2.5, SvgStyle{ms.stroke, 1, ms.stroke, 1.0, ""}, "mota-point",
                "recall " + Fixed(p.first, 3) + ": MOTA " + Fixed(p.second, 2));
  }
  if (rows.empty()) plot.Text({0.35, 50}, "no recall point reached", "#666666", 14, "empty");
  return plot.Render();
}

std::string MetricHeader(const std::string& first) {
  std::string s = "<tr><th>" + first + "</th>";
  for (const auto& [key, head] : kColumns) s += std::string("<th>") + head + "</th>";
  return s + "</tr>\n";
}

std::string MetricRow(const std::string& id, const std::string& label, const json& block) {
  std::string s = "<tr id=\"" + H(id) + "\"><td>" + H(label) + "</td>";
  for (const auto& [key, head] : kColumns) s += "<td>" + Cell(block, key) + "</td>";
  return s + "</tr>\n";
}

constexpr const char* kCss =
    R"(body{font-family:"DejaVu Sans",Arial,sans-serif;margin:24px;color:#222;max-width:1200px}
h1{font-size:22px}h2{font-size:18px;margin-top:28px;border-bottom:1px solid #ccc}h3{font-size:15px}
table{border-collapse:collapse;margin:8px 0;font-size:13px}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f0f0f0}td:first-child,th:first-child{text-align:left}
table.kv td{text-align:left}
figure{margin:12px 0}figcaption{font-size:12px;color:#555}
.note{font-size:12px;color:#555}
svg.cdkf-plot{max-width:100%;height:auto;border:1px solid #ddd}
)";

// Sets data-plots / data-plots-rendered on <body> once the page is laid out, so a headless
// browser's DOM dump shows that every plot got a size. Plain inline script, nothing fetched.
constexpr const char* kRenderCheck = R"(<script>
(function () {
  var plots = document.querySelectorAll('svg.cdkf-plot');
  var rendered = 0;
  for (var i = 0; i < plots.length; i++) {
    var r = plots[i].getBoundingClientRect();
    if (r.width > 0 && r.height > 0 && plots[i].querySelector('g.data')) rendered++;
  }
  document.body.setAttribute('data-plots', String(plots.length));
  document.body.setAttribute('data-plots-rendered', String(rendered));
})();
</script>
)";

Status WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << text;
  f.close();
  if (!f) return Status::IoError(path.string() + ": cannot write the file");
  return Status::Ok();
}

// The server side: the run's summary and its tracks, written as result files under `dir`;
// *typed says whether every track carried its class (a server of schema 5 or later).
int FetchRun(const ReportArgs& a, const std::string& dir, json* summary,
             std::vector<std::string>* names, bool* typed, std::ostream& err) {
  *typed = true;
  int code = kExitOk;
  std::unique_ptr<Session> session = Connect(a.service, err, "report", &code);
  if (!session) return code;
  if (int rc = FetchSummary(*session, a.run_id, "report", summary, err); rc != kExitOk) return rc;
  const json& e = (*summary)["evaluation"];
  if (std::string why; NotEvaluated(e, &why)) {
    err << kPrefix << "run " << a.run_id << " was not evaluated (" << why
        << "): a report needs its metrics\n";
    return kExitUsage;
  }
  if (!e.is_object() || !e.contains("per_sequence")) {
    err << kPrefix << "run " << a.run_id << " is " << (*summary)["run"].value("status", "")
        << ": it has no stored evaluation (not complete)\n";
    return kExitServerError;
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    err << kPrefix << dir << ": cannot create: " << ec.message() << "\n";
    return kExitUsage;
  }
  // Tracks stored before the store kept each track's class carry none: they take the evaluated
  // class when there is one (car with several; the sweep is then not recomputed, see RunReport).
  const std::vector<std::string> classes = ClassesOfDocument(e);
  int type = 2;
  for (int t = 1; t <= 3 && classes.size() == 1; ++t) {
    std::string n = dataset::TypeName(t);
    n[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(n[0])));
    if (n == classes[0]) type = t;
  }
  for (const auto& [name, v] : e["per_sequence"].items()) {
    json tracks;
    if (int rc = FetchTracks(*session, a.run_id, name, -1, "report", &tracks, err); rc != kExitOk) {
      return rc;
    }
    std::string text;
    for (const json& t : tracks) {  // as cdkf export writes them
      tracker::TrackOutput o;
      o.id = t["id"].get<int>();
      o.box = Box3D{t["x"].get<double>(),  t["y"].get<double>(), t["z"].get<double>(),
                    t["l"].get<double>(),  t["w"].get<double>(), t["h"].get<double>(),
                    t["yaw"].get<double>()};
      const auto of_class = t.find("type");
      const bool has_type = of_class != t.end() && of_class->is_number_integer();
      *typed = *typed && has_type;
      o.info.type = has_type ? of_class->get<int>() : type;
      o.info.score = t["score"].get<double>();
      text += dataset::FormatResultLine(t["frame"].get<int>(), o);
    }
    if (Status st = dataset::WriteTextFile(dir + "/" + name + ".txt", text); !st.ok()) {
      err << kPrefix << st.message() << "\n";
      return kExitUsage;
    }
    names->push_back(name);
  }
  return kExitOk;
}

}  // namespace

void RegisterReport(CLI::App& app, ReportArgs& a, int& exit_code) {
  CLI::App* cmd = app.add_subcommand(
      "report",
      "Write a self-contained HTML report with SVG plots of a run (cdkf report RUN) "
      "or of result files (cdkf report --results DIR)");
  cmd->add_option("run", a.run_id, "Run id on cdkf-server (leave out with --results)");
  cmd->add_option("--out", a.out, "Output folder (index.html and one .svg per plot)")->required();
  cmd->add_option("--results", a.results, "Offline: folder of tracker result files SSSS.txt");
  cmd->add_option("--det", a.det,
                  "Agent detections NAME=DIR in the ego frame (repeatable; ego first), drawn "
                  "and fused for the bird's-eye views");
  cmd->add_option("--labels", a.labels,
                  "Ground-truth label folder (drawn; needed for the recall sweep)");
  cmd->add_option("--seqmap", a.seqmap, "Seqmap file (the one the run was submitted with)");
  cmd->add_option("--preset", a.preset,
                  "Preset whose pipeline draws the representatives (default: the run's stored "
                  "configuration, offline cdkf)");
  cmd->add_option("--config", a.config, "JSON tracker configuration (overrides --preset)");
  cmd->add_option("--iou", a.iou, "Offline: 3D IoU threshold of a match");
  cmd->add_option("--frames", a.frames,
                  "Frames for bird's-eye views: SEQ:FRAME,SEQ:FRAME (default: the middle frame of "
                  "each of the first four sequences)");
  cmd->add_option("--title", a.title, "Page title");
  AddDdsOptions(cmd, a.service);
  cmd->callback([&a, &exit_code]() { exit_code = RunReport(a, std::cout, std::cerr); });
}

int RunReport(const ReportArgs& a, std::ostream& out, std::ostream& err) {
  const bool server = a.run_id != 0;
  // Arguments first.
  if (a.out.empty()) {
    err << kPrefix << "--out is required\n";
    return kExitUsage;
  }
  if (server == !a.results.empty()) {
    err << kPrefix << "give either a RUN (from cdkf-server) or --results DIR (offline)\n";
    return kExitUsage;
  }
  if (!server && (a.labels.empty() || a.seqmap.empty())) {
    err << kPrefix << "--results needs --labels and --seqmap\n";
    return kExitUsage;
  }
  for (const auto& [opt, dir] :
       {std::pair<const char*, std::string>{"--labels", a.labels}, {"--results", a.results}}) {
    if (!dir.empty() && !fs::is_directory(dir)) {
      err << kPrefix << opt << " " << dir << ": not a directory\n";
      return kExitUsage;
    }
  }
  if (!(a.iou > 0 && a.iou <= 1)) {
    err << kPrefix << "--iou " << a.iou << ": expected a value in (0, 1]\n";
    return kExitUsage;
  }
  Result<std::vector<AgentInput>> agents = ParseAgents(a.det);
  if (!agents.ok()) {
    err << kPrefix << agents.status().message() << "\n";
    return kExitUsage;
  }
  std::vector<dataset::SeqmapEntry> seqmap;
  if (!a.seqmap.empty()) {
    auto s = dataset::ReadSeqmap(a.seqmap);
    if (!s.ok()) {
      err << kPrefix << s.status().message() << "\n";
      return kExitUsage;
    }
    seqmap = *s;
  }
  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec || !fs::is_directory(a.out)) {
    err << kPrefix << "--out " << a.out << ": cannot create: " << ec.message() << "\n";
    return kExitUsage;
  }
  const fs::path out_dir(a.out);

  // The run (server form) and where the result files are.
  json summary = nullptr;
  std::string results_dir = a.results;
  std::vector<std::string> run_sequences;
  bool tracks_typed = false;  // every stored track carried its class
  if (server) {
    results_dir = (out_dir / "results").string();
    if (int rc = FetchRun(a, results_dir, &summary, &run_sequences, &tracks_typed, err);
        rc != kExitOk) {
      return rc;
    }
  }
  const json run = server ? summary["run"] : json(nullptr);

  // The fusion parameters.
  std::string preset_note;
  Result<tracker::CdkfParams> params = Status::Internal("unset");
  if (!a.config.empty()) {
    params = dataset::LoadConfigFile(a.config);
    preset_note = "config " + a.config;
  } else if (server && a.preset.empty() && run.contains("config") && run["config"].is_object()) {
    // The configuration the server ran, as it stored it.
    params = dataset::ParseConfig(run["config"].dump(), "run " + std::to_string(a.run_id) +
                                                            "'s stored configuration");
    preset_note = "the run's configuration";
  } else {
    std::string name = !a.preset.empty() ? a.preset : server ? run.value("preset", "") : "cdkf";
    params = dataset::PresetByName(name);
    if (!params.ok() && a.preset.empty()) {
      err << kPrefix << "warning: the run's preset '" << name
          << "' is not a named preset; the representatives use preset cdkf (give --preset or "
             "--config)\n";
      name = "cdkf";
      params = dataset::PresetByName(name);
    }
    preset_note = "preset " + name;
  }
  if (!params.ok()) {
    err << kPrefix << params.status().message() << "\n";
    return kExitUsage;
  }

  // The sequences: the seqmap's, or (server form without --seqmap) the run's, with the frame
  // range its tracks cover.
  std::vector<Sequence> seqs;
  if (!seqmap.empty()) {
    for (const auto& e : seqmap) seqs.push_back({e, {}, {}});
  } else {
    for (const std::string& n : run_sequences) seqs.push_back({{n, 0, 0}, {}, {}});
  }
  for (Sequence& s : seqs) {
    auto res = dataset::ReadTrackingFile((fs::path(results_dir) / (s.entry.name + ".txt")).string(),
                                         dataset::TrackingFileKind::kResults);
    if (!res.ok()) {
      err << kPrefix << res.status().message() << "\n";
      return kExitUsage;
    }
    s.results = std::move(*res);
    if (seqmap.empty() && !s.results.empty()) {
      s.entry.first = s.entry.last = s.results.front().frame;
      for (const auto& o : s.results) {
        s.entry.first = std::min(s.entry.first, o.frame);
        s.entry.last = std::max(s.entry.last, o.frame);
      }
    }
    if (!a.labels.empty()) {
      auto gt = dataset::ReadTrackingFile((fs::path(a.labels) / (s.entry.name + ".txt")).string(),
                                          dataset::TrackingFileKind::kLabels);
      if (!gt.ok()) {
        err << kPrefix << gt.status().message() << "\n";
        return kExitUsage;
      }
      s.ground_truth = std::move(*gt);
    }
  }
  Result<std::vector<FrameRef>> frames = ParseFrames(a.frames, seqs);
  if (!frames.ok()) {
    err << kPrefix << frames.status().message() << "\n";
    return kExitUsage;
  }

  // Evaluation: computed offline; stored by the server (the sweep re-evaluated here). A server
  // before schema 5 stored no track's class (its runs are of one class but for the last ones):
  // a run of several classes gets a sweep only where its tracks carry their class.
  json evaluation = server ? summary["evaluation"] : json(nullptr), sweeps = json::object(),
       alphas = json::object();
  const bool several_stored = server && ClassesOfDocument(evaluation).size() > 1 &&
                              !tracks_typed;
  const bool can_sweep = !a.labels.empty() && !seqmap.empty() && !several_stored;
  if (!server) {
    if (Status st = Evaluate(seqs, a.iou, &evaluation, &sweeps, &alphas); !st.ok()) {
      err << kPrefix << st.message() << "\n";
      return kExitUsage;
    }
  } else {
    if (can_sweep) {
      const double iou = evaluation.value("iou", 0.25);
      json local = nullptr;
      if (Status st = Evaluate(seqs, iou, &local, &sweeps, &alphas); !st.ok()) {
        err << kPrefix << st.message() << "\n";
        return kExitUsage;
      }
      for (const char* p : kProtocols) {
        if (evaluation["overall"].contains(p) &&
            local["overall"][p]["samota"] != evaluation["overall"][p]["samota"]) {
          err << kPrefix << "warning: protocol " << p << ": the exported tracks evaluate to sAMOTA "
              << local["overall"][p]["samota"].dump() << " against --labels, the stored "
              << "evaluation says " << evaluation["overall"][p]["samota"].dump()
              << " (other labels or seqmap than the run's?)\n";
        }
      }
    }
  }

  // Plots.
  std::vector<std::pair<std::string, std::string>> svgs;  // id, svg
  std::string sweep_html, bev_html;
  const std::vector<std::string> classes = ClassesOfDocument(evaluation);
  const bool several = classes.size() > 1;
  if (can_sweep) {
    for (const std::string& c : classes) {
      if (several) sweep_html += "<h3>Class " + H(c) + "</h3>\n";
      {  // HOTA against alpha: one plot per class (it has no protocol)
        const std::string tag = several ? c : std::string("all");
        const std::string svg = AlphaSvg(tag, several ? "class " + c : "class " + classes[0],
                                         several ? alphas[c] : alphas);
        svgs.emplace_back("alpha-" + tag, svg);
        sweep_html += "<figure id=\"figure-alpha-" + H(tag) + "\">\n" + svg +
                      "<figcaption>TrackEval's HOTA and its detection and association parts at "
                      "each of the 19 localization thresholds alpha (3D IoU). <a href=\"alpha-" +
                      H(tag) + ".svg\">SVG file</a></figcaption>\n</figure>\n";
      }
      for (const char* p : kProtocols) {
        // One class: sweep-<protocol>; several: sweep-<class>-<protocol>.
        const std::string tag = several ? c + "-" + p : std::string(p);
        const json& rows = several ? sweeps[c][p] : sweeps[p];
        const std::string what =
            several ? "class " + c + ", protocol " + p : std::string("protocol ") + p;
        const std::string svg = SweepSvg(tag, what, rows);
        svgs.emplace_back("sweep-" + tag, svg);
        const std::string caption =
            several ? "Class " + c + ", protocol " + p : "Protocol " + std::string(p);
        sweep_html += "<figure id=\"figure-sweep-" + H(tag) + "\">\n" + svg + "<figcaption>" +
                      H(caption) + ": " + std::to_string(rows.size()) +
                      " recall points reached. <a href=\"sweep-" + H(tag) +
                      ".svg\">SVG file</a></figcaption>\n</figure>\n";
        sweep_html += "<details><summary>Sweep table, " + H(what) +
                      "</summary>\n<table id=\"sweep-table-" + H(tag) +
                      "\">\n<tr><th>recall</th><th>threshold</th><th>sMOTA</th><th>MOTA</th>"
                      "<th>MOTP</th><th>TP</th><th>FP</th><th>FN</th><th>IDS</th></tr>\n";
        for (const json& r : rows) {
          sweep_html += "<tr><td>" + Fixed(r["recall"].get<double>(), 3) + "</td><td>" +
                        Fixed(r["threshold"].get<double>(), 6) + "</td><td>" + Cell(r, "smota") +
                        "</td><td>" + Cell(r, "mota") + "</td><td>" + Cell(r, "motp") +
                        "</td><td>" + Cell(r, "tp") + "</td><td>" + Cell(r, "fp") + "</td><td>" +
                        Cell(r, "fn") + "</td><td>" + Cell(r, "ids") + "</td></tr>\n";
        }
        sweep_html += "</table>\n</details>\n";
      }
    }
  } else if (several_stored && !a.labels.empty() && !seqmap.empty()) {
    sweep_html =
        "<p class=\"note\" id=\"sweep-missing\">The run's tracks were stored without their "
        "class (by a server before schema 5), so the sweep of a run of several classes cannot "
        "be re-evaluated from them; cdkf report --results of the result files of cdkf track "
        "shows it.</p>\n";
  } else {
    sweep_html =
        "<p class=\"note\" id=\"sweep-missing\">The server does not store the recall "
        "sweep; give --labels and --seqmap to re-evaluate the run's tracks for it.</p>\n";
  }
  std::vector<std::string> agent_names, agent_dirs;
  for (const AgentInput& ag : *agents) {
    agent_names.push_back(ag.name);
    agent_dirs.push_back(ag.dir);
  }
  std::map<std::string, tracker::AgentFrames> detections;  // per sequence, read once
  // The pipeline's representatives at the drawn frames, per sequence (one tracking pass each).
  std::map<std::string, std::map<size_t, std::vector<tracker::Detection>>> representatives;
  for (const FrameRef& fr : *frames) {
    const Sequence* seq = nullptr;
    for (const Sequence& s : seqs)
      if (s.entry.name == fr.sequence) seq = &s;
    const tracker::AgentFrames* per_agent = nullptr;
    if (!agent_dirs.empty()) {
      auto it = detections.find(fr.sequence);
      if (it == detections.end()) {
        auto d = dataset::ReadAgentFrames(agent_dirs, seq->entry);
        if (!d.ok()) {
          err << kPrefix << d.status().message() << "\n";
          return kExitUsage;
        }
        it = detections.emplace(fr.sequence, std::move(*d)).first;
      }
      per_agent = &it->second;
      if (!representatives.count(fr.sequence)) {
        std::set<size_t> wanted;
        for (const FrameRef& other : *frames)
          if (other.sequence == fr.sequence)
            wanted.insert(static_cast<size_t>(other.frame - seq->entry.first));
        representatives[fr.sequence] = RepresentativesAt(*params, *per_agent, wanted);
      }
    }
    const std::vector<tracker::Detection>* reps = nullptr;
    if (per_agent != nullptr) {
      auto& at = representatives[fr.sequence];
      auto r = at.find(static_cast<size_t>(fr.frame - seq->entry.first));
      if (r != at.end()) reps = &r->second;
    }
    char id[96];
    std::snprintf(id, sizeof(id), "bev-%s-%06d", fr.sequence.c_str(), fr.frame);
    int counts[4] = {0, 0, 0, 0};
    const std::string svg =
        BevSvg(id, fr, *seq, agent_names, per_agent, reps, !a.labels.empty(), counts);
    svgs.emplace_back(id, svg);
    bev_html += "<figure id=\"figure-" + H(id) + "\">\n" + svg + "<figcaption>Sequence " +
                H(fr.sequence) + ", frame " + std::to_string(fr.frame) + ": " +
                std::to_string(counts[0]) + " ground-truth boxes, " + std::to_string(counts[1]) +
                " detections of " + std::to_string(agent_names.size()) + " agents, " +
                std::to_string(counts[2]) + " fused representatives (" + H(preset_note) + "), " +
                std::to_string(counts[3]) + " tracks. <a href=\"" + H(id) +
                ".svg\">SVG file</a></figcaption>\n</figure>\n";
  }

  // The page.
  const std::string title = !a.title.empty() ? a.title
                            : server ? "CDKF-Track report: run " + std::to_string(a.run_id) + " '" +
                                           run.value("name", "") + "'"
                                     : "CDKF-Track report: " + a.results;
  std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<title>" +
      H(title) + "</title>\n<style>\n" + kCss + "</style>\n</head>\n<body>\n<h1>" + H(title) +
      "</h1>\n";
  html += "<section id=\"run\">\n<h2>Run</h2>\n<table class=\"kv\" id=\"run-table\">\n";
  auto kv = [&](const std::string& k, const std::string& v) {
    html += "<tr><td>" + H(k) + "</td><td>" + H(v) + "</td></tr>\n";
  };
  if (server) {
    kv("run", std::to_string(a.run_id));
    for (const char* k :
         {"name", "preset", "status", "dataset", "created", "finished", "software_version"}) {
      if (run.contains(k) && run[k].is_string()) kv(k, run[k].get<std::string>());
    }
    if (run.contains("frames")) kv("frames", run["frames"].dump());
    kv("result files", "results/ (the run's tracks, as cdkf export writes them)");
  } else {
    kv("result files", a.results);
  }
  if (!a.labels.empty()) kv("labels", a.labels);
  if (!a.seqmap.empty()) kv("seqmap", a.seqmap);
  std::string agent_list;
  for (const AgentInput& ag : *agents)
    agent_list += (agent_list.empty() ? "" : ", ") + ag.name + "=" + ag.dir;
  if (!agent_list.empty()) kv("agents", agent_list);
  kv("fusion for the representatives", preset_note);
  if (evaluation.contains("iou")) kv("3D IoU threshold", evaluation["iou"].dump());
  std::string class_names;
  for (const std::string& c : classes) class_names += (class_names.empty() ? "" : ", ") + c;
  kv(several ? "classes" : "class", class_names);
  html += "</table>\n</section>\n";
  // Each class's rows (several classes) of one evaluation block: "overall", or "per_sequence".
  const json no_classes = json::object();
  const json& by_class =
      several && evaluation.contains("classes") && evaluation["classes"].is_object()
          ? evaluation["classes"]
          : no_classes;

  html += "<section id=\"summary\">\n<h2>Summary</h2>\n<table id=\"summary-table\">\n" +
          MetricHeader("protocol");
  for (const char* p : kProtocols) {
    if (evaluation["overall"].contains(p)) {
      html += MetricRow(std::string("summary-") + p, p, evaluation["overall"][p]);
    }
  }
  html += "</table>\n";
  if (several) {
    html += "<p class=\"note\" id=\"summary-class\">Classes " + H(class_names) +
            ": the table above is their mean (percentages averaged over the classes, counts "
            "summed); each class:</p>\n<table id=\"summary-classes\">\n" +
            MetricHeader("class, protocol");
    for (const std::string& c : classes) {
      for (const char* p : kProtocols) {
        if (!by_class.contains(c) || !by_class[c]["overall"].contains(p)) continue;
        html += MetricRow("summary-" + c + "-" + p, c + ", " + p, by_class[c]["overall"][p]);
      }
    }
    html += "</table>\n";
  } else {
    html += "<p class=\"note\" id=\"summary-class\">Class " + H(class_names) + ".</p>\n";
  }
  html +=
      "<p class=\"note\">Percentages except IDS, FRAG, TP, FP and FN; MOTA, MOTP, "
      "MT, ML and the counts at the best threshold of the sweep. Protocol ab3dmot is "
      "evaluate.py as shipped, 3d counts every unmatched 3D box as a false positive.</p>\n"
      "</section>\n";

  html += "<section id=\"per-sequence\">\n<h2>Per sequence</h2>\n";
  // One table per protocol (of the mean with several classes), then one per class and protocol.
  auto per_sequence = [&](const json& e, const std::string& c) {
    for (const char* p : kProtocols) {
      const std::string tag = c.empty() ? std::string(p) : c + "-" + p;
      const std::string heading = c.empty() ? std::string("Protocol ") + p +
                                                  (several ? " (mean of the classes)" : "")
                                            : "Class " + c + ", protocol " + p;
      html += "<h3>" + H(heading) + "</h3>\n<table id=\"per-sequence-" + H(tag) + "\">\n" +
              MetricHeader("sequence");
      if (e.contains("per_sequence")) {
        for (const auto& [name, v] : e["per_sequence"].items()) {
          if (v.contains(p)) html += MetricRow("seq-" + tag + "-" + name, name, v[p]);
        }
      }
      html += "</table>\n";
    }
  };
  per_sequence(evaluation, "");
  for (const std::string& c : classes) {
    if (by_class.contains(c)) per_sequence(by_class[c], c);
  }
  html += "</section>\n";
  html += "<section id=\"sweep\">\n<h2>Recall sweep</h2>\n" + sweep_html + "</section>\n";
  html +=
      "<section id=\"bev\">\n<h2>Bird's-eye views</h2>\n<p class=\"note\">Ground plane (x, "
      "z) of the ego frame, equal aspect: ground truth in black, each agent's detections "
      "dashed in its colour, the fused representatives filled, the tracks in red with their "
      "ids and headings.</p>\n" +
      bev_html + "</section>\n";
  html += "<footer class=\"note\">Generated by cdkf report.</footer>\n";
  html += kRenderCheck;
  html += "</body>\n</html>\n";

  for (const auto& [id, svg] : svgs) {
    if (Status st = WriteFile(out_dir / (id + ".svg"), svg); !st.ok()) {
      err << kPrefix << st.message() << "\n";
      return kExitUsage;
    }
  }
  json summary_out = {{"run", run},
                      {"evaluation", evaluation},
                      {"sweep", can_sweep ? sweeps : json(nullptr)},
                      {"hota_alpha", can_sweep ? alphas : json(nullptr)}};
  if (Status st = WriteFile(out_dir / "summary.json", summary_out.dump(2) + "\n"); !st.ok()) {
    err << kPrefix << st.message() << "\n";
    return kExitUsage;
  }
  if (Status st = WriteFile(out_dir / "index.html", html); !st.ok()) {
    err << kPrefix << st.message() << "\n";
    return kExitUsage;
  }
  out << "cdkf report: " << seqs.size() << " sequences, " << svgs.size() << " plots -> "
      << (out_dir / "index.html").string() << "\n";
  return kExitOk;
}

}  // namespace cdkf::client
