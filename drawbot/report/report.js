// The report's snapshot scrubber, plot cursors and image lightbox. Reads the JSON in
// #run-data (see drawbot/report/timeline.py for its layout) and #graph-data.
(function () {
  "use strict";
  var data = JSON.parse(document.getElementById("run-data").textContent);
  var graphs = JSON.parse(document.getElementById("graph-data").textContent) || [];
  var T = data.timeline;
  var EVENTS = data.events || [];
  var STATUS = { S: ["SUCCESS", "st-s"], F: ["FAILURE", "st-f"], R: ["RUNNING", "st-r"],
    I: ["INVALID", "st-i"], "-": ["absent", "st-a"], "?": ["?", "st-a"] };
  var $ = function (id) { return document.getElementById(id); };

  function el(tag, cls, text) {
    var e = document.createElement(tag);
    if (cls) { e.className = cls; }
    if (text !== undefined && text !== null) { e.textContent = String(text); }
    return e;
  }
  function fmt(x, digits) { return (x === null || x === undefined) ? "–" : Number(x).toFixed(digits); }
  function table(head, rows) {
    var t = el("table"), tr = el("tr");
    head.forEach(function (h) { tr.appendChild(el("th", null, h)); });
    t.appendChild(el("thead")).appendChild(tr);
    var body = t.appendChild(el("tbody"));
    rows.forEach(function (r) {
      var row = body.appendChild(el("tr"));
      r.forEach(function (c) { row.appendChild(el("td", null, c)); });
    });
    return t;
  }
  // Index of the last snapshot whose value in `list` is <= x (0 when x is before the first).
  function lastAtOrBefore(list, x) {
    var lo = 0, hi = list.length - 1, best = 0;
    while (lo <= hi) {
      var mid = (lo + hi) >> 1;
      if (list[mid] <= x) { best = mid; lo = mid + 1; } else { hi = mid - 1; }
    }
    return best;
  }

  // Nodes that are RUNNING while none of their children is: the skills being executed.
  function activeNodes(st) {
    var busyChild = new Array(T.nodes.length).fill(false);
    T.nodes.forEach(function (n, i) { if (st[i] === "R" && n.parent >= 0) { busyChild[n.parent] = true; } });
    var out = [];
    T.nodes.forEach(function (n, i) { if (st[i] === "R" && !busyChild[i]) { out.push(i); } });
    return out;
  }

  function renderTree(k) {
    var st = T.status[k], fb = T.fb[k];
    var pst = k > 0 ? T.status[k - 1] : st, pfb = k > 0 ? T.fb[k - 1] : fb;
    var box = $("node-tree");
    box.textContent = "";
    T.nodes.forEach(function (n, i) {
      if (st[i] === "-") { return; }
      var row = el("div", "node-row" + (st[i] !== pst[i] || fb[i] !== pfb[i] ? " changed" : ""));
      row.style.paddingLeft = (n.depth * 1.6 + 0.2) + "em";
      var s = STATUS[st[i]] || STATUS["?"];
      row.appendChild(el("span", "st " + s[1], s[0]));
      row.appendChild(el("b", null, n.name));
      if (n.type && n.type !== n.name) { row.appendChild(el("span", "type", " · " + n.type)); }
      if (T.feedback[fb[i]]) { row.appendChild(el("span", "fb", " — " + T.feedback[fb[i]])); }
      box.appendChild(row);
    });
  }

  function renderSide(k) {
    var st = T.status[k], active = activeNodes(st);
    var names = active.map(function (i) { return T.nodes[i].name; });
    var root = STATUS[st[0]] || STATUS["?"];
    $("cur-skill").textContent = names.length ? names.join(", ") : "none (tree " + root[0] + ")";
    var detail = $("skill-detail");
    detail.textContent = "";
    if (!active.length) { detail.appendChild(el("p", null, "No node is running: the tree is " + root[0] + ".")); }
    active.forEach(function (i) {
      var p = detail.appendChild(el("p"));
      p.appendChild(el("b", null, T.nodes[i].name + " (" + T.nodes[i].type + ")"));
      var f = T.feedback[T.fb[k][i]];
      if (f) { p.appendChild(el("span", "fb", " — " + f)); }
    });
    var writes = T.bb[k].slice();
    if (k === T.tick.length - 1 && T.after_last.length) { writes = writes.concat(T.after_last); }
    var bb = $("bb-writes");
    bb.textContent = "";
    bb.appendChild(writes.length ? table(["tick", "key", "by", "activity", "value"], writes)
      : el("p", "hint", "none"));
    var t0 = k > 0 ? T.sim[k - 1] : -Infinity, t1 = T.sim[k];
    var evs = EVENTS.filter(function (e) { return e[0] !== null && e[0] > t0 && e[0] <= t1; })
      .map(function (e) { return [fmt(e[0], 2), e[1], e[2], e[3]]; });
    var box = $("snap-events");
    box.textContent = "";
    box.appendChild(evs.length ? table(["sim s", "kind", "pen", "detail"], evs) : el("p", "hint", "none"));
  }

  function moveCursors(t) {
    document.querySelectorAll("figure.plot").forEach(function (fig) {
      var d = fig.dataset, cur = fig.querySelector(".cursor");
      var t0 = +d.t0, t1 = +d.t1;
      if (!(t >= t0 && t <= t1)) { cur.style.display = "none"; return; }
      var x = +d.x0 + (t - t0) / (t1 - t0) * (+d.x1 - +d.x0);
      cur.style.left = (100 * x) + "%";
      cur.style.top = (100 * +d.y0) + "%";
      cur.style.height = (100 * (+d.y1 - +d.y0)) + "%";
      cur.style.display = "block";
    });
  }

  var graphCache = {};
  function gunzip(b64) {
    var bytes = Uint8Array.from(atob(b64), function (c) { return c.charCodeAt(0); });
    var stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("gzip"));
    return new Response(stream).text();
  }
  function showGraph(k) {
    var box = $("graph");
    if (!$("graph-box").open) { return; }
    var b64 = graphs[k];
    if (!b64) {
      box.textContent = "";
      box.appendChild(el("p", "absent", "No drawing embedded for snapshot " + k + "."));
      return;
    }
    if (typeof DecompressionStream === "undefined") {
      box.textContent = "This browser cannot decompress the embedded drawings (no DecompressionStream).";
      return;
    }
    var done = function (svg) { graphCache[k] = svg; if (current === k) { box.innerHTML = svg; } };
    if (graphCache[k]) { done(graphCache[k]); } else { gunzip(b64).then(done); }
  }

  var current = 0;
  function show(k) {
    var n = T.tick.length;
    k = Math.max(0, Math.min(n - 1, k | 0));
    current = k;
    $("slider").value = k;
    $("snap-index").textContent = k;
    $("cur-tick").textContent = T.tick[k];
    $("cur-sim").textContent = fmt(T.sim[k], 3);
    $("cur-wall").textContent = fmt(T.wall[k], 2);
    $("cur-pen").textContent = T.pen[k] || "–";
    $("cur-held").textContent = T.held[k] || "none";
    $("cur-where").textContent = T.where[k] || "–";
    renderTree(k);
    renderSide(k);
    moveCursors(T.sim[k]);
    showGraph(k);
  }
  function showTime(t) { show(lastAtOrBefore(T.sim, t)); }

  function initTimeline() {
    var n = T.tick.length;
    $("snap-count").textContent = String(n);
    var slider = $("slider");
    slider.max = n - 1;
    slider.addEventListener("input", function () { show(+slider.value); });
    $("prev").addEventListener("click", function () { show(current - 1); });
    $("next").addEventListener("click", function () { show(current + 1); });
    $("goto-tick").addEventListener("change", function (e) { show(lastAtOrBefore(T.tick, +e.target.value)); });
    $("goto-sim").addEventListener("change", function (e) { showTime(+e.target.value); });
    document.addEventListener("keydown", function (e) {
      var tag = e.target.tagName;
      if (e.target === slider || tag === "TEXTAREA" || (tag === "INPUT" && e.target.type !== "checkbox")) { return; }
      var keys = { ArrowLeft: current - 1, ArrowRight: current + 1, Home: 0, End: n - 1 };
      if (e.key in keys) { show(keys[e.key]); e.preventDefault(); }
    });
    $("graph-box").addEventListener("toggle", function () { showGraph(current); });
    $("graph-fit").addEventListener("change", function (e) { $("graph").classList.toggle("fit", e.target.checked); });
    if (T.graph_note) { $("graph-note").textContent = "(" + T.graph_note + ")"; }
    document.querySelectorAll("figure.plot img").forEach(function (img) {
      img.addEventListener("click", function (e) {
        var d = img.parentNode.dataset, r = img.getBoundingClientRect();
        var f = (e.clientX - r.left) / r.width;
        showTime(+d.t0 + (f - +d.x0) / (+d.x1 - +d.x0) * (+d.t1 - +d.t0));
      });
    });
    document.querySelectorAll("tr.jump[data-t]").forEach(function (row) {
      row.addEventListener("click", function () {
        showTime(+row.dataset.t);
        $("timeline").scrollIntoView();
      });
    });
    // A link may name the snapshot, and ask for its drawing: report.html#snap=12&graph
    var asked = /snap=(\d+)/.exec(location.hash);
    if (/graph/.test(location.hash)) { $("graph-box").open = true; }
    show(asked ? +asked[1] : 0);
  }

  function initLightbox() {
    var box = $("lightbox");
    document.querySelectorAll(".shot img").forEach(function (img) {
      img.addEventListener("click", function () {
        box.textContent = "";
        box.appendChild(el("img")).src = img.src;
        box.hidden = false;
      });
    });
    box.addEventListener("click", function () { box.hidden = true; });
  }

  initLightbox();
  if (T && T.tick.length) { initTimeline(); }
  document.body.dataset.ready = "1";
})();
