/* The image viewer of a localillum report page (issue 12): plain JavaScript, no library, no
 * server. Each image's linear RGB values come from its img_<name>.values.js (float32, the values
 * of img_<name>.exr), registered through LocalillumViewer.register. The viewer shows
 *  - a comparison canvas: image A and image B split by a slider, or flickering between them;
 *  - one canvas per image, all with the same zoom and pan (nearest-neighbour pixels);
 *  - one exposure control for every image (linear x 2^exposure, Reinhard x/(1+x), sRGB curve:
 *    the tone mapping of the page's PNGs at their exposure);
 *  - the linear RGB value of each image under the cursor;
 *  - optionally (when the block has a select.mode): a difference mode: |A - B| or the relative
 *    error (A - B)^2 / (B^2 + 0.01) of the luminance in false colour (viridis-like, scaled by
 *    2^scale), or the signed A - B (blue below, red above); an error histogram (log10) with its
 *    50th, 90th and 99th percentiles; and the worst pixels (a click zooms to one).
 * State is mirrored in data-* attributes of the viewer element (data-zoom, data-shown, data-mode,
 * data-percentiles, data-worst, ...). The public object LocalillumViewer (register, viewers, start)
 * keeps its interface: blocks without the difference controls work as before.
 */
(function () {
  "use strict";

  var store = {};

  function decode(b64) {
    var bin = atob(b64);
    var view = new DataView(new ArrayBuffer(bin.length));
    for (var i = 0; i < bin.length; i++) { view.setUint8(i, bin.charCodeAt(i)); }
    var out = new Float32Array(bin.length / 4);
    for (var j = 0; j < out.length; j++) { out[j] = view.getFloat32(4 * j, true); }
    return out;
  }

  function srgb(y) {
    var e = y <= 0.0031308 ? 12.92 * y : 1.055 * Math.pow(y, 1 / 2.4) - 0.055;
    return Math.min(1, Math.max(0, e));
  }

  function display(x, gain) {
    var v = Math.max(0, x) * gain;
    return Math.round(255 * srgb(v / (1 + v)));
  }

  var VIRIDIS = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];

  function falseColour(t) {
    var x = Math.min(1, Math.max(0, t)) * (VIRIDIS.length - 1), i = Math.min(VIRIDIS.length - 2, Math.floor(x));
    var f = x - i, a = VIRIDIS[i], b = VIRIDIS[i + 1];
    return [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2])];
  }

  function diverging(t) {
    var v = Math.min(1, Math.max(-1, t));
    return v < 0 ? [255 * (1 + v), 255 * (1 + v), 255] : [255, 255 * (1 - v), 255 * (1 - v)];
  }

  function luminance(data, i) {
    return 0.2126 * data[3 * i] + 0.7152 * data[3 * i + 1] + 0.0722 * data[3 * i + 2];
  }

  function Viewer(root) {
    var self = this;
    this.root = root;
    this.names = JSON.parse(root.getAttribute("data-images"));
    this.labels = JSON.parse(root.getAttribute("data-labels"));
    this.images = this.names.map(function (n) { return store[n]; });
    var first = this.images[0];
    this.width = first.width;
    this.height = first.height;
    this.exposure = parseFloat(root.getAttribute("data-exposure")) || 0;
    this.zoom = 1;
    this.panX = 0;
    this.panY = 0;
    this.split = 0.5;
    this.flickering = null;
    this.phase = 0;
    this.a = 0;
    this.b = this.names.indexOf("gi") >= 0 ? this.names.indexOf("gi") : this.names.length - 1;
    this.offscreen = this.names.map(function () { return document.createElement("canvas"); });
    this.compare = root.querySelector("canvas.compare");
    this.tiles = Array.prototype.slice.call(root.querySelectorAll("canvas.tile"));
    this.q = function (selector) { return root.querySelector(selector); };
    var selA = this.q("select.va"), selB = this.q("select.vb");
    selA.value = this.names[this.a];
    selB.value = this.names[this.b];
    selA.addEventListener("change", function () { self.a = self.names.indexOf(selA.value); self.refresh(); });
    selB.addEventListener("change", function () { self.b = self.names.indexOf(selB.value); self.refresh(); });
    var split = this.q("input.split");
    split.addEventListener("input", function () {
      self.split = parseFloat(split.value) / 1000;
      self.draw();
    });
    var exposure = this.q("input.exposure");
    exposure.value = String(this.exposure);
    exposure.addEventListener("input", function () { self.setExposure(parseFloat(exposure.value)); });
    this.q("button.flicker").addEventListener("click", function () { self.toggleFlicker(); });
    this.q("button.zoom-in").addEventListener("click", function () { self.zoomAt(2, 0.5, 0.5); });
    this.q("button.zoom-out").addEventListener("click", function () { self.zoomAt(0.5, 0.5, 0.5); });
    this.q("button.zoom-reset").addEventListener("click", function () {
      self.zoom = 1; self.panX = 0; self.panY = 0; self.draw();
    });
    [this.compare].concat(this.tiles).forEach(function (canvas) { self.listen(canvas); });
    this.mode = "split";
    this.diffScale = 0;
    this.diffCanvas = document.createElement("canvas");
    var mode = this.q("select.mode"), scale = this.q("input.diff-scale");
    if (mode) {
      mode.addEventListener("change", function () { self.setMode(mode.value); });
    }
    if (scale) {
      scale.addEventListener("input", function () { self.diffScale = parseFloat(scale.value); self.updateDifference(); });
    }
    this.setExposure(this.exposure);
    if (mode) { this.updateDifference(); }
  }

  Viewer.prototype.refresh = function () {
    if (this.q("select.mode")) { this.updateDifference(); } else { this.draw(); }
  };

  Viewer.prototype.setMode = function (mode) {
    this.mode = mode;
    this.root.setAttribute("data-mode", mode);
    this.updateDifference();
  };

  /* The per-pixel error of A against B: "diff" |Y_A - Y_B|, "relative" (Y_A - Y_B)^2 / (Y_B^2 + 0.01),
   * "signed" Y_A - Y_B (Y: Rec. 709 luminance of the linear values). */
  Viewer.prototype.errors = function (kind) {
    var A = this.images[this.a], B = this.images[this.b], n = this.width * this.height;
    var out = new Float64Array(n);
    for (var i = 0; i < n; i++) {
      var ya = luminance(A.data, i), yb = luminance(B.data, i), d = ya - yb;
      out[i] = kind === "relative" ? d * d / (yb * yb + 0.01) : kind === "signed" ? d : Math.abs(d);
    }
    return out;
  };

  Viewer.prototype.updateDifference = function () {
    if (!this.q("select.mode")) { return; }
    var kind = this.mode === "split" ? "diff" : this.mode;
    var err = this.errors(kind), n = err.length, self = this;
    var sorted = Array.prototype.slice.call(err).map(Math.abs).sort(function (x, y) { return x - y; });
    var pct = function (p) { return sorted[Math.min(n - 1, Math.floor(p * (n - 1)))]; };
    var p = {p50: pct(0.5), p90: pct(0.9), p99: pct(0.99), max: sorted[n - 1]};
    var top = p.p99 > 0 ? p.p99 : (p.max > 0 ? p.max : 1);
    var gain = Math.pow(2, this.diffScale) / top;
    var off = this.diffCanvas;
    off.width = this.width;
    off.height = this.height;
    var ctx = off.getContext("2d"), pixels = ctx.createImageData(this.width, this.height);
    for (var i = 0; i < n; i++) {
      var c = kind === "signed" ? diverging(err[i] * gain) : falseColour(err[i] * gain);
      pixels.data[4 * i] = c[0]; pixels.data[4 * i + 1] = c[1]; pixels.data[4 * i + 2] = c[2];
      pixels.data[4 * i + 3] = 255;
    }
    ctx.putImageData(pixels, 0, 0);
    this.drawHistogram(sorted, p);
    var order = Array.prototype.map.call(err, function (v, i) { return i; });
    order.sort(function (x, y) { return Math.abs(err[y]) - Math.abs(err[x]); });
    var worst = order.slice(0, 5).map(function (i) {
      return {x: i % self.width, y: Math.floor(i / self.width), error: err[i]};
    });
    var table = this.q("table.worst");
    if (table) {
      while (table.rows.length > 1) { table.deleteRow(1); }
      worst.forEach(function (w) {
        var row = table.insertRow(-1);
        row.insertCell(-1).textContent = "(" + w.x + ", " + w.y + ")";
        row.insertCell(-1).textContent = w.error.toPrecision(4);
        row.addEventListener("click", function () { self.zoomTo(w.x, w.y); });
      });
    }
    var label = this.q(".percentiles");
    if (label) {
      label.textContent = kind + " error of A against B: 50th percentile " + p.p50.toPrecision(3) +
        ", 90th " + p.p90.toPrecision(3) + ", 99th " + p.p99.toPrecision(3) + ", max " + p.max.toPrecision(3) +
        " (colour scale: 0 to 99th percentile x 2^" + this.diffScale + ")";
    }
    this.root.setAttribute("data-percentiles", JSON.stringify(p));
    this.root.setAttribute("data-worst", JSON.stringify(worst));
    this.draw();
  };

  Viewer.prototype.drawHistogram = function (sorted, p) {
    var canvas = this.q("canvas.histogram");
    if (!canvas) { return; }
    var ctx = canvas.getContext("2d"), bins = new Array(canvas.width).fill(0);
    var positive = sorted.filter(function (v) { return v > 0; });
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    if (!positive.length) { return; }
    var lo = Math.log10(positive[0]), hi = Math.log10(positive[positive.length - 1]);
    if (hi <= lo) { hi = lo + 1; }
    var x = function (v) { return Math.min(canvas.width - 1, Math.floor((Math.log10(v) - lo) / (hi - lo) * (canvas.width - 1))); };
    positive.forEach(function (v) { bins[x(v)] += 1; });
    var peak = Math.max.apply(null, bins);
    ctx.fillStyle = "#447";
    bins.forEach(function (count, i) {
      var h = Math.round((canvas.height - 12) * count / peak);
      ctx.fillRect(i, canvas.height - 12 - h, 1, h);
    });
    ctx.fillStyle = "#b00020";
    ctx.font = "10px sans-serif";
    [["50", p.p50], ["90", p.p90], ["99", p.p99]].forEach(function (q) {
      if (q[1] > 0) { var px = x(q[1]); ctx.fillRect(px, 0, 1, canvas.height - 12); ctx.fillText(q[0], px + 2, 10); }
    });
    ctx.fillStyle = "#000";
    ctx.fillText("1e" + lo.toFixed(1), 0, canvas.height - 1);
    ctx.fillText("1e" + hi.toFixed(1), canvas.width - 36, canvas.height - 1);
  };

  Viewer.prototype.zoomTo = function (x, y) {
    var c = this.compare;
    this.zoom = 8;
    var s = this.scale(c);
    this.panX = x + 0.5 - c.width / (2 * s);
    this.panY = y + 0.5 - c.height / (2 * s);
    this.draw();
  };

  Viewer.prototype.scale = function (canvas) {
    return (canvas.width / this.width) * this.zoom;
  };

  Viewer.prototype.listen = function (canvas) {
    var self = this, drag = null;
    canvas.addEventListener("mousemove", function (event) {
      var r = canvas.getBoundingClientRect();
      var cx = event.clientX - r.left, cy = event.clientY - r.top;
      if (drag) {
        var s = self.scale(canvas);
        self.panX = drag.panX - (cx - drag.x) / s;
        self.panY = drag.panY - (cy - drag.y) / s;
        self.draw();
      }
      self.pointAt(canvas, cx, cy);
    });
    canvas.addEventListener("mousedown", function (event) {
      var r = canvas.getBoundingClientRect();
      drag = {x: event.clientX - r.left, y: event.clientY - r.top, panX: self.panX, panY: self.panY};
      event.preventDefault();
    });
    window.addEventListener("mouseup", function () { drag = null; });
    canvas.addEventListener("wheel", function (event) {
      var r = canvas.getBoundingClientRect();
      self.zoomAt(event.deltaY < 0 ? 2 : 0.5, (event.clientX - r.left) / r.width,
                  (event.clientY - r.top) / r.height, canvas);
      event.preventDefault();
    }, {passive: false});
  };

  Viewer.prototype.zoomAt = function (factor, fx, fy, canvas) {
    var c = canvas || this.compare;
    var zoom = Math.min(64, Math.max(1, this.zoom * factor));
    var s0 = this.scale(c), px = this.panX + fx * c.width / s0, py = this.panY + fy * c.height / s0;
    this.zoom = zoom;
    var s1 = this.scale(c);
    this.panX = px - fx * c.width / s1;
    this.panY = py - fy * c.height / s1;
    this.draw();
  };

  Viewer.prototype.setExposure = function (stops) {
    this.exposure = stops;
    var gain = Math.pow(2, stops), self = this;
    this.images.forEach(function (image, k) {
      var off = self.offscreen[k];
      off.width = image.width;
      off.height = image.height;
      var ctx = off.getContext("2d"), pixels = ctx.createImageData(image.width, image.height);
      for (var i = 0, n = image.width * image.height; i < n; i++) {
        pixels.data[4 * i] = display(image.data[3 * i], gain);
        pixels.data[4 * i + 1] = display(image.data[3 * i + 1], gain);
        pixels.data[4 * i + 2] = display(image.data[3 * i + 2], gain);
        pixels.data[4 * i + 3] = 255;
      }
      ctx.putImageData(pixels, 0, 0);
    });
    var label = this.q(".exposure-value");
    if (label) { label.textContent = stops.toFixed(2); }
    this.draw();
  };

  Viewer.prototype.paint = function (canvas, k, clipFrom) {
    var ctx = canvas.getContext("2d"), s = this.scale(canvas);
    ctx.save();
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    if (clipFrom !== undefined) {
      ctx.beginPath();
      ctx.rect(clipFrom, 0, canvas.width - clipFrom, canvas.height);
      ctx.clip();
    } else {
      ctx.fillStyle = "#777";
      ctx.fillRect(0, 0, canvas.width, canvas.height);
    }
    ctx.imageSmoothingEnabled = false;
    ctx.setTransform(s, 0, 0, s, -this.panX * s, -this.panY * s);
    ctx.drawImage(k === "difference" ? this.diffCanvas : this.offscreen[k], 0, 0);
    ctx.restore();
  };

  Viewer.prototype.draw = function () {
    var self = this, c = this.compare;
    if (this.mode && this.mode !== "split") {
      this.paint(c, "difference");
    } else if (this.flickering) {
      this.paint(c, this.phase ? this.b : this.a);
    } else {
      this.paint(c, this.a);
      this.paint(c, this.b, Math.round(this.split * c.width));
      var ctx = c.getContext("2d"), x = Math.round(this.split * c.width);
      ctx.fillStyle = "rgba(255,255,0,0.8)";
      ctx.fillRect(x, 0, 1, c.height);
    }
    this.tiles.forEach(function (tile, k) { self.paint(tile, k); });
    var shown = this.mode && this.mode !== "split" ? this.mode + "(" + this.names[this.a] + "," + this.names[this.b] + ")"
              : this.flickering ? this.names[this.phase ? this.b : this.a]
                                : this.names[this.a] + "|" + this.names[this.b];
    this.root.setAttribute("data-zoom", String(this.zoom));
    this.root.setAttribute("data-pan", this.panX.toFixed(3) + "," + this.panY.toFixed(3));
    this.root.setAttribute("data-shown", shown);
    this.root.setAttribute("data-exposure-now", String(this.exposure));
    this.root.setAttribute("data-split", String(this.split));
  };

  Viewer.prototype.toggleFlicker = function () {
    var self = this, button = this.q("button.flicker");
    if (this.flickering) {
      clearInterval(this.flickering);
      this.flickering = null;
      button.textContent = "flicker A/B";
    } else {
      this.phase = 1;
      this.flickering = setInterval(function () { self.phase = 1 - self.phase; self.draw(); }, 500);
      button.textContent = "stop flicker";
    }
    this.draw();
  };

  Viewer.prototype.pointAt = function (canvas, cx, cy) {
    var s = this.scale(canvas);
    var x = Math.floor(this.panX + cx / s), y = Math.floor(this.panY + cy / s);
    if (x < 0 || y < 0 || x >= this.width || y >= this.height) { return; }
    var rows = this.root.querySelectorAll("tr.value"), self = this;
    this.images.forEach(function (image, k) {
      var i = 3 * (y * image.width + x), rgb = [image.data[i], image.data[i + 1], image.data[i + 2]];
      var cells = rows[k].querySelectorAll("td.v");
      rgb.forEach(function (value, c) { cells[c].textContent = value.toPrecision(6); });
      rows[k].setAttribute("data-rgb", rgb.map(String).join(","));
    });
    this.q(".cursor").textContent = "pixel (" + x + ", " + y + ")";
    this.root.setAttribute("data-cursor", x + "," + y);
  };

  /* Live pages (`localillum lab`): image k's values replaced, the view redrawn. */
  Viewer.prototype.refresh = function (k) {
    this.images[k] = store[this.names[k]];
    this.width = this.images[0].width;
    this.height = this.images[0].height;
    this.setExposure(this.exposure);
  };

  window.LocalillumViewer = {
    register: function (name, width, height, b64) {
      store[name] = {width: width, height: height, data: decode(b64)};
    },
    /* Replace the values of image `name` (base64 float32 as for register) and redraw every viewer
     * that shows it (added for `localillum lab`; the report's pages never call it). */
    update: function (name, width, height, b64) {
      store[name] = {width: width, height: height, data: decode(b64)};
      window.LocalillumViewer.viewers.forEach(function (viewer) {
        var k = viewer.names.indexOf(name);
        if (k >= 0) { viewer.refresh(k); }
      });
    },
    viewers: [],
    start: function () {
      var roots = document.querySelectorAll(".viewer");
      for (var i = 0; i < roots.length; i++) {
        window.LocalillumViewer.viewers.push(new Viewer(roots[i]));
        roots[i].setAttribute("data-ready", "1");
      }
    }
  };
  document.addEventListener("DOMContentLoaded", function () { window.LocalillumViewer.start(); });
})();

/* Tables: a click on a header of a table.sortable sorts by that column (numbers numerically,
 * again to reverse); an input.filter[data-table=ID] hides the rows of table ID that do not contain
 * its text. Printing opens every <details>, so a page prints as a handout. */
(function () {
  "use strict";
  function cellValue(row, k) {
    var cell = row.cells[k];
    var text = cell ? (cell.getAttribute("data-sort") || cell.textContent).trim() : "";
    var number = parseFloat(text.replace("%", ""));
    return isNaN(number) ? text.toLowerCase() : number;
  }
  function sortBy(table, k) {
    var rows = Array.prototype.slice.call(table.rows, 1);
    var down = table.getAttribute("data-sorted") === String(k);
    rows.sort(function (a, b) {
      var x = cellValue(a, k), y = cellValue(b, k);
      if (typeof x !== typeof y) { x = String(x); y = String(y); }
      return (x < y ? -1 : x > y ? 1 : 0) * (down ? -1 : 1);
    });
    rows.forEach(function (row) { row.parentNode.appendChild(row); });
    table.setAttribute("data-sorted", down ? "" : String(k));
  }
  document.addEventListener("DOMContentLoaded", function () {
    Array.prototype.forEach.call(document.querySelectorAll("table.sortable"), function (table) {
      Array.prototype.forEach.call(table.rows[0].cells, function (th, k) {
        th.classList.add("sortable");
        th.addEventListener("click", function () { sortBy(table, k); });
      });
    });
    Array.prototype.forEach.call(document.querySelectorAll("input.filter"), function (input) {
      var table = document.getElementById(input.getAttribute("data-table"));
      input.addEventListener("input", function () {
        var text = input.value.toLowerCase();
        Array.prototype.slice.call(table.rows, 1).forEach(function (row) {
          row.style.display = row.textContent.toLowerCase().indexOf(text) >= 0 ? "" : "none";
        });
      });
    });
  });
  window.addEventListener("beforeprint", function () {
    Array.prototype.forEach.call(document.querySelectorAll("details"), function (d) { d.open = true; });
  });
})();
