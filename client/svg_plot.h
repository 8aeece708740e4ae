// SvgPlot: a small self-contained SVG plotting helper for cdkf report (no JS, no external CSS,
// no fonts or images to fetch): a frame with axes, ticks and labels, polylines, polygons
// (rotated rectangles), markers, text and a legend.
//
// Data coordinates map to the plot area with y up. With equal_aspect the limits are widened
// (around their centre) so that one metre on x is as long as one metre on y. Numbers are written
// with fixed precision, so the same plot gives the same bytes (deterministic reports).
// A plain value; thread-compatible.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace cdkf::client {

// Escapes & < > " ' for XML text and attribute values and drops the characters XML 1.0 does not
// allow (control characters other than tab, newline and carriage return).
std::string XmlEscape(std::string_view text);

// "Nice" tick positions (steps of 1, 2 or 5 times a power of ten) covering [lo, hi], at most
// about `max_ticks` of them.
std::vector<double> NiceTicks(double lo, double hi, int max_ticks);

struct SvgStyle {
  std::string stroke = "#000000";
  double stroke_width = 1.5;  // [px]
  std::string fill = "none";
  double fill_opacity = 1.0;
  std::string dash;  // stroke-dasharray, "" = solid
};

class SvgPlot {
 public:
  using Point = std::pair<double, double>;  // data (x, y)

  // `id` becomes the id attribute of the <svg> element (and names its file in a report).
  SvgPlot(std::string id, int width_px, int height_px);

  void SetTitle(std::string title) { title_ = std::move(title); }
  void SetAxisLabels(std::string x_label, std::string y_label);
  // REQUIRES: x_min < x_max, y_min < y_max (degenerate ranges are widened by 1).
  void SetLimits(double x_min, double x_max, double y_min, double y_max, bool equal_aspect);

  // Each element gets the CSS class `cls` (for tests and for readers of the SVG); `tooltip`
  // becomes a <title> child, shown on hover.
  void Polyline(const std::vector<Point>& points, const SvgStyle& style, const std::string& cls,
                const std::string& tooltip = "");
  void Polygon(const std::vector<Point>& points, const SvgStyle& style, const std::string& cls,
               const std::string& tooltip = "");
  void Marker(Point p, double radius_px, const SvgStyle& style, const std::string& cls,
              const std::string& tooltip = "");
  void Text(Point p, const std::string& text, const std::string& color, int size_px,
            const std::string& cls);
  // A legend entry: a short sample line (or filled swatch when style.fill is set) and a label.
  void AddLegend(const std::string& label, const SvgStyle& style);

  // The complete <svg> element (with xmlns, usable inline in HTML and as a .svg file).
  std::string Render() const;

 private:
  double Px(double x) const;
  double Py(double y) const;
  std::string PointList(const std::vector<Point>& points) const;

  std::string id_;
  int width_, height_;
  int left_ = 64, right_ = 16, top_ = 34, bottom_ = 46;  // [px] margins around the plot area
  std::string title_, x_label_, y_label_;
  double x_min_ = 0, x_max_ = 1, y_min_ = 0, y_max_ = 1;
  std::string body_;  // the data elements, in the order they were added
  std::vector<std::pair<std::string, SvgStyle>> legend_;
};

}  // namespace cdkf::client
