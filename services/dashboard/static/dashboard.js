// The Venus dashboard's page: one WebSocket (/ws) brings the board's state (JSON, at the
// world's rate), the annotated feed (binary "F" + JPEG) and the chosen robot's field map
// (binary "M" + header + float32 cells); see services/dashboard/server.py. Read-only but for
// the e-stop buttons (POST /api/estop). No build step: plain browser JavaScript.
"use strict";

const $ = (id) => document.getElementById(id);
const SVGNS = "http://www.w3.org/2000/svg";
const TABLE_HZ = 10; // tables and labels are redrawn at most this often; the world at every state
const MAP_SCALE = 4; // canvas pixels per field-map cell
const QUIVER_STEP_M = 0.16;
const ARROW_FRACTION = 0.7;
const AUTO_PERCENTILES = [0.02, 0.90]; // as venus/fieldmap/draw.py
// viridis, nine stops (matplotlib's), interpolated
const VIRIDIS = [[68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141], [39, 173, 129],
                 [92, 200, 99], [170, 220, 50], [253, 231, 37]];
const LUT = (() => {
  const out = [];
  for (let k = 0; k < 256; k++) {
    const t = k / 255 * (VIRIDIS.length - 1), i = Math.min(VIRIDIS.length - 2, Math.floor(t)), f = t - i;
    out.push(VIRIDIS[i].map((c, n) => Math.round(c + (VIRIDIS[i + 1][n] - c) * f)));
  }
  return out;
})();

const view = {
  state: null, pitchKey: "", lastTables: 0, map: null, mapRobot: localStorage.getItem("venus.mapRobot") || "yellow-green",
  ws: null, feedUrl: null, robotsBuilt: false, estopBusy: {},
};

// ---------------------------------------------------------------- helpers

function fmtAge(s) {
  if (s === null || s === undefined) return "";
  if (s < 1) return `${Math.round(s * 1000)} ms`;
  if (s < 120) return `${s.toFixed(1)} s`;
  return `${Math.round(s / 60)} min`;
}

function ageText(d) {
  if (!d) return "none yet";
  return d.stale ? `stale: ${fmtAge(d.age_s)} old` : (d.valid === false ? `not valid (${fmtAge(d.age_s)})` : fmtAge(d.age_s));
}

function setText(el, text) { if (el.textContent !== text) el.textContent = text; }

function svg(tag, attrs, parent) {
  const el = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs || {})) el.setAttribute(k, v);
  if (parent) parent.appendChild(el);
  return el;
}

// a table row kept from one update to the next (so a button under the mouse is never replaced)
function row(table, key, n) {
  const body = table.tBodies[0];
  let tr = body.querySelector(`tr[data-key="${CSS.escape(key)}"]`);
  if (!tr) {
    tr = document.createElement("tr");
    tr.dataset.key = key;
    for (let i = 0; i < n; i++) tr.appendChild(document.createElement("td"));
    body.appendChild(tr);
  }
  return tr;
}

function prune(table, keep) {
  for (const tr of [...table.tBodies[0].rows]) if (!keep.has(tr.dataset.key)) tr.remove();
}

function cells(tr, values) {
  values.forEach((v, i) => {
    if (v === undefined) return; // a cell drawn otherwise
    const td = tr.cells[i];
    if (v && typeof v === "object") {
      if (v.cls !== undefined && td.className !== v.cls) td.className = v.cls;
      setText(td, v.text);
    } else setText(td, v === null || v === undefined ? "" : String(v));
  });
}

function clock(s) {
  if (s === null || s === undefined) return "";
  const m = Math.floor(s / 60), r = Math.floor(s % 60);
  return `${m}:${String(r).padStart(2, "0")}`;
}

// ---------------------------------------------------------------- the world, to scale

function buildPitch(p) {
  const el = $("world");
  el.innerHTML = "";
  const L = p.half_length + 0.14, W = p.half_width + 0.08;
  el.setAttribute("viewBox", `${-L} ${-W} ${2 * L} ${2 * W}`);
  const defs = svg("defs", {}, el);
  const m = svg("marker", {id: "arrow", viewBox: "0 0 10 10", refX: "8", refY: "5", markerWidth: "4", markerHeight: "4",
                           orient: "auto-start-reverse"}, defs);
  svg("path", {d: "M 0 0 L 10 5 L 0 10 z", fill: "#fff"}, m);
  const g = svg("g", {id: "pitch-frame", transform: "scale(1,-1)"}, el); // pitch metres, y up
  const hl = p.half_length, hw = p.half_width;
  svg("rect", {id: "pitch-outline", class: "line", x: -hl, y: -hw, width: 2 * hl, height: 2 * hw}, g);
  svg("line", {class: "line", x1: 0, y1: -hw, x2: 0, y2: hw}, g);
  svg("circle", {class: "line", cx: 0, cy: 0, r: 0.2}, g);
  for (const side of [-1, 1]) {
    const x = side * hl;
    svg("rect", {class: "goal", x: side < 0 ? x - 0.06 : x, y: -p.goal_half, width: 0.06, height: 2 * p.goal_half}, g);
    const front = side * (hl - p.box_depth);
    svg("rect", {class: "line", x: Math.min(front, x), y: -p.box_half_width, width: p.box_depth,
                 height: 2 * p.box_half_width}, g);
  }
  svg("g", {id: "targets"}, g);
  svg("g", {id: "robots"}, g);
  svg("circle", {id: "ball", r: 0.025, cx: 0, cy: 0, visibility: "hidden"}, g);
}

function robotGroup(id) {
  let g = $(`robot-${id}`);
  if (!g) {
    g = svg("g", {id: `robot-${id}`, class: "robot"}, $("robots"));
    const body = svg("g", {class: "body"}, g);
    svg("circle", {class: "plate", r: 0.1, cx: 0, cy: 0}, body);
    svg("line", {class: "front", x1: 0, y1: 0, x2: 0.1, y2: 0}, body);
    svg("line", {class: "vel", x1: 0, y1: 0, x2: 0, y2: 0}, g);
    const t = svg("text", {class: "label"}, g);
    t.textContent = id;
  }
  return g;
}

function drawWorld(s) {
  const w = s.world, el = $("world");
  el.classList.toggle("stale", !w || w.stale);
  setText($("world-age"), w ? `${ageText(w)} · frame ${w.frame_seq} · latency ${w.latency_ms} ms` : "no world state yet");
  if (!w) return;
  const seen = new Set();
  for (const r of w.robots) {
    seen.add(r.id);
    const g = robotGroup(r.id);
    g.setAttribute("class", `robot ${r.team} ${r.marker}${r.ghost ? " ghost" : ""}${!r.visible ? " unseen" : ""}`);
    g.dataset.x = r.x; g.dataset.y = r.y; g.dataset.heading = r.heading;
    g.querySelector(".body").setAttribute("transform",
      `translate(${r.x} ${r.y}) rotate(${r.heading * 180 / Math.PI})`);
    const v = g.querySelector(".vel"), speed = Math.hypot(r.vx, r.vy);
    v.setAttribute("x1", r.x); v.setAttribute("y1", r.y);
    v.setAttribute("x2", r.x + r.vx * 0.5); v.setAttribute("y2", r.y + r.vy * 0.5);
    v.setAttribute("visibility", speed > 0.03 && !r.ghost ? "visible" : "hidden");
    const t = g.querySelector(".label");
    t.setAttribute("transform", `translate(${r.x} ${r.y + 0.16}) scale(1,-1)`);
  }
  for (const g of [...$("robots").children]) if (!seen.has(g.id.slice(6))) g.remove();
  const b = $("ball");
  b.setAttribute("cx", w.ball.x); b.setAttribute("cy", w.ball.y);
  b.setAttribute("class", w.ball.visible ? "" : (w.ball.imaginary ? "imaginary" : "unseen"));
  b.setAttribute("visibility", "visible");
  b.dataset.x = w.ball.x; b.dataset.y = w.ball.y;
  // each live strategy's target
  const tg = $("targets"), want = new Set();
  for (const [robot, st] of Object.entries(s.strategies)) {
    if (st.stale || !st.valid) continue;
    want.add(robot);
    let x = $(`target-${robot}`);
    if (!x) {
      x = svg("path", {id: `target-${robot}`, class: `target ${robot.split("-")[0]}`, d: ""}, tg);
    }
    const [tx, ty] = st.target, k = 0.035;
    x.setAttribute("d", `M ${tx - k} ${ty - k} L ${tx + k} ${ty + k} M ${tx - k} ${ty + k} L ${tx + k} ${ty - k}`);
  }
  for (const x of [...tg.children]) if (!want.has(x.id.slice(7))) x.remove();
}

// ---------------------------------------------------------------- tables

function drawReferee(s) {
  const r = s.referee;
  $("referee").classList.toggle("stale", !r || r.stale);
  if (!r) { setText($("phase"), "no referee"); return; }
  setText($("phase"), r.phase.replace("_", " "));
  setText($("score-yellow"), String(r.score_yellow));
  setText($("score-blue"), String(r.score_blue));
  setText($("clock"), `${clock(r.remaining_s)} left`);
  setText($("referee-age"), r.stale ? ageText(r) : "");
}

function drawStrategies(s) {
  const t = $("strategies"), keep = new Set();
  for (const [robot, st] of Object.entries(s.strategies)) {
    keep.add(robot);
    const tr = row(t, robot, 6);
    tr.className = `team-${robot.split("-")[0]}${st.stale ? " stale" : ""}`;
    cells(tr, [robot, {cls: "state", text: st.state}, {cls: "num", text: st.potential.toFixed(2)}, st.action,
               `(${st.target[0].toFixed(2)}, ${st.target[1].toFixed(2)})`, {cls: "age", text: ageText(st)}]);
  }
  prune(t, keep);
}

function powers(ps) {
  return ps.slice(0, 5).map((p) => `<span class="${p < 0 ? "neg" : p > 0 ? "pos" : ""}">${p}</span>`).join("");
}

function drawGateways(s) {
  const t = $("gateways");
  for (const robot of s.robots) {
    const g = s.gateways[robot], e = s.estops[robot];
    const tr = row(t, robot, 12);
    if (!tr.cells[11].firstChild) {
      const btn = document.createElement("button");
      btn.className = "estop"; btn.dataset.robot = robot; btn.textContent = "E-STOP";
      btn.title = "sends stop at e-stop priority 100 (above strategy and teleop) until released";
      btn.addEventListener("click", () => estop(robot, !btn.classList.contains("engaged")));
      const note = document.createElement("div");
      note.className = "estop-note";
      tr.cells[11].append(btn, note);
    }
    tr.className = `team-${robot.split("-")[0]}${g && g.stale ? " stale" : ""}`;
    if (g) {
      cells(tr, [robot, {cls: g.link_up ? "up" : "down", text: g.link_up ? `up ${g.firmware || ""}` : "DOWN"},
                 g.source_in_control || "none",
                 {cls: "why", text: g.control_reason + (g.clock_warning ? ` · ${g.clock_warning}` : "")},
                 {cls: "num", text: `${g.rtt_ms.toFixed(1)} ms`}, {cls: "num", text: g.acks},
                 {cls: "num", text: g.retries}, {cls: "num", text: g.timeouts}, undefined,
                 g.ball_sensor ? "ball" : "no ball", {cls: "age", text: ageText(g)}]);
      const pw = tr.cells[8];
      pw.className = "powers";
      const html = powers(g.motor_powers) + (g.saturated ? ` <em>saturated x${g.command_scale}</em>` : "");
      if (pw.innerHTML !== html) pw.innerHTML = html;
    } else {
      tr.cells[8].innerHTML = "";
      cells(tr, [robot, {cls: "down", text: "no gateway seen"}, "", {cls: "why", text: ""}, "", "", "", "", "", "",
                 {cls: "age", text: "none yet"}]);
    }
    const btn = tr.cells[11].querySelector("button"), note = tr.cells[11].querySelector(".estop-note");
    btn.classList.toggle("engaged", !!e);
    setText(btn, e ? "RELEASE" : "E-STOP");
    note.classList.toggle("on", !!e);
    let text = "";
    if (e) {
      const obeyed = g && !g.stale && g.source_in_control === e.source;
      text = `engaged ${fmtAge(e.since_s)}: stop at priority ${e.priority}` +
             (obeyed ? ", obeyed" : g && !g.stale ? `, not yet obeyed (${g.source_in_control || "none"} in control)` :
              ", no live gateway");
    }
    setText(note, text);
    tr.dataset.estop = e ? "engaged" : "";
  }
}

function drawServices(s) {
  const t = $("services"), keep = new Set();
  const rows = [...s.services].sort((a, b) => (a.service + a.instance).localeCompare(b.service + b.instance));
  for (const sv of rows) {
    keep.add(sv.key);
    const tr = row(t, sv.key, 11), hb = sv.heartbeat;
    const gone = sv.alive === false;
    tr.className = gone ? "gone" : (hb && hb.stale ? "stale" : "");
    tr.dataset.service = sv.service; tr.dataset.instance = sv.instance;
    tr.dataset.alive = gone ? "gone" : (sv.alive ? "alive" : "unknown");
    const token = sv.alive === null ? "no token seen" : gone ? `gone ${fmtAge(sv.since_s)} ago` : `alive ${fmtAge(sv.since_s)}`;
    cells(tr, [sv.service, sv.instance, sv.team, {cls: "age", text: token},
               {cls: "age", text: hb ? ageText(hb) : "none yet"}, hb ? fmtAge(hb.uptime_s) : "",
               {cls: "num", text: hb ? hb.received : ""}, {cls: "num", text: hb ? hb.sent : ""},
               {cls: "num", text: hb ? hb.dropped : ""}, {cls: "num", text: hb ? hb.errors : ""},
               hb ? `${hb.host} / ${hb.pid}` : ""]);
  }
  prune(t, keep);
}

function drawFeedAge(s) {
  const f = s.feed;
  $("feed-box").classList.toggle("stale", !f || f.stale);
  setText($("feed-age"), f ? `${ageText(f)}${f.size ? ` · ${f.size[0]}x${f.size[1]}` : ""}` : "no frame yet");
}

// ---------------------------------------------------------------- the field map

function mapRobots(s) {
  const sel = $("map-robot");
  if (sel.options.length !== s.robots.length) {
    sel.innerHTML = "";
    for (const r of s.robots) sel.add(new Option(r, r, false, r === view.mapRobot));
    sel.addEventListener("change", () => chooseMap(sel.value));
  }
  const m = s.field_maps[view.mapRobot];
  $("map-box").classList.toggle("stale", !m || m.stale);
  setText($("map-age"), m ? ageText(m) : "no map yet (services.fieldmap publishes them)");
}

function chooseMap(robot) {
  view.mapRobot = robot;
  localStorage.setItem("venus.mapRobot", robot);
  view.map = null;
  const c = $("fieldmap");
  c.getContext("2d").clearRect(0, 0, c.width, c.height);
  c.dataset.robot = robot; c.dataset.state = "";
  if (view.ws && view.ws.readyState === 1) view.ws.send(JSON.stringify({fieldmap: robot}));
}

function decodeMap(buf) {
  const n = new DataView(buf).getUint32(1, true);
  const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 5, n)));
  const cells = header.rows * header.cols, off = 5 + n;
  if (!header.valid || !cells || buf.byteLength < off + 12 * cells) return {...header, cells: 0};
  return {...header, cells, u: new Float32Array(buf, off, cells), fx: new Float32Array(buf, off + 4 * cells, cells),
          fy: new Float32Array(buf, off + 8 * cells, cells)};
}

function percentile(sorted, q) { return sorted[Math.min(sorted.length - 1, Math.max(0, Math.round(q * (sorted.length - 1))))]; }

function mapScale(u) {
  const sorted = Float32Array.from(u).sort();
  let lo = percentile(sorted, AUTO_PERCENTILES[0]), hi = percentile(sorted, AUTO_PERCENTILES[1]);
  if (!(hi - lo > 1e-9)) { lo -= 1; hi += 1; }
  return [lo, hi];
}

function colourOf(v, lo, hi) {
  const k = Math.max(0, Math.min(255, Math.round((v - lo) / (hi - lo) * 255)));
  return LUT[Number.isFinite(k) ? k : 0];
}

function drawMap() {
  const m = view.map, c = $("fieldmap"), ctx = c.getContext("2d");
  setText($("map-state"), m ? m.state : "");
  if (!m || !m.cells) {
    ctx.fillStyle = "#000"; ctx.fillRect(0, 0, c.width, c.height);
    setText($("map-note"), m ? `${m.state}: drives without potential fields` : "");
    c.dataset.state = m ? m.state : ""; c.dataset.cells = "0";
    return;
  }
  const {rows, cols} = m;
  if (c.width !== cols * MAP_SCALE || c.height !== rows * MAP_SCALE) {
    c.width = cols * MAP_SCALE; c.height = rows * MAP_SCALE;
  }
  const [lo, hi] = mapScale(m.u);
  const img = new ImageData(cols, rows);
  for (let i = 0; i < rows; i++) {
    for (let j = 0; j < cols; j++) {
      const [r, g, b] = colourOf(m.u[i * cols + j], lo, hi), p = ((rows - 1 - i) * cols + j) * 4; // row 0 at the bottom
      img.data[p] = r; img.data[p + 1] = g; img.data[p + 2] = b; img.data[p + 3] = 255;
    }
  }
  const off = new OffscreenCanvas(cols, rows);
  off.getContext("2d").putImageData(img, 0, 0);
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(off, 0, 0, c.width, c.height);
  // pixel of a pitch point: cell centres at (j + 0.5, rows - 1 - i + 0.5) * MAP_SCALE
  const px = (x) => ((x - m.x0) / m.resolution + 0.5) * MAP_SCALE;
  const py = (y) => (rows - 1 - (y - m.y0) / m.resolution + 0.5) * MAP_SCALE;
  const s = view.state, p = s ? s.pitch : null;
  ctx.strokeStyle = "rgba(255,255,255,0.9)"; ctx.lineWidth = 1.5;
  if (p) ctx.strokeRect(px(-p.half_length), py(p.half_width), px(p.half_length) - px(-p.half_length),
                        py(-p.half_width) - py(p.half_width));
  // arrows along the force, one every QUIVER_STEP_M
  const step = Math.max(1, Math.round(QUIVER_STEP_M / m.resolution));
  const ci = [], cj = [], mags = [];
  for (let i = Math.floor((rows - 1) / 2) % step; i < rows; i += step) ci.push(i);
  for (let j = Math.floor((cols - 1) / 2) % step; j < cols; j += step) cj.push(j);
  for (const i of ci) for (const j of cj) mags.push(Math.hypot(m.fx[i * cols + j], m.fy[i * cols + j]));
  const ref = percentile(Float32Array.from(mags).sort(), 0.9), longest = ARROW_FRACTION * step * MAP_SCALE;
  ctx.strokeStyle = "#fff"; ctx.lineWidth = 1; ctx.beginPath();
  for (const i of ci) for (const j of cj) {
    const fx = m.fx[i * cols + j], fy = m.fy[i * cols + j], mag = Math.hypot(fx, fy);
    if (!(mag > 0) || !(ref > 0)) continue;
    const len = longest * Math.min(1, mag / ref);
    if (len < 2) continue;
    const x0 = (j + 0.5) * MAP_SCALE, y0 = (rows - 1 - i + 0.5) * MAP_SCALE;
    const ux = fx / mag, uy = -fy / mag, x1 = x0 + ux * len, y1 = y0 + uy * len, h = Math.min(5, len * 0.4);
    ctx.moveTo(x0, y0); ctx.lineTo(x1, y1);
    ctx.moveTo(x1, y1); ctx.lineTo(x1 - h * (ux * 0.8 - uy * 0.5), y1 - h * (uy * 0.8 + ux * 0.5));
    ctx.moveTo(x1, y1); ctx.lineTo(x1 - h * (ux * 0.8 + uy * 0.5), y1 - h * (uy * 0.8 - ux * 0.5));
  }
  ctx.stroke();
  // the robots and the ball, as the world has them now
  const w = s && s.world;
  if (w) {
    for (const r of w.robots) {
      ctx.beginPath(); ctx.arc(px(r.x), py(r.y), 0.1 / m.resolution * MAP_SCALE, 0, 2 * Math.PI);
      ctx.strokeStyle = r.ghost ? "#999" : (r.team === "yellow" ? "#f2c500" : "#2f8cff");
      ctx.lineWidth = r.id === m.robot ? 3 : 2; ctx.stroke();
    }
    ctx.beginPath(); ctx.arc(px(w.ball.x), py(w.ball.y), 0.025 / m.resolution * MAP_SCALE, 0, 2 * Math.PI);
    ctx.fillStyle = "#ff3b30"; ctx.fill();
  }
  // the colour bar
  const bar = $("map-scale"), b = bar.getContext("2d");
  for (let k = 0; k < bar.width; k++) {
    const [r, g, bl] = LUT[Math.round(k / (bar.width - 1) * 255)];
    b.fillStyle = `rgb(${r},${g},${bl})`; b.fillRect(k, 0, 1, bar.height);
  }
  setText($("map-lo"), lo.toFixed(2)); setText($("map-hi"), hi.toFixed(2));
  setText($("map-note"), `${cols}x${rows} cells of ${Math.round(m.resolution * 100)} cm`);
  Object.assign(c.dataset, {robot: m.robot, state: m.state, rows, cols, cells: m.cells, lo, hi, x0: m.x0, y0: m.y0,
                            resolution: m.resolution, n: Number(c.dataset.n || 0) + 1});
}

// ---------------------------------------------------------------- the e-stop

async function estop(robot, engage) {
  if (view.estopBusy[robot]) return;
  view.estopBusy[robot] = true;
  try {
    const r = await fetch("/api/estop", {method: "POST", headers: {"Content-Type": "application/json"},
                                         body: JSON.stringify({robot, engage})});
    const out = await r.json();
    setText($("message"), r.ok ? "" : `e-stop: ${out.error}`);
    if (r.ok && view.state) { view.state.estops = out.estops; drawGateways(view.state); }
  } catch (e) {
    setText($("message"), `e-stop: the dashboard did not answer (${e})`);
  } finally {
    view.estopBusy[robot] = false;
  }
}

// ---------------------------------------------------------------- the socket

function onState(s) {
  view.state = s;
  const key = JSON.stringify(s.pitch);
  if (key !== view.pitchKey) { buildPitch(s.pitch); view.pitchKey = key; }
  drawWorld(s);
  const now = performance.now();
  if (now - view.lastTables >= 1000 / TABLE_HZ) {
    view.lastTables = now;
    setText($("ns"), s.namespace);
    drawReferee(s); drawStrategies(s); drawGateways(s); drawServices(s); drawFeedAge(s); mapRobots(s);
  }
  document.body.dataset.states = Number(document.body.dataset.states || 0) + 1;
}

function onFeed(buf) {
  const url = URL.createObjectURL(new Blob([new Uint8Array(buf, 1)], {type: "image/jpeg"}));
  const img = $("feed"), old = view.feedUrl;
  img.onload = () => { if (old) URL.revokeObjectURL(old); img.dataset.n = Number(img.dataset.n) + 1; };
  view.feedUrl = url;
  img.src = url;
}

function connect() {
  const ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`);
  ws.binaryType = "arraybuffer";
  view.ws = ws;
  ws.onopen = () => {
    $("conn").className = "ok"; setText($("conn"), "live");
    document.body.classList.remove("offline");
    ws.send(JSON.stringify({fieldmap: view.mapRobot}));
  };
  ws.onmessage = (ev) => {
    if (typeof ev.data === "string") { onState(JSON.parse(ev.data)); return; }
    const kind = String.fromCharCode(new Uint8Array(ev.data, 0, 1)[0]);
    if (kind === "F") onFeed(ev.data);
    else if (kind === "M") { const m = decodeMap(ev.data); if (m.robot === view.mapRobot) { view.map = m; drawMap(); } }
  };
  ws.onclose = () => {
    $("conn").className = ""; setText($("conn"), "dashboard unreachable: reconnecting");
    document.body.classList.add("offline");
    setTimeout(connect, 1000);
  };
}

window.venusDashboard = {colourOf, mapScale, view}; // for tests and the curious
$("fieldmap").dataset.robot = view.mapRobot;
connect();
