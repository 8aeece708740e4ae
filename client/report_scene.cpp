#include "report_scene.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

namespace cdkf::client {

namespace {

using nlohmann::json;
using Point = SvgPlot::Point;

constexpr int kLabelSize = 11;  // [px] font size of the ids
constexpr int kPlotWidth = 1180;

struct LookStyle {
  const char* css;     // CSS class of the drawn element, for tests and the player
  const char* legend;  // the legend's words
  SvgStyle style;
  bool heading;  // a segment from the centre to the front edge
  bool marker;   // a marker at the centre
  MarkerShape shape;
};

// Okabe and Ito's colour-blind-safe palette, told apart by dash and marker as well.
const LookStyle kLooks[] = {
    {"gt gt-tracked",
     "ground truth, tracked",
     {"#000000", 1.4, "none", 1.0, ""},
     false,
     false,
     MarkerShape::kCircle},
    {"gt gt-missed",
     "ground truth, missed (FN)",
     {"#E69F00", 2.6, "none", 1.0, "2 2"},
     false,
     true,
     MarkerShape::kSquare},
    {"gt gt-ignored",
     "ground truth, ignored",
     {"#999999", 1.0, "none", 1.0, "1 2"},
     false,
     false,
     MarkerShape::kCircle},
    {"gt", "ground truth", {"#000000", 1.4, "none", 1.0, ""}, false, false, MarkerShape::kCircle},
    {"track track-tp",
     "track, true positive",
     {"#0072B2", 2.2, "none", 1.0, ""},
     true,
     false,
     MarkerShape::kCircle},
    {"track track-ids",
     "track, ID switch",
     {"#CC79A7", 3.2, "none", 1.0, ""},
     true,
     true,
     MarkerShape::kDiamond},
    {"track track-fp",
     "track, false positive",
     {"#D55E00", 2.2, "none", 1.0, "6 3"},
     true,
     true,
     MarkerShape::kTriangle},
    {"track track-ignored",
     "track, ignored",
     {"#7F7F7F", 1.5, "none", 1.0, ""},
     true,
     false,
     MarkerShape::kCircle},
    {"track track-below",
     "track, under the best-MOTA threshold",
     {"#7F7F7F", 1.2, "none", 1.0, "3 3"},
     true,
     false,
     MarkerShape::kCircle},
    {"track", "track", {"#0072B2", 2.2, "none", 1.0, ""}, true, false, MarkerShape::kCircle},
    {"rep",
     "fused representative",
     {"#009E73", 1.0, "#009E73", 0.22, ""},
     false,
     false,
     MarkerShape::kCircle},
    {"det", "detection", {"#56B4E9", 1.0, "none", 1.0, "2 2"}, false, true, MarkerShape::kCircle},
};
static_assert(std::size(kLooks) == static_cast<size_t>(Look::kCount));

// Agents' detections: a colour and a centre marker each (then repeating).
constexpr const char* kAgentColors[] = {"#56B4E9", "#882255", "#44AA99", "#999933", "#332288"};
constexpr MarkerShape kAgentShapes[] = {MarkerShape::kCircle, MarkerShape::kTriangle,
                                        MarkerShape::kSquare, MarkerShape::kDiamond,
                                        MarkerShape::kCircle};
constexpr const char* kEgoColor = "#000000";

const LookStyle& StyleOf(Look l) { return kLooks[static_cast<int>(l)]; }

SvgStyle DrawStyle(Look look, int agent) {
  SvgStyle s = StyleOf(look).style;
  if (look == Look::kDetection && agent >= 0)
    s.stroke = kAgentColors[agent % std::size(kAgentColors)];
  return s;
}

MarkerShape ShapeOf(Look look, int agent) {
  if (look == Look::kDetection && agent >= 0) return kAgentShapes[agent % std::size(kAgentShapes)];
  return StyleOf(look).shape;
}

// Drawing layers: representatives under everything, then ground truth, tracks, and the agents'
// thin detections on top so that none hides under a track.
int LayerOf(Look l) {
  if (l == Look::kRepresentative) return 0;
  if (l <= Look::kGtUnmarked) return 1;
  if (l <= Look::kTrackUnmarked) return 2;
  return 3;
}

bool IsTrack(Look l) { return l >= Look::kTrackTp && l <= Look::kTrackUnmarked; }

std::string Fixed(double v, int decimals) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string Tooltip(const SceneBox& b, const FrameScene& scene) {
  const std::string id = std::to_string(b.id), m = std::to_string(b.matched);
  const std::string track = "track " + id + ", score " + Fixed(b.score, 3);
  switch (b.look) {
    case Look::kGtTracked:
      return "ground truth " + id + ", tracked by track " + m;
    case Look::kGtMissed:
      return "ground truth " + id + ", missed: no track matched it";
    case Look::kGtIgnored:
      return "ground truth " + id + ", ignored by the evaluator";
    case Look::kGtUnmarked:
      return "ground truth " + id;
    case Look::kTrackTp:
      return track + ": true positive of ground truth " + m;
    case Look::kTrackIdSwitch:
      return track + ": ID switch, ground truth " + m + " was another track's";
    case Look::kTrackFp:
      return track + ": false positive, it matched no ground truth";
    case Look::kTrackIgnored:
      return track + ": ignored by the evaluator";
    case Look::kTrackBelow:
      return track + ": under the best-MOTA threshold, not evaluated";
    case Look::kTrackUnmarked:
      return track;
    case Look::kRepresentative:
      return "representative, score " + Fixed(b.score, 3) + " at x " + Fixed(b.box.x, 2) +
             " m, z " + Fixed(b.box.z, 2) + " m";
    case Look::kDetection: {
      const std::string agent = b.agent >= 0 && b.agent < static_cast<int>(scene.agents.size())
                                    ? scene.agents[b.agent]
                                    : std::to_string(b.agent);
      return "agent " + agent + " detection, score " + Fixed(b.score, 3);
    }
    case Look::kCount:
      break;
  }
  return "";
}

std::vector<Point> Footprint(const Box3D& b) {
  std::vector<Point> pts;
  for (const Eigen::Vector2d& c : FootprintCcw(b)) pts.emplace_back(c.x(), c.y());
  return pts;
}

PixelRect BoundsOf(const std::vector<Point>& px) {
  PixelRect r{px[0].first, px[0].second, px[0].first, px[0].second};
  for (const Point& p : px) {
    r.x0 = std::min(r.x0, p.first), r.x1 = std::max(r.x1, p.first);
    r.y0 = std::min(r.y0, p.second), r.y1 = std::max(r.y1, p.second);
  }
  return r;
}

// The place of one label: the first free one around its box, nearest first.
bool PlaceLabel(const std::string& text, const PixelRect& of, const PixelRect& area,
                const std::vector<PixelRect>& taken, const std::vector<PixelRect>& obstacles,
                size_t own, bool avoid_boxes, DrawnLabel* out) {
  const PixelRect size = TextBox(0, 0, text.size(), kLabelSize);
  const double w = size.x1 - size.x0, h = size.y1 - size.y0, ascent = -size.y0;
  const double cx = 0.5 * (of.x0 + of.x1), cy = 0.5 * (of.y0 + of.y1);
  for (double d : {2.0, 6.0, 12.0, 20.0, 32.0, 48.0, 70.0}) {
    // Top-left corners: right, above, left, below, then the four diagonals.
    const std::array<Point, 8> corners = {{{of.x1 + d, cy - 0.5 * h},
                                           {cx - 0.5 * w, of.y0 - d - h},
                                           {of.x0 - d - w, cy - 0.5 * h},
                                           {cx - 0.5 * w, of.y1 + d},
                                           {of.x1 + d, of.y0 - d - h},
                                           {of.x0 - d - w, of.y0 - d - h},
                                           {of.x0 - d - w, of.y1 + d},
                                           {of.x1 + d, of.y1 + d}}};
    for (const Point& c : corners) {
      const PixelRect r{c.first, c.second, c.first + w, c.second + h};
      if (!r.Inside(area)) continue;
      bool free = true;
      for (const PixelRect& t : taken) free = free && !r.Overlaps(t, 1.0);
      for (size_t k = 0; free && avoid_boxes && k < obstacles.size(); ++k)
        free = k == own || !r.Overlaps(obstacles[k]);
      if (!free) continue;
      out->at = {r.x0, r.y0 + ascent};
      out->box = r;
      out->leader = d >= 12.0;
      if (out->leader) {
        out->leader_from = {std::clamp(cx, r.x0, r.x1), std::clamp(cy, r.y0, r.y1)};
        out->leader_to = {cx, cy};
      }
      return true;
    }
  }
  return false;
}

}  // namespace

SceneCounts CountScene(const FrameScene& scene) {
  SceneCounts c;
  c.detections.assign(scene.agents.size(), 0);
  for (const SceneBox& b : scene.boxes) {
    switch (b.look) {
      case Look::kGtMissed:
        ++c.missed;
        [[fallthrough]];
      case Look::kGtTracked:
      case Look::kGtIgnored:
      case Look::kGtUnmarked:
        ++c.ground_truth;
        break;
      case Look::kTrackIdSwitch:
        ++c.id_switches;
        [[fallthrough]];
      case Look::kTrackTp:
        ++c.true_positives;
        ++c.tracks;
        break;
      case Look::kTrackFp:
        ++c.false_positives;
        [[fallthrough]];
      case Look::kTrackIgnored:
      case Look::kTrackBelow:
      case Look::kTrackUnmarked:
        ++c.tracks;
        break;
      case Look::kRepresentative:
        ++c.representatives;
        break;
      case Look::kDetection:
        if (b.agent >= 0 && b.agent < static_cast<int>(c.detections.size()))
          ++c.detections[b.agent];
        break;
      case Look::kCount:
        break;
    }
  }
  return c;
}

std::string DescribeCounts(const SceneCounts& c, const FrameScene& scene) {
  std::string s;
  if (scene.has_ground_truth) {
    s += std::to_string(c.ground_truth) + " ground-truth boxes (" + std::to_string(c.missed) +
         " missed), ";
  }
  s += std::to_string(c.tracks) + " tracks";
  if (scene.has_ground_truth) {
    s += " (" + std::to_string(c.true_positives) + " true positives, " +
         std::to_string(c.false_positives) + " false positives, " + std::to_string(c.id_switches) +
         " ID switches)";
  }
  int detections = 0;
  for (int d : c.detections) detections += d;
  s += ", " + std::to_string(detections) + " detections of " + std::to_string(scene.agents.size()) +
       " agents";
  if (!scene.agents.empty()) {
    s += " (";
    for (size_t a = 0; a < scene.agents.size(); ++a)
      s += (a ? ", " : "") + scene.agents[a] + " " + std::to_string(c.detections[a]);
    s += ")";
  }
  if (scene.has_representatives) s += ", " + std::to_string(c.representatives) + " representatives";
  return s;
}

ViewBox ExtentOf(const std::vector<const FrameScene*>& scenes) {
  double x0 = 0, x1 = 0, z0 = 0, z1 = 0;
  for (const FrameScene* s : scenes)
    for (const SceneBox& b : s->boxes)
      for (const auto& [x, z] : Footprint(b.box)) {
        x0 = std::min(x0, x), x1 = std::max(x1, x), z0 = std::min(z0, z), z1 = std::max(z1, z);
      }
  return {x0 - 4, x1 + 4, z0 - 4, z1 + 4};
}

SvgPlot ScenePlot(const std::string& id, const std::string& title, const ViewBox& view,
                  const FrameScene& legend_of) {
  std::vector<bool> present(static_cast<size_t>(Look::kCount), false);
  for (const SceneBox& b : legend_of.boxes) present[static_cast<size_t>(b.look)] = true;
  // The legend first: its column sets the plot area's width, which sets the height.
  const double legend_px = 52 + 7.7 * 40;
  const double aw = kPlotWidth - 64 - legend_px;
  const double ah =
      std::clamp(aw * (view.z1 - view.z0) / std::max(1.0, view.x1 - view.x0), 260.0, 900.0);
  SvgPlot plot(id, kPlotWidth, static_cast<int>(std::lround(ah)) + 34 + 46);
  plot.SetTitle(title);
  plot.SetAxisLabels("x [m] (forward, ego frame)", "z [m] (left, ego frame)");
  for (int l = 0; l < static_cast<int>(Look::kCount); ++l) {
    const Look look = static_cast<Look>(l);
    if (!present[l] || look == Look::kDetection) continue;
    const LookStyle& s = StyleOf(look);
    plot.AddLegend(s.legend, s.style, s.marker, s.shape);
  }
  for (size_t a = 0; a < legend_of.agents.size(); ++a) {
    plot.AddLegend("agent " + legend_of.agents[a] + " detection", DrawStyle(Look::kDetection, a),
                   true, ShapeOf(Look::kDetection, static_cast<int>(a)));
  }
  plot.AddLegend("ego vehicle (origin)", SvgStyle{kEgoColor, 0, "none", 1.0, ""}, true,
                 MarkerShape::kTriangle);
  plot.SetLimits(view.x0, view.x1, view.z0, view.z1, true);
  return plot;
}

Layout LayOut(const FrameScene& scene, const SvgPlot& plot) {
  Layout out;
  std::vector<size_t> order(scene.boxes.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return LayerOf(scene.boxes[a].look) < LayerOf(scene.boxes[b].look);
  });
  for (size_t i : order) {
    const SceneBox& b = scene.boxes[i];
    Drawn d;
    d.look = b.look;
    d.agent = b.agent;
    for (const Point& p : Footprint(b.box)) d.corners.push_back(plot.PixelOf(p));
    d.centre = plot.PixelOf({b.box.x, b.box.z});
    d.front = plot.PixelOf({b.box.x + 0.5 * b.box.l * std::cos(b.box.yaw),
                            b.box.z - 0.5 * b.box.l * std::sin(b.box.yaw)});
    d.tooltip = Tooltip(b, scene);
    out.shapes.push_back(std::move(d));
  }
  // The ids of the tracks, top to bottom.
  PixelRect area = plot.PlotArea();
  area.x0 += 2, area.y0 += 2, area.x1 -= 2, area.y1 -= 2;
  std::vector<size_t> tracks;
  std::vector<PixelRect> bounds;
  for (size_t k = 0; k < out.shapes.size(); ++k) {
    if (!IsTrack(out.shapes[k].look)) continue;
    tracks.push_back(k);
    bounds.push_back(BoundsOf(out.shapes[k].corners));
  }
  std::vector<size_t> by_y(tracks.size());
  for (size_t i = 0; i < by_y.size(); ++i) by_y[i] = i;
  std::stable_sort(by_y.begin(), by_y.end(), [&](size_t a, size_t b) {
    return bounds[a].y0 < bounds[b].y0 ||
           (bounds[a].y0 == bounds[b].y0 && bounds[a].x0 < bounds[b].x0);
  });
  std::vector<PixelRect> taken;
  for (size_t i : by_y) {
    const size_t k = tracks[i];
    const SceneBox* box = &scene.boxes[order[k]];  // shapes are the boxes in drawing order
    DrawnLabel label;
    label.text = std::to_string(box->id);
    label.look = box->look;
    if (!PlaceLabel(label.text, bounds[i], area, taken, bounds, i, true, &label) &&
        !PlaceLabel(label.text, bounds[i], area, taken, bounds, i, false, &label)) {
      ++out.labels_left_out;
      continue;
    }
    taken.push_back(label.box);
    out.labels.push_back(std::move(label));
  }
  return out;
}

std::string SceneSvg(SvgPlot plot, const Layout& layout) {
  for (const Drawn& d : layout.shapes) {
    const SvgStyle s = DrawStyle(d.look, d.agent);
    const LookStyle& ls = StyleOf(d.look);
    const std::string cls = d.look == Look::kDetection
                                ? std::string(ls.css) + " det-" + std::to_string(d.agent)
                                : std::string(ls.css);
    plot.PolygonAtPixel(d.corners, s, cls, d.tooltip);
    if (ls.heading) plot.LineAtPixel(d.centre, d.front, s, "heading");
    if (ls.marker) {
      SvgStyle m{s.stroke, 1, s.stroke, 1.0, ""};
      plot.MarkerAtPixel(d.centre, d.look == Look::kDetection ? 2.5 : 4, m, "centre",
                         ShapeOf(d.look, d.agent));
    }
  }
  for (const DrawnLabel& l : layout.labels) {
    const std::string color = StyleOf(l.look).style.stroke;
    if (l.leader)
      plot.LineAtPixel(l.leader_from, l.leader_to, SvgStyle{color, 0.8, "none", 1.0, ""}, "leader");
    plot.TextAtPixel(l.at, l.text, color, kLabelSize, "track-id");
  }
  plot.MarkerAtPixel(plot.PixelOf({0, 0}), 5, SvgStyle{kEgoColor, 1, kEgoColor, 1.0, ""}, "ego",
                     MarkerShape::kTriangle);
  return plot.Render();
}

json LayoutJson(const Layout& layout) {
  auto r1 = [](double v) { return std::round(v * 10) / 10; };
  json shapes = json::array(), labels = json::array();
  for (const Drawn& d : layout.shapes) {
    std::string pts;
    for (const Point& p : d.corners) {
      if (!pts.empty()) pts += ' ';
      pts += Fixed(p.first, 1) + "," + Fixed(p.second, 1);
    }
    shapes.push_back({static_cast<int>(d.look), d.agent, pts, r1(d.centre.first),
                      r1(d.centre.second), r1(d.front.first), r1(d.front.second), d.tooltip});
  }
  for (const DrawnLabel& l : layout.labels) {
    labels.push_back({l.text, static_cast<int>(l.look), r1(l.at.first), r1(l.at.second),
                      l.leader ? 1 : 0, r1(l.leader_from.first), r1(l.leader_from.second),
                      r1(l.leader_to.first), r1(l.leader_to.second)});
  }
  return {{"s", shapes}, {"l", labels}, {"o", layout.labels_left_out}};
}

json StylesJson() {
  json looks = json::array();
  for (const LookStyle& l : kLooks) {
    looks.push_back({{"css", l.css},
                     {"stroke", l.style.stroke},
                     {"width", l.style.stroke_width},
                     {"fill", l.style.fill},
                     {"opacity", l.style.fill_opacity},
                     {"dash", l.style.dash},
                     {"heading", l.heading},
                     {"marker", l.marker ? static_cast<int>(l.shape) : -1}});
  }
  json agents = json::array();
  for (size_t a = 0; a < std::size(kAgentColors); ++a)
    agents.push_back({{"stroke", kAgentColors[a]}, {"marker", static_cast<int>(kAgentShapes[a])}});
  return {{"looks", looks}, {"agents", agents}, {"label_size", kLabelSize}};
}

}  // namespace cdkf::client
