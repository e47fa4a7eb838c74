/* localillum lab: the controls, the WebSocket and the live numbers. The images go to the report's
 * viewer (LocalillumViewer.update, comparison/site/viewer.js). Plain JavaScript, no library.
 * State mirrored in data-* attributes (tests and screenshots read them):
 *   #raster-status data-seq, data-ms; #reference-status data-passes, data-spp, data-done;
 *   #measures data-relmse, data-noise, data-passes, data-raster-seq; #error data-count. */
(function () {
  "use strict";
  var ws, controls = {}, inputs = {}, values = {}, applicable = [], ranges = {};
  var exposureSet = false, lastScene = null, errorCount = 0;
  var $ = function (id) { return document.getElementById(id); };

  function send(message) {
    if (ws && ws.readyState === 1) { ws.send(JSON.stringify(message)); }
  }
  function set(name, value) {
    var v = {}; v[name] = value;
    send({type: "set", values: v});
  }

  function showError(text) {
    var box = $("error");
    errorCount += 1;
    box.hidden = false;
    box.textContent = text;
    box.setAttribute("data-count", String(errorCount));
    clearTimeout(showError.timer);
    showError.timer = setTimeout(function () { box.hidden = true; }, 8000);
  }

  function fmt(x, digits) {
    if (x === null || x === undefined) { return "\u2013"; }
    return Number(x).toPrecision(digits || 4);
  }

  // ---------------------------------------------------------------- controls from the server's table
  function sliderRange(c) {
    var r = ranges[c.name] || [c.minimum, c.maximum];
    var lo = r[0], hi = r[1];
    if (c.log && lo <= 0) { lo = c.name === "n" ? 1 : Math.max(hi * 1e-4, 1e-3); }
    return [lo, hi];
  }
  function toSlider(c, value) {
    var r = sliderRange(c);
    if (c.log) { return 1000 * Math.log(Math.max(value, r[0]) / r[0]) / Math.log(r[1] / r[0]); }
    return 1000 * (value - r[0]) / (r[1] - r[0]);
  }
  function fromSlider(c, t) {
    var r = sliderRange(c), v;
    v = c.log ? r[0] * Math.pow(r[1] / r[0], t / 1000) : r[0] + (r[1] - r[0]) * t / 1000;
    if (c.kind === "int") { return Math.round(v); }
    return Number(v.toPrecision(4));
  }

  function build(table) {
    var form = $("controls"), groups = {};
    table.forEach(function (c) {
      controls[c.name] = c;
      if (!groups[c.group]) {
        var fs = document.createElement("fieldset");
        fs.innerHTML = "<legend>" + c.group + "</legend>";
        form.appendChild(fs);
        groups[c.group] = fs;
      }
      var row = document.createElement("label");
      row.className = "control";
      row.setAttribute("data-name", c.name);
      row.title = c.label + (c.unit ? " [" + c.unit + "]" : "");
      var sym = document.createElement("span");
      sym.className = "symbol";
      sym.innerHTML = c.symbol.replace(/_(\w+)/, "<sub>$1</sub>");
      row.appendChild(sym);
      var input;
      if (c.kind === "choice") {
        input = document.createElement("select");
        (c.choices || []).forEach(function (choice) {
          var o = document.createElement("option");
          o.value = String(choice); o.textContent = String(choice);
          input.appendChild(o);
        });
        input.addEventListener("change", function () {
          var raw = input.value, typed = raw;
          var known = controls[c.name].choices || [];
          known.forEach(function (k) { if (String(k) === raw) { typed = k; } });
          set(c.name, typed);
        });
      } else if (c.kind === "bool") {
        input = document.createElement("input");
        input.type = "checkbox";
        input.addEventListener("change", function () { set(c.name, input.checked); });
      } else {
        input = document.createElement("input");
        input.type = "range"; input.min = "0"; input.max = "1000"; input.step = "1";
        var number = document.createElement("input");
        number.type = "number"; number.className = "number";
        number.step = "any";
        input.addEventListener("input", function () {
          var v = fromSlider(c, parseFloat(input.value));
          number.value = String(v);
          set(c.name, v);
        });
        number.addEventListener("change", function () {
          var v = c.kind === "int" ? parseInt(number.value, 10) : parseFloat(number.value);
          set(c.name, v);
        });
        row.appendChild(input);
        row.appendChild(number);
        inputs[c.name] = {slider: input, number: number};
        groups[c.group].appendChild(row);
        return;
      }
      row.appendChild(input);
      inputs[c.name] = {field: input};
      groups[c.group].appendChild(row);
    });
  }

  function fitCanvases(width, height) {
    // The viewer's canvases are square; the lab's images keep the scene's aspect.
    var viewer = document.querySelector(".viewer");
    if (!viewer || viewer.getAttribute("data-aspect") === width + "x" + height) { return; }
    viewer.setAttribute("data-aspect", width + "x" + height);
    Array.prototype.forEach.call(viewer.querySelectorAll("canvas"), function (c) {
      c.height = Math.max(16, Math.round(c.width * height / width));
    });
  }

  function fillChoices(name, list, labels) {
    var field = inputs[name] && inputs[name].field;
    if (!field) { return; }
    field.innerHTML = "";
    list.forEach(function (v, i) {
      var o = document.createElement("option");
      o.value = String(v); o.textContent = labels ? labels[i] : String(v);
      field.appendChild(o);
    });
    controls[name].choices = list;
  }

  function showState(msg) {
    values = msg.values; applicable = msg.applicable; ranges = msg.ranges || {};
    fillChoices("material", msg.materials);
    fillChoices("light", msg.lights.map(function (_, i) { return i; }), msg.lights);
    Object.keys(inputs).forEach(function (name) {
      var c = controls[name], el = inputs[name], v = values[name];
      var on = applicable.indexOf(name) >= 0 && v !== undefined;
      var row = document.querySelector('label.control[data-name="' + name + '"]');
      if (row) { row.classList.toggle("off", !on); }
      if (v === undefined) { return; }
      if (el.field) {
        if (c.kind === "bool") { el.field.checked = !!v; } else { el.field.value = String(v); }
        el.field.disabled = !on;
      } else {
        el.slider.value = String(toSlider(c, v));
        el.number.value = String(Number(v.toPrecision ? v.toPrecision(6) : v));
        el.slider.disabled = el.number.disabled = !on;
      }
    });
    $("description").textContent = msg.description || "";
    if (values.scene !== lastScene) { exposureSet = false; lastScene = values.scene; }
  }

  // ----------------------------------------------------------------------------------- images
  function heat(width, height, data) {
    var canvas = $("heat"), floats = decode(data), n = width * height, sorted = [];
    for (var i = 0; i < n; i += Math.max(1, Math.floor(n / 4096))) { sorted.push(floats[i]); }
    sorted.sort(function (a, b) { return a - b; });
    var top = sorted[Math.floor(0.995 * (sorted.length - 1))] || 1;
    canvas.width = width; canvas.height = height;
    canvas.style.width = Math.min(560, width * 2) + "px";
    var ctx = canvas.getContext("2d"), img = ctx.createImageData(width, height);
    for (var p = 0; p < n; p++) {
      var t = Math.min(1, Math.max(0, floats[p] / top)) * 3;
      img.data[4 * p] = 255 * Math.min(1, t);
      img.data[4 * p + 1] = 255 * Math.min(1, Math.max(0, t - 1));
      img.data[4 * p + 2] = 255 * Math.min(1, Math.max(0, t - 2));
      img.data[4 * p + 3] = 255;
    }
    ctx.putImageData(img, 0, 0);
    $("heat-caption").textContent = "per-pixel " + (values.error_map || "relmse") +
      " (black 0, white " + fmt(top, 3) + " = its 99.5th percentile)";
  }
  function decode(b64) {
    var bin = atob(b64), view = new DataView(new ArrayBuffer(bin.length));
    for (var i = 0; i < bin.length; i++) { view.setUint8(i, bin.charCodeAt(i)); }
    var out = new Float32Array(bin.length / 4);
    for (var j = 0; j < out.length; j++) { out[j] = view.getFloat32(4 * j, true); }
    return out;
  }
  function greyFromScalar(width, height, b64) {
    // The viewer shows RGB: the error map as three equal channels (the value under the cursor is the error).
    var f = decode(b64), rgb = new Float32Array(3 * f.length);
    for (var i = 0; i < f.length; i++) { rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = f[i]; }
    var bytes = new Uint8Array(rgb.buffer), bin = "";
    for (var k = 0; k < bytes.length; k += 8192) {
      bin += String.fromCharCode.apply(null, bytes.subarray(k, k + 8192));
    }
    return btoa(bin);
  }

  function chart(info) {
    var canvas = $("chart"), ctx = canvas.getContext("2d"), pts = info.points || [];
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    ctx.strokeStyle = "#999"; ctx.strokeRect(40, 10, canvas.width - 50, canvas.height - 40);
    $("chart-caption").textContent = info.param ? "relMSE against " + info.param +
      " (points visited; bars: reference noise)" : "drag one slider to chart the error against it";
    canvas.setAttribute("data-points", String(pts.length));
    if (!pts.length) { return; }
    var xs = pts.map(function (p) { return p[0]; }), ys = pts.map(function (p) { return Math.max(p[1], 1e-12); });
    var x0 = Math.min.apply(null, xs), x1 = Math.max.apply(null, xs);
    var y0 = Math.log10(Math.min.apply(null, ys)), y1 = Math.log10(Math.max.apply(null, ys));
    if (x1 === x0) { x1 = x0 + 1; } if (y1 - y0 < 0.1) { y0 -= 0.05; y1 += 0.05; }
    var W = canvas.width - 50, H = canvas.height - 40;
    function X(x) { return 40 + W * (x - x0) / (x1 - x0); }
    function Y(y) { return 10 + H * (1 - (Math.log10(Math.max(y, 1e-12)) - y0) / (y1 - y0)); }
    ctx.fillStyle = "#b00020"; ctx.strokeStyle = "#888";
    pts.forEach(function (p) {
      if (p[2] !== null) {
        ctx.beginPath(); ctx.moveTo(X(p[0]), Y(p[1] + p[2])); ctx.lineTo(X(p[0]), Y(Math.max(p[1] - p[2], 1e-12)));
        ctx.stroke();
      }
      ctx.fillRect(X(p[0]) - 2, Y(p[1]) - 2, 4, 4);
    });
    ctx.fillStyle = "#222"; ctx.font = "10px sans-serif";
    ctx.fillText(fmt(Math.pow(10, y1), 2), 2, 14); ctx.fillText(fmt(Math.pow(10, y0), 2), 2, 10 + H);
    ctx.fillText(fmt(x0, 3), 40, canvas.height - 16); ctx.fillText(fmt(x1, 3), canvas.width - 40, canvas.height - 16);
  }

  function verdict(value, noise) {
    if (noise === null || noise === undefined) { return "noise not known yet (one pass)"; }
    return value >= 10 * noise ? "real (>= 10 x noise)" : "still noise";
  }

  function showMeasures(m) {
    var table = $("measures"), rows = [["relMSE", m.relmse, m.noise, verdict(m.relmse, m.noise)]];
    if (m.delta_e !== null) { rows.push(["CIEDE2000 (mean)", m.delta_e, null, ""]); }
    if (m.highlight) {
      var h = m.highlight;
      rows.push(["peak highlight error (" + h.shape + ")", h.relative_peak_error, h.noise,
                 h.noise === null ? "" : (Math.abs(h.relative_peak_error) >= 3 * h.noise ? "real (>= 3 sigma)" : "within noise")]);
      rows.push(["highlight offset [px]", h.offset_px, null, ""]);
    }
    if (m.mach) {
      rows.push(["Mach-band strength (row " + m.mach.row + ", / peak)", m.mach.relative, m.mach.noise,
                 m.mach.noise === null ? "" : (m.mach.relative >= 3 * m.mach.noise ? "real (>= 3 sigma)" : "within noise")]);
    }
    var head = table.rows[0].outerHTML;
    table.innerHTML = head + rows.map(function (r) {
      return "<tr><td class='l'>" + r[0] + "</td><td>" + fmt(r[1]) + "</td><td>" + fmt(r[2], 2) +
        "</td><td class='l'>" + r[3] + "</td></tr>";
    }).join("");
    table.setAttribute("data-relmse", String(m.relmse));
    table.setAttribute("data-noise", m.noise === null ? "" : String(m.noise));
    table.setAttribute("data-passes", String(m.passes));
    table.setAttribute("data-spp", String(m.spp));
    table.setAttribute("data-raster-seq", String(m.raster_seq));
    if (m.excluded) { table.setAttribute("title", m.excluded + " pixels showing a light source left out"); }
    var width = m.error_width, height = m.error_height;
    if (width) {
      LocalillumViewer.update("error", width, height, greyFromScalar(width, height, m.error_data));
      heat(width, height, m.error_data);
    }
    chart(m.chart);
  }

  function onMessage(event) {
    var msg = JSON.parse(event.data);
    if (msg.type === "init") {
      build(msg.controls);
      var sel = $("preset");
      msg.presets.forEach(function (p) {
        var o = document.createElement("option"); o.value = p.name; o.textContent = p.title; sel.appendChild(o);
      });
      fillChoices("scene", msg.scenes);
      if (!msg.mitsuba) { $("reference-status").textContent = "Mitsuba: off (--no-reference)"; }
    } else if (msg.type === "state") {
      showState(msg);
    } else if (msg.type === "raster") {
      fitCanvases(msg.width, msg.height);
      LocalillumViewer.update("raster", msg.width, msg.height, msg.data);
      var s = $("raster-status");
      s.textContent = "raster: " + msg.ms.toFixed(1) + " ms, " + msg.triangles + " triangles, " + msg.shading +
        " shading, " + msg.width + " x " + msg.height + (msg.precompute_ms ? " (radiosity " + msg.precompute_ms.toFixed(0) + " ms)" : "");
      s.setAttribute("data-seq", String(msg.seq));
      s.setAttribute("data-ms", String(msg.ms));
      s.setAttribute("data-at", String(performance.now()));
      if (!exposureSet && msg.exposure !== undefined) {
        exposureSet = true;
        var ex = document.querySelector(".viewer input.exposure");
        ex.value = String(msg.exposure);
        ex.dispatchEvent(new Event("input"));
      }
    } else if (msg.type === "reference") {
      LocalillumViewer.update("reference", msg.width, msg.height, msg.data);
      var r = $("reference-status");
      r.textContent = "Mitsuba " + values.rung + ": " + msg.spp + " spp, " + msg.passes + " passes, " +
        msg.seconds.toFixed(1) + " s" + (msg.cache_hit ? " (from the cache)" : "") + (msg.done ? ", converged" : ", refining");
      r.setAttribute("data-passes", String(msg.passes));
      r.setAttribute("data-spp", String(msg.spp));
      r.setAttribute("data-done", String(msg.done));
      $("notes").innerHTML = msg.notes.map(function (n) { return "<li>" + n.replace(/</g, "&lt;") + "</li>"; }).join("");
    } else if (msg.type === "measures") {
      showMeasures(msg);
    } else if (msg.type === "preset") {
      $("question").textContent = msg.preset.question;
      $("answer").textContent = msg.preset.answer;
      $("answer").hidden = true; $("reveal").hidden = false;
    } else if (msg.type === "snapshot") {
      $("snapshot-link").innerHTML = "<a href='" + msg.url + "' target='_blank'>snapshot saved</a>";
    } else if (msg.type === "error") {
      showError(msg.message);
    }
  }

  function connect() {
    var scheme = location.protocol === "https:" ? "wss://" : "ws://";
    ws = new WebSocket(scheme + location.host + "/ws" + location.search);
    ws.onmessage = onMessage;
    ws.onclose = function (e) { showError("connection closed" + (e.reason ? ": " + e.reason : "")); };
    window.localillumLab = {socket: ws, send: send, set: set};
  }

  document.addEventListener("DOMContentLoaded", function () {
    $("apply-preset").addEventListener("click", function () { send({type: "preset", name: $("preset").value}); });
    $("reveal").addEventListener("click", function () { $("answer").hidden = false; $("reveal").hidden = true; });
    $("snapshot").addEventListener("click", function () { send({type: "snapshot"}); });
    connect();
  });
})();
