#include "report_plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "svg_plot.h"

namespace cdkf::client {

namespace {

using nlohmann::json;

std::string Fixed(double v, int decimals) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

SvgStyle Dot(const SvgStyle& line) { return {line.stroke, 1, line.stroke, 1.0, ""}; }

// Series of several runs: colour, dash and marker shape each (Okabe and Ito's palette).
const SvgStyle kRunStyles[] = {
    {"#0072B2", 2.0, "none", 1.0, ""},    {"#D55E00", 2.0, "none", 1.0, "6 3"},
    {"#009E73", 2.0, "none", 1.0, "2 2"}, {"#CC79A7", 2.0, "none", 1.0, "8 2 2 2"},
    {"#E69F00", 2.0, "none", 1.0, "4 4"}, {"#56B4E9", 2.0, "none", 1.0, "1 3"}};
constexpr MarkerShape kRunShapes[] = {MarkerShape::kCircle,   MarkerShape::kSquare,
                                      MarkerShape::kTriangle, MarkerShape::kDiamond,
                                      MarkerShape::kCircle,   MarkerShape::kSquare};

}  // namespace

std::pair<double, double> Quartiles(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    const double pos = q * static_cast<double>(v.size() - 1);
    const size_t lo = static_cast<size_t>(std::floor(pos));
    const size_t hi = std::min(v.size() - 1, lo + 1);
    return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
  };
  return {at(0.25), at(0.75)};
}

std::string SweepSvg(const std::string& tag, const std::string& what, const json& rows,
                     const json& best) {
  SvgPlot plot("sweep-" + tag, 980, 420);
  plot.SetTitle("sMOTA and MOTA against recall, " + what);
  plot.SetAxisLabels("recall (of the pass at each score threshold)", "sMOTA, MOTA [%]");
  const SvgStyle ss{"#0072B2", 2.0, "none", 1.0, ""}, ms{"#D55E00", 2.0, "none", 1.0, "6 3"};
  const SvgStyle op{"#000000", 2.0, "none", 1.0, ""};
  plot.AddLegend("sMOTA", ss, false);
  plot.AddLegend("MOTA", ms, false);
  plot.AddLegend("operating point (best MOTA)", op, true, MarkerShape::kDiamond);
  double lo = 0;
  std::vector<SvgPlot::Point> smota, mota;
  for (const json& r : rows) {
    const double rec = r["recall"].get<double>();
    if (r["smota"].is_number()) smota.emplace_back(rec, r["smota"].get<double>());
    if (r["mota"].is_number()) mota.emplace_back(rec, r["mota"].get<double>());
  }
  for (const auto& p : smota) lo = std::min(lo, p.second);
  for (const auto& p : mota) lo = std::min(lo, p.second);
  // Above 100 and right of 1 so that a value of 100 or a recall of 1 is not on the frame.
  plot.SetLimits(-0.02, 1.02, std::min(std::floor(lo / 10) * 10, lo - 4), 104, false);
  plot.Polyline(smota, ss, "smota");
  plot.Polyline(mota, ms, "mota");
  for (const auto& p : smota) {
    plot.Marker(p, 2.5, Dot(ss), "smota-point",
                "recall " + Fixed(p.first, 3) + ": sMOTA " + Fixed(p.second, 2));
  }
  for (const auto& p : mota) {
    plot.Marker(p, 2.5, Dot(ms), "mota-point",
                "recall " + Fixed(p.first, 3) + ": MOTA " + Fixed(p.second, 2),
                MarkerShape::kSquare);
  }
  // The operating point: the pass at the best threshold.
  if (best.is_object() && best.contains("best_threshold") && best["best_threshold"].is_number()) {
    const double t = best["best_threshold"].get<double>();
    for (const json& r : rows) {
      if (!r["mota"].is_number() || r["threshold"].get<double>() != t) continue;
      const SvgPlot::Point p{r["recall"].get<double>(), r["mota"].get<double>()};
      plot.Marker(p, 6, SvgStyle{"#000000", 2.0, "none", 1.0, ""}, "operating-point",
                  "operating point: score threshold " + Fixed(t, 4) + ", recall " +
                      Fixed(p.first, 3) + ", MOTA " + Fixed(p.second, 2),
                  MarkerShape::kDiamond);
      break;
    }
  }
  if (rows.empty()) plot.Text({0.35, 50}, "no recall point reached", "#666666", 14, "empty");
  return plot.Render();
}

std::string AlphaSvg(const std::string& tag, const std::string& what, const json& a) {
  SvgPlot plot("alpha-" + tag, 980, 420);
  plot.SetTitle("HOTA, DetA and AssA against alpha, " + what);
  plot.SetAxisLabels("alpha (3D IoU localization threshold)", "HOTA, DetA, AssA [%]");
  const struct {
    const char* key;
    const char* label;
    SvgStyle style;
    MarkerShape shape;
  } lines[] = {{"hota", "HOTA", {"#0072B2", 2.0, "none", 1.0, ""}, MarkerShape::kCircle},
               {"deta", "DetA", {"#009E73", 2.0, "none", 1.0, "6 3"}, MarkerShape::kSquare},
               {"assa", "AssA", {"#D55E00", 2.0, "none", 1.0, "2 2"}, MarkerShape::kTriangle}};
  for (const auto& l : lines) plot.AddLegend(l.label, l.style);
  plot.SetLimits(0, 1, -4, 104, false);
  const json& alpha = a.contains("alpha") ? a["alpha"] : json::array();
  for (const auto& l : lines) {
    std::vector<SvgPlot::Point> points;
    if (a.contains(l.key)) {
      for (size_t i = 0; i < alpha.size() && i < a[l.key].size(); ++i)
        points.emplace_back(alpha[i].get<double>(), 100.0 * a[l.key][i].get<double>());
    }
    plot.Polyline(points, l.style, l.key);
    for (const auto& p : points) {
      plot.Marker(
          p, 2.5, Dot(l.style), std::string(l.key) + "-point",
          std::string("alpha ") + Fixed(p.first, 2) + ": " + l.label + " " + Fixed(p.second, 2),
          l.shape);
    }
  }
  return plot.Render();
}

std::string MetricsSvg(const std::string& id, const std::string& title,
                       const std::vector<std::pair<const char*, const char*>>& metrics,
                       const std::vector<RunMetrics>& runs) {
  SvgPlot plot(id, 980, 400);
  plot.SetTitle(title);
  plot.SetAxisLabels("metric (error bars: the middle half of the sequences' values)", "[%]");
  for (size_t r = 0; r < runs.size(); ++r) {
    plot.AddLegend(runs[r].name, kRunStyles[r % std::size(kRunStyles)], true,
                   kRunShapes[r % std::size(kRunShapes)]);
  }
  std::vector<std::pair<double, std::string>> categories;
  for (size_t m = 0; m < metrics.size(); ++m) categories.emplace_back(m, metrics[m].second);
  plot.SetXCategories(categories);
  double lo = 0;  // every value drawn, per sequence too
  for (const RunMetrics& r : runs)
    for (const auto& [key, head] : metrics) {
      if (r.overall != nullptr && r.overall->contains(key) && (*r.overall)[key].is_number())
        lo = std::min(lo, (*r.overall)[key].get<double>());
      for (const json* s : r.per_sequence)
        if (s != nullptr && s->contains(key) && (*s)[key].is_number())
          lo = std::min(lo, (*s)[key].get<double>());
    }
  plot.SetLimits(-0.6, static_cast<double>(metrics.size()) - 0.4,
                 std::min(std::floor(lo / 10) * 10, lo - 4), 104, false);
  const double width = 0.7;  // of a metric's group of runs, in category units
  for (size_t m = 0; m < metrics.size(); ++m) {
    const char* key = metrics[m].first;
    for (size_t r = 0; r < runs.size(); ++r) {
      const double x = static_cast<double>(m) - 0.5 * width +
                       width * (static_cast<double>(r) + 0.5) / static_cast<double>(runs.size());
      const SvgStyle& style = kRunStyles[r % std::size(kRunStyles)];
      std::vector<double> values;
      for (const json* s : runs[r].per_sequence)
        if (s != nullptr && s->contains(key) && (*s)[key].is_number())
          values.push_back((*s)[key].get<double>());
      std::string spread;
      if (!values.empty()) {
        const auto [q1, q3] = Quartiles(values);
        plot.ErrorBar(x, q1, q3, 8, SvgStyle{style.stroke, 1.4, "none", 1.0, ""}, "spread",
                      runs[r].name + " " + metrics[m].second + ": the sequences' middle half " +
                          Fixed(q1, 2) + " to " + Fixed(q3, 2));
        spread = ", sequences' middle half " + Fixed(q1, 2) + " to " + Fixed(q3, 2);
      }
      const json* o = runs[r].overall;
      if (o != nullptr && o->contains(key) && (*o)[key].is_number()) {
        const double v = (*o)[key].get<double>();
        plot.Marker({x, v}, 4.5, Dot(style), "run-metric",
                    runs[r].name + " " + metrics[m].second + " " + Fixed(v, 2) + spread,
                    kRunShapes[r % std::size(kRunShapes)]);
      }
    }
  }
  return plot.Render();
}

}  // namespace cdkf::client
