// SvgPlot: a small self-contained SVG plotting helper for cdkf report (no JS, no external CSS,
// no fonts or images to fetch): a frame with axes, ticks and titles, polylines, polygons
// (rotated rectangles), markers of four shapes, error bars, text and a legend. The legend sits
// in a column right of the plot area, never on the data.
//
// Data coordinates map to the plot area with y up. With equal_aspect the limits are widened
// (around their centre) so that one metre on x is as long as one metre on y. Numbers are written
// with fixed precision, so the same plot gives the same bytes (deterministic reports).
// Add the legend before SetLimits: its column narrows the plot area.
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

// Shapes of markers, so that series differ by more than their colour.
enum class MarkerShape { kCircle, kSquare, kTriangle, kDiamond };

// A rectangle in pixels (SVG user units), x right, y down.
struct PixelRect {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool Overlaps(const PixelRect& o, double pad = 0) const {
    return x0 < o.x1 + pad && o.x0 < x1 + pad && y0 < o.y1 + pad && o.y0 < y1 + pad;
  }
  bool Inside(const PixelRect& o) const {
    return x0 >= o.x0 && y0 >= o.y0 && x1 <= o.x1 && y1 <= o.y1;
  }
};

// The box a text of `chars` characters takes at `size_px` with its baseline start at (x, y):
// an upper bound for DejaVu Sans (digits and letters at most 0.64 em wide, ascent 0.93 em,
// descent 0.24 em), the font the plots name.
PixelRect TextBox(double x, double y, size_t chars, double size_px);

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
              const std::string& tooltip = "", MarkerShape shape = MarkerShape::kCircle);
  // A vertical error bar at x from y_lo to y_hi, with caps `cap_px` wide.
  void ErrorBar(double x, double y_lo, double y_hi, double cap_px, const SvgStyle& style,
                const std::string& cls, const std::string& tooltip = "");
  void Text(Point p, const std::string& text, const std::string& color, int size_px,
            const std::string& cls);
  // Text and lines placed in pixels (PixelOf), e.g. labels laid out not to overlap.
  void TextAtPixel(Point px, const std::string& text, const std::string& color, int size_px,
                   const std::string& cls, const std::string& tooltip = "");
  void LineAtPixel(Point from_px, Point to_px, const SvgStyle& style, const std::string& cls);
  void PolygonAtPixel(const std::vector<Point>& px, const SvgStyle& style, const std::string& cls,
                      const std::string& tooltip = "");
  void MarkerAtPixel(Point px, double radius_px, const SvgStyle& style, const std::string& cls,
                     MarkerShape shape = MarkerShape::kCircle, const std::string& tooltip = "");
  // A legend entry: a short sample line (or filled swatch when style.fill is set), with a
  // filled marker of `shape` over it when `marker`, and a label.
  void AddLegend(const std::string& label, const SvgStyle& style, bool marker = false,
                 MarkerShape shape = MarkerShape::kCircle);
  // Category labels on the x axis in place of numeric ticks (at data x).
  void SetXCategories(std::vector<std::pair<double, std::string>> categories);

  // Where a data point lands, and the plot area, in pixels (after SetLimits).
  Point PixelOf(Point p) const { return {Px(p.first), Py(p.second)}; }
  PixelRect PlotArea() const;

  // The complete <svg> element (with xmlns, usable inline in HTML and as a .svg file).
  std::string Render() const;

 private:
  double Px(double x) const;
  double Py(double y) const;
  std::string PointList(const std::vector<Point>& points) const;
  std::string MarkerElement(double cx, double cy, double r, MarkerShape shape,
                            const SvgStyle& style, const std::string& cls,
                            const std::string& tooltip) const;
  struct LegendEntry {
    std::string label;
    SvgStyle style;
    bool marker = false;
    MarkerShape shape = MarkerShape::kCircle;
  };

  std::string id_;
  int width_, height_;
  int left_ = 64, right_ = 16, top_ = 34, bottom_ = 46;  // [px] margins around the plot area
  std::string title_, x_label_, y_label_;
  double x_min_ = 0, x_max_ = 1, y_min_ = 0, y_max_ = 1;
  std::string body_;  // the data elements, in the order they were added
  std::vector<LegendEntry> legend_;
  std::vector<std::pair<double, std::string>> x_categories_;
};

}  // namespace cdkf::client
