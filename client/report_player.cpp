#include "report_player.h"

#include "report_scene.h"
#include "svg_plot.h"

namespace cdkf::client {

namespace {

using nlohmann::json;

constexpr const char* kPlayerCss =
    R"(body{font-family:"DejaVu Sans",Arial,sans-serif;margin:16px;color:#222}
h1{font-size:18px;margin:0 0 8px}
#controls{display:flex;gap:8px;align-items:center;margin:6px 0;font-size:13px}
#slider{width:520px}
#counts{font-size:13px;margin:4px 0 8px;min-height:1.4em}
svg.cdkf-plot{border:1px solid #ddd;max-width:100%;height:auto}
.note{font-size:12px;color:#555}
)";

// Draws frame i of the embedded data into the plot's data group. Exposes window.cdkfPlayer
// {count, show(i), index()} and sets data-frame / data-index on <body> after each frame.
constexpr const char* kPlayerJs = R"(<script>
(function () {
  'use strict';
  var data = JSON.parse(document.getElementById('player-data').textContent);
  var looks = data.styles.looks, agents = data.styles.agents, frames = data.frames;
  var NS = 'http://www.w3.org/2000/svg';
  var svg = document.querySelector('svg.cdkf-plot');
  var layer = svg.querySelector('g.data');
  var slider = document.getElementById('slider'), label = document.getElementById('frame-label');
  var counts = document.getElementById('counts'), play = document.getElementById('play');
  var current = 0, timer = null, hashTimer = null;
  function el(name, attrs, parent) {
    var e = document.createElementNS(NS, name);
    for (var k in attrs) e.setAttribute(k, attrs[k]);
    parent.appendChild(e);
    return e;
  }
  function paint(e, s) {
    e.setAttribute('stroke', s.stroke);
    e.setAttribute('stroke-width', s.width);
    e.setAttribute('fill', s.fill);
    if (s.fill !== 'none' && s.opacity < 1) e.setAttribute('fill-opacity', s.opacity);
    if (s.dash) e.setAttribute('stroke-dasharray', s.dash);
  }
  function marker(shape, x, y, r, color, cls) {
    var a = {'class': cls, stroke: color, 'stroke-width': 1, fill: color}, e;
    if (shape === 1) {
      a.x = x - r; a.y = y - r; a.width = 2 * r; a.height = 2 * r; e = el('rect', a, layer);
    } else if (shape === 2) {
      a.points = x + ',' + (y - 1.15 * r) + ' ' + (x + r) + ',' + (y + 0.75 * r) + ' ' +
                 (x - r) + ',' + (y + 0.75 * r);
      e = el('polygon', a, layer);
    } else if (shape === 3) {
      a.points = x + ',' + (y - 1.2 * r) + ' ' + (x + r) + ',' + y + ' ' + x + ',' +
                 (y + 1.2 * r) + ' ' + (x - r) + ',' + y;
      e = el('polygon', a, layer);
    } else {
      a.cx = x; a.cy = y; a.r = r; e = el('circle', a, layer);
    }
    return e;
  }
  function show(i) {
    i = Math.max(0, Math.min(frames.length - 1, i));
    current = i;
    var f = frames[i];
    while (layer.firstChild) layer.removeChild(layer.firstChild);
    f.layout.s.forEach(function (s) {
      var look = looks[s[0]], style = look;
      var cls = look.css;
      if (s[1] >= 0 && look.css === 'det') {
        var ag = agents[s[1] % agents.length];
        style = Object.assign({}, look, {stroke: ag.stroke});
        cls += ' det-' + s[1];
      }
      var p = el('polygon', {'class': cls, points: s[2]}, layer);
      paint(p, style);
      el('title', {}, p).textContent = s[7];
      if (look.heading) {
        var h = el('line', {'class': 'heading', x1: s[3], y1: s[4], x2: s[5], y2: s[6]}, layer);
        paint(h, style);
      }
      if (look.marker >= 0) {
        var shape = look.css === 'det' && s[1] >= 0 ? agents[s[1] % agents.length].marker : look.marker;
        marker(shape, s[3], s[4], look.css === 'det' ? 2.5 : 4, style.stroke, 'centre');
      }
    });
    f.layout.l.forEach(function (l) {
      var color = looks[l[1]].stroke;
      if (l[4]) {
        el('line', {'class': 'leader', x1: l[5], y1: l[6], x2: l[7], y2: l[8], stroke: color,
                    'stroke-width': 0.8}, layer);
      }
      el('text', {'class': 'track-id', x: l[2], y: l[3], fill: color,
                  'font-size': data.styles.label_size}, layer).textContent = l[0];
    });
    var ego = data.ego;
    marker(2, ego[0], ego[1], 5, '#000000', 'ego');
    slider.value = i;
    label.textContent = 'frame ' + f.frame + ' (' + (i + 1) + ' of ' + frames.length + ')';
    counts.textContent = f.counts + (f.layout.o ? ', ' + f.layout.o + ' ids without room' : '');
    document.body.setAttribute('data-frame', String(f.frame));
    document.body.setAttribute('data-index', String(i));
    // The address names the frame shown once stepping pauses (a replaceState per frame while a
    // key is held would flood the browser's navigation).
    clearTimeout(hashTimer);
    hashTimer = setTimeout(function () {
      if (history.replaceState) history.replaceState(null, '', '#f=' + f.frame);
    }, 300);
  }
  function toggle() {
    if (timer) {
      clearInterval(timer); timer = null; play.textContent = 'Play';
    } else {
      if (current === frames.length - 1) show(0);
      timer = setInterval(function () {
        if (current >= frames.length - 1) { toggle(); return; }
        show(current + 1);
      }, 100);
      play.textContent = 'Pause';
    }
  }
  slider.max = frames.length - 1;
  slider.addEventListener('input', function () { show(parseInt(slider.value, 10)); });
  document.getElementById('prev').addEventListener('click', function () { show(current - 1); });
  document.getElementById('next').addEventListener('click', function () { show(current + 1); });
  play.addEventListener('click', toggle);
  document.addEventListener('keydown', function (e) {
    if (e.key === 'ArrowRight') show(current + 1);
    else if (e.key === 'ArrowLeft') show(current - 1);
    else if (e.key === 'Home') show(0);
    else if (e.key === 'End') show(frames.length - 1);
    else if (e.key === ' ') toggle();
    else return;
    e.preventDefault();
  });
  var start = 0, m = /#f=(\d+)/.exec(location.hash);
  if (m) {
    for (var k = 0; k < frames.length; k++) if (frames[k].frame === parseInt(m[1], 10)) start = k;
  }
  window.cdkfPlayer = {count: frames.length, show: show, index: function () { return current; }};
  show(start);
})();
</script>
)";

// JSON inside a <script> element: "</" must not end it early.
std::string ScriptSafe(std::string s) {
  for (size_t at = s.find("</"); at != std::string::npos; at = s.find("</", at + 3))
    s.replace(at, 2, "<\\/");
  return s;
}

}  // namespace

std::string PlayerPage(const std::string& title, const std::string& plot_svg,
                       std::pair<double, double> ego_px, const std::vector<PlayerFrame>& frames,
                       const std::string& back) {
  json data = {
      {"styles", StylesJson()}, {"ego", {ego_px.first, ego_px.second}}, {"frames", json::array()}};
  for (const PlayerFrame& f : frames)
    data["frames"].push_back({{"frame", f.frame}, {"counts", f.counts}, {"layout", f.layout}});
  std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" +
      XmlEscape(title) + "</title>\n<style>\n" + kPlayerCss + "</style>\n</head>\n<body>\n<h1>" +
      XmlEscape(title) + "</h1>\n<p class=\"note\"><a href=\"" + XmlEscape(back) +
      "\">Back to the report</a>. Keys: Left and Right step a frame, Space plays or pauses (10 "
      "frames a second), Home and End go to the first and last frame.</p>\n"
      "<div id=\"controls\"><button id=\"prev\" type=\"button\">&#8592; Previous</button>"
      "<button id=\"play\" type=\"button\">Play</button>"
      "<button id=\"next\" type=\"button\">Next &#8594;</button>"
      "<input id=\"slider\" type=\"range\" min=\"0\" max=\"0\" step=\"1\" value=\"0\" "
      "aria-label=\"frame\"><span id=\"frame-label\"></span></div>\n"
      "<div id=\"counts\"></div>\n" +
      plot_svg + "<script type=\"application/json\" id=\"player-data\">" + ScriptSafe(data.dump()) +
      "</script>\n" + kPlayerJs + "</body>\n</html>\n";
  return html;
}

}  // namespace cdkf::client
