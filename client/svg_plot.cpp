#include "svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace cdkf::client {

namespace {

// Fixed two decimals, without "-0.00".
std::string Num(double v) {
  if (!std::isfinite(v)) v = 0;
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.2f", v);
  std::string s = buf;
  if (s == "-0.00") s = "0.00";
  return s;
}

std::string TickLabel(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  std::string s = buf;
  if (s.size() > 1 && s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

std::string StyleAttrs(const SvgStyle& s) {
  std::string a = " stroke=\"" + XmlEscape(s.stroke) + "\" stroke-width=\"" + Num(s.stroke_width) +
                  "\" fill=\"" + XmlEscape(s.fill) + "\"";
  if (s.fill != "none" && s.fill_opacity < 1.0)
    a += " fill-opacity=\"" + Num(s.fill_opacity) + "\"";
  if (!s.dash.empty()) a += " stroke-dasharray=\"" + XmlEscape(s.dash) + "\"";
  return a;
}

std::string TitleChild(const std::string& tooltip) {
  return tooltip.empty() ? "" : "<title>" + XmlEscape(tooltip) + "</title>";
}

}  // namespace

std::string XmlEscape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    const unsigned char u = static_cast<unsigned char>(c);
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        if (u < 0x20 && c != '\t' && c != '\n' && c != '\r') break;  // not allowed in XML 1.0
        out += c;
    }
  }
  return out;
}

std::vector<double> NiceTicks(double lo, double hi, int max_ticks) {
  std::vector<double> ticks;
  if (!(hi > lo) || max_ticks < 1 || !std::isfinite(lo) || !std::isfinite(hi)) return ticks;
  const double raw = (hi - lo) / max_ticks;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double norm = raw / mag;
  const double step = (norm <= 1 ? 1 : norm <= 2 ? 2 : norm <= 5 ? 5 : 10) * mag;
  for (double k = std::ceil(lo / step - 1e-9); k * step <= hi + step * 1e-9; k += 1) {
    ticks.push_back(k * step);
  }
  return ticks;
}

PixelRect TextBox(double x, double y, size_t chars, double size_px) {
  return {x, y - 0.93 * size_px, x + 0.64 * size_px * static_cast<double>(chars),
          y + 0.24 * size_px};
}

namespace {
constexpr double kLegendChar = 7.7;  // [px] upper bound of a 12 px character's advance
constexpr double kLegendRow = 16;    // [px]
}  // namespace

SvgPlot::SvgPlot(std::string id, int width_px, int height_px)
    : id_(std::move(id)), width_(width_px), height_(height_px) {}

void SvgPlot::SetAxisLabels(std::string x_label, std::string y_label) {
  x_label_ = std::move(x_label);
  y_label_ = std::move(y_label);
}

void SvgPlot::SetLimits(double x_min, double x_max, double y_min, double y_max, bool equal_aspect) {
  if (!(x_max > x_min)) x_min -= 0.5, x_max = x_min + 1;
  if (!(y_max > y_min)) y_min -= 0.5, y_max = y_min + 1;
  if (equal_aspect) {
    const double aw = width_ - left_ - right_, ah = height_ - top_ - bottom_;
    const double scale = std::min(aw / (x_max - x_min), ah / (y_max - y_min));  // [px/m]
    const double cx = 0.5 * (x_min + x_max), cy = 0.5 * (y_min + y_max);
    x_min = cx - 0.5 * aw / scale;
    x_max = cx + 0.5 * aw / scale;
    y_min = cy - 0.5 * ah / scale;
    y_max = cy + 0.5 * ah / scale;
  }
  x_min_ = x_min;
  x_max_ = x_max;
  y_min_ = y_min;
  y_max_ = y_max;
}

double SvgPlot::Px(double x) const {
  return left_ + (x - x_min_) / (x_max_ - x_min_) * (width_ - left_ - right_);
}

double SvgPlot::Py(double y) const {
  return top_ + (y_max_ - y) / (y_max_ - y_min_) * (height_ - top_ - bottom_);
}

std::string SvgPlot::PointList(const std::vector<Point>& points) const {
  std::string s;
  for (const Point& p : points) {
    if (!s.empty()) s += ' ';
    s += Num(Px(p.first)) + "," + Num(Py(p.second));
  }
  return s;
}

void SvgPlot::Polyline(const std::vector<Point>& points, const SvgStyle& style,
                       const std::string& cls, const std::string& tooltip) {
  if (points.empty()) return;
  SvgStyle s = style;
  s.fill = "none";
  body_ += "<polyline class=\"" + XmlEscape(cls) + "\" points=\"" + PointList(points) + "\"" +
           StyleAttrs(s) + " stroke-linejoin=\"round\">" + TitleChild(tooltip) + "</polyline>\n";
}

void SvgPlot::Polygon(const std::vector<Point>& points, const SvgStyle& style,
                      const std::string& cls, const std::string& tooltip) {
  if (points.empty()) return;
  body_ += "<polygon class=\"" + XmlEscape(cls) + "\" points=\"" + PointList(points) + "\"" +
           StyleAttrs(style) + ">" + TitleChild(tooltip) + "</polygon>\n";
}

std::string SvgPlot::MarkerElement(double cx, double cy, double r, MarkerShape shape,
                                   const SvgStyle& style, const std::string& cls,
                                   const std::string& tooltip) const {
  const std::string attrs = " class=\"" + XmlEscape(cls) + "\"";
  const std::string tail = StyleAttrs(style) + ">" + TitleChild(tooltip);
  switch (shape) {
    case MarkerShape::kSquare:
      return "<rect" + attrs + " x=\"" + Num(cx - r) + "\" y=\"" + Num(cy - r) + "\" width=\"" +
             Num(2 * r) + "\" height=\"" + Num(2 * r) + "\"" + tail + "</rect>\n";
    case MarkerShape::kTriangle:
      return "<polygon" + attrs + " points=\"" + Num(cx) + "," + Num(cy - 1.15 * r) + " " +
             Num(cx + r) + "," + Num(cy + 0.75 * r) + " " + Num(cx - r) + "," + Num(cy + 0.75 * r) +
             "\"" + tail + "</polygon>\n";
    case MarkerShape::kDiamond:
      return "<polygon" + attrs + " points=\"" + Num(cx) + "," + Num(cy - 1.2 * r) + " " +
             Num(cx + r) + "," + Num(cy) + " " + Num(cx) + "," + Num(cy + 1.2 * r) + " " +
             Num(cx - r) + "," + Num(cy) + "\"" + tail + "</polygon>\n";
    case MarkerShape::kCircle:
      break;
  }
  return "<circle" + attrs + " cx=\"" + Num(cx) + "\" cy=\"" + Num(cy) + "\" r=\"" + Num(r) + "\"" +
         tail + "</circle>\n";
}

void SvgPlot::Marker(Point p, double radius_px, const SvgStyle& style, const std::string& cls,
                     const std::string& tooltip, MarkerShape shape) {
  body_ += MarkerElement(Px(p.first), Py(p.second), radius_px, shape, style, cls, tooltip);
}

void SvgPlot::ErrorBar(double x, double y_lo, double y_hi, double cap_px, const SvgStyle& style,
                       const std::string& cls, const std::string& tooltip) {
  const double px = Px(x), lo = Py(y_lo), hi = Py(y_hi), c = 0.5 * cap_px;
  body_ += "<path class=\"" + XmlEscape(cls) + "\" d=\"M" + Num(px) + " " + Num(lo) + "V" +
           Num(hi) + "M" + Num(px - c) + " " + Num(lo) + "H" + Num(px + c) + "M" + Num(px - c) +
           " " + Num(hi) + "H" + Num(px + c) + "\"" + StyleAttrs(style) + ">" +
           TitleChild(tooltip) + "</path>\n";
}

void SvgPlot::TextAtPixel(Point px, const std::string& text, const std::string& color, int size_px,
                          const std::string& cls, const std::string& tooltip) {
  body_ += "<text class=\"" + XmlEscape(cls) + "\" x=\"" + Num(px.first) + "\" y=\"" +
           Num(px.second) + "\" fill=\"" + XmlEscape(color) + "\" font-size=\"" +
           std::to_string(size_px) + "\">" + TitleChild(tooltip) + XmlEscape(text) + "</text>\n";
}

void SvgPlot::LineAtPixel(Point from_px, Point to_px, const SvgStyle& style,
                          const std::string& cls) {
  body_ += "<line class=\"" + XmlEscape(cls) + "\" x1=\"" + Num(from_px.first) + "\" y1=\"" +
           Num(from_px.second) + "\" x2=\"" + Num(to_px.first) + "\" y2=\"" + Num(to_px.second) +
           "\"" + StyleAttrs(style) + "/>\n";
}

void SvgPlot::PolygonAtPixel(const std::vector<Point>& px, const SvgStyle& style,
                             const std::string& cls, const std::string& tooltip) {
  if (px.empty()) return;
  std::string pts;
  for (const Point& p : px) {
    if (!pts.empty()) pts += ' ';
    pts += Num(p.first) + "," + Num(p.second);
  }
  body_ += "<polygon class=\"" + XmlEscape(cls) + "\" points=\"" + pts + "\"" + StyleAttrs(style) +
           ">" + TitleChild(tooltip) + "</polygon>\n";
}

void SvgPlot::MarkerAtPixel(Point px, double radius_px, const SvgStyle& style,
                            const std::string& cls, MarkerShape shape, const std::string& tooltip) {
  body_ += MarkerElement(px.first, px.second, radius_px, shape, style, cls, tooltip);
}

void SvgPlot::SetXCategories(std::vector<std::pair<double, std::string>> categories) {
  x_categories_ = std::move(categories);
}

PixelRect SvgPlot::PlotArea() const {
  return {static_cast<double>(left_), static_cast<double>(top_),
          static_cast<double>(width_ - right_), static_cast<double>(height_ - bottom_)};
}

void SvgPlot::Text(Point p, const std::string& text, const std::string& color, int size_px,
                   const std::string& cls) {
  body_ += "<text class=\"" + XmlEscape(cls) + "\" x=\"" + Num(Px(p.first)) + "\" y=\"" +
           Num(Py(p.second)) + "\" fill=\"" + XmlEscape(color) + "\" font-size=\"" +
           std::to_string(size_px) + "\">" + XmlEscape(text) + "</text>\n";
}

void SvgPlot::AddLegend(const std::string& label, const SvgStyle& style, bool marker,
                        MarkerShape shape) {
  legend_.push_back({label, style, marker, shape});
  size_t longest = 0;
  for (const LegendEntry& e : legend_) longest = std::max(longest, e.label.size());
  right_ = std::max(right_, static_cast<int>(std::ceil(52 + kLegendChar * longest)));
}

std::string SvgPlot::Render() const {
  const int aw = width_ - left_ - right_, ah = height_ - top_ - bottom_;
  const std::string w = std::to_string(width_), h = std::to_string(height_);
  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"" + XmlEscape(id_) +
                  "\" class=\"cdkf-plot\" width=\"" + w + "\" height=\"" + h + "\" viewBox=\"0 0 " +
                  w + " " + h +
                  "\" font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"12\">\n";
  if (!title_.empty()) s += "<title>" + XmlEscape(title_) + "</title>\n";
  s += "<rect class=\"background\" x=\"0\" y=\"0\" width=\"" + w + "\" height=\"" + h +
       "\" fill=\"#ffffff\"/>\n";
  if (!title_.empty()) {
    s += "<text class=\"plot-title\" x=\"" + Num(width_ / 2.0) +
         "\" y=\"20\" text-anchor=\"middle\" font-size=\"14\" font-weight=\"bold\">" +
         XmlEscape(title_) + "</text>\n";
  }
  // Grid and ticks.
  s += "<g class=\"grid\" stroke=\"#e0e0e0\" stroke-width=\"1\">\n";
  const std::vector<double> xt = NiceTicks(x_min_, x_max_, std::max(2, aw / 80));
  const std::vector<double> yt = NiceTicks(y_min_, y_max_, std::max(2, ah / 50));
  for (double x : x_categories_.empty() ? xt : std::vector<double>{}) {
    s += "<line x1=\"" + Num(Px(x)) + "\" y1=\"" + Num(top_) + "\" x2=\"" + Num(Px(x)) +
         "\" y2=\"" + Num(top_ + ah) + "\"/>\n";
  }
  for (double y : yt) {
    s += "<line x1=\"" + Num(left_) + "\" y1=\"" + Num(Py(y)) + "\" x2=\"" + Num(left_ + aw) +
         "\" y2=\"" + Num(Py(y)) + "\"/>\n";
  }
  s += "</g>\n<g class=\"axes\" fill=\"#333333\">\n";
  const double xstep = xt.size() > 1 ? xt[1] - xt[0] : 1, ystep = yt.size() > 1 ? yt[1] - yt[0] : 1;
  if (x_categories_.empty()) {
    for (double x : xt) {
      s += "<text class=\"tick\" x=\"" + Num(Px(x)) + "\" y=\"" + Num(top_ + ah + 16) +
           "\" text-anchor=\"middle\">" + TickLabel(x, xstep) + "</text>\n";
    }
  }
  for (const auto& [x, label] : x_categories_) {
    s += "<text class=\"tick\" x=\"" + Num(Px(x)) + "\" y=\"" + Num(top_ + ah + 16) +
         "\" text-anchor=\"middle\">" + XmlEscape(label) + "</text>\n";
  }
  for (double y : yt) {
    s += "<text class=\"tick\" x=\"" + Num(left_ - 6) + "\" y=\"" + Num(Py(y) + 4) +
         "\" text-anchor=\"end\">" + TickLabel(y, ystep) + "</text>\n";
  }
  if (!x_label_.empty()) {
    s += "<text class=\"axis-label\" x=\"" + Num(left_ + aw / 2.0) + "\" y=\"" + Num(height_ - 8) +
         "\" text-anchor=\"middle\">" + XmlEscape(x_label_) + "</text>\n";
  }
  if (!y_label_.empty()) {
    const std::string cx = "16", cy = Num(top_ + ah / 2.0);
    s += "<text class=\"axis-label\" x=\"" + cx + "\" y=\"" + cy +
         "\" text-anchor=\"middle\" transform=\"rotate(-90 " + cx + " " + cy + ")\">" +
         XmlEscape(y_label_) + "</text>\n";
  }
  s += "</g>\n";
  // The data, clipped to the plot area.
  const std::string clip = id_ + "-clip";
  s += "<defs><clipPath id=\"" + XmlEscape(clip) + "\"><rect x=\"" + Num(left_) + "\" y=\"" +
       Num(top_) + "\" width=\"" + Num(aw) + "\" height=\"" + Num(ah) + "\"/></clipPath></defs>\n";
  s += "<g class=\"data\" clip-path=\"url(#" + XmlEscape(clip) + ")\">\n" + body_ + "</g>\n";
  s += "<rect class=\"frame\" x=\"" + Num(left_) + "\" y=\"" + Num(top_) + "\" width=\"" + Num(aw) +
       "\" height=\"" + Num(ah) + "\" fill=\"none\" stroke=\"#333333\"/>\n";
  if (!legend_.empty()) {  // the column right of the plot area
    const double lx = left_ + aw + 12, ly = top_;
    const double lw = right_ - 16, lh = 8 + kLegendRow * static_cast<double>(legend_.size());
    s += "<g class=\"legend\">\n<rect x=\"" + Num(lx) + "\" y=\"" + Num(ly) + "\" width=\"" +
         Num(lw) + "\" height=\"" + Num(lh) + "\" fill=\"#ffffff\" stroke=\"#999999\"/>\n";
    for (size_t i = 0; i < legend_.size(); ++i) {
      const LegendEntry& e = legend_[i];
      const double y = ly + 12 + kLegendRow * static_cast<double>(i);
      if (e.style.fill != "none") {
        s += "<rect x=\"" + Num(lx + 6) + "\" y=\"" + Num(y - 5) + "\" width=\"20\" height=\"10\"" +
             StyleAttrs(e.style) + "/>\n";
      } else {
        s += "<line x1=\"" + Num(lx + 6) + "\" y1=\"" + Num(y) + "\" x2=\"" + Num(lx + 26) +
             "\" y2=\"" + Num(y) + "\"" + StyleAttrs(e.style) + "/>\n";
      }
      if (e.marker) {  // over the sample line, filled as the data's markers are
        s += MarkerElement(lx + 16, y, 4, e.shape,
                           SvgStyle{e.style.stroke, 1, e.style.stroke, 1.0, ""}, "legend-marker",
                           "");
      }
      s += "<text class=\"legend-label\" x=\"" + Num(lx + 32) + "\" y=\"" + Num(y + 4) + "\">" +
           XmlEscape(e.label) + "</text>\n";
    }
    s += "</g>\n";
  }
  s += "</svg>\n";
  return s;
}

}  // namespace cdkf::client
