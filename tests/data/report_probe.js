// What tests/client/report_browser_test.cpp measures of a cdkf report page in Chromium, after
// the page's own scripts ran: appended to a copy of the page, it writes its findings as JSON
// into <pre id="cdkf-probe">, which the test reads from the dumped DOM.
//   plots            plots measured (every frame of a player counts its plot again)
//   labels           track-id labels measured
//   overlaps         pairs of labels whose boxes overlap (measured in the page)
//   outside          data elements that reach outside their plot's frame
//   legend_on_data   plots whose legend overlaps the plot area
//   clipped          texts that reach outside their <svg>
//   frames           a player: the frame shown after each key press, from Home to the end
(function () {
  'use strict';
  function box(e) {
    var b = e.getBoundingClientRect();
    return {x0: b.left, y0: b.top, x1: b.right, y1: b.bottom};
  }
  function overlap(a, b) {
    return a.x0 < b.x1 - 0.5 && b.x0 < a.x1 - 0.5 && a.y0 < b.y1 - 0.5 && b.y0 < a.y1 - 0.5;
  }
  function inside(a, b, tol) {
    return a.x0 >= b.x0 - tol && a.y0 >= b.y0 - tol && a.x1 <= b.x1 + tol && a.y1 <= b.y1 + tol;
  }
  var out = {plots: 0, labels: 0, overlaps: [], outside: [], legend_on_data: [], clipped: [],
             frames: []};
  function measure(where) {
    var plots = document.querySelectorAll('svg.cdkf-plot');
    for (var p = 0; p < plots.length; p++) {
      var svg = plots[p], frame = svg.querySelector('rect.frame');
      if (!frame) continue;
      out.plots++;
      var f = box(frame), whole = box(svg), id = svg.id + where;
      var labels = svg.querySelectorAll('text.track-id'), boxes = [];
      for (var i = 0; i < labels.length; i++) boxes.push(box(labels[i]));
      out.labels += labels.length;
      for (i = 0; i < boxes.length; i++) {
        for (var j = i + 1; j < boxes.length; j++) {
          if (overlap(boxes[i], boxes[j])) {
            out.overlaps.push(id + ': ' + labels[i].textContent + '/' + labels[j].textContent);
          }
        }
      }
      var data = svg.querySelectorAll('g.data > *');
      for (i = 0; i < data.length; i++) {
        if (!inside(box(data[i]), f, 1.0)) {
          out.outside.push(id + ': ' + data[i].tagName + '.' + data[i].getAttribute('class'));
        }
      }
      var legend = svg.querySelector('g.legend');
      if (legend && overlap(box(legend), f)) out.legend_on_data.push(id);
      var texts = svg.querySelectorAll('text');
      for (i = 0; i < texts.length; i++) {
        if (!inside(box(texts[i]), whole, 1.0)) out.clipped.push(id + ': ' + texts[i].textContent);
      }
    }
  }
  if (window.cdkfPlayer) {
    document.dispatchEvent(new KeyboardEvent('keydown', {key: 'Home'}));
    for (var k = 0; k < window.cdkfPlayer.count; k++) {
      var shown = document.body.getAttribute('data-frame');
      out.frames.push(parseInt(shown, 10));
      measure(' frame ' + shown);
      document.dispatchEvent(new KeyboardEvent('keydown', {key: 'ArrowRight'}));
    }
  } else {
    measure('');
  }
  var pre = document.createElement('pre');
  pre.id = 'cdkf-probe';
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
})();
