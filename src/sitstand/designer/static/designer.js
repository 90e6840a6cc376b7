// sitstand designer: every input change re-solves the rise (in the server's solver
// worker, warm from the current rise) and redraws it. No build step, no CDN: uPlot is
// vendored in static/vendor/ and served by the designer.
"use strict";

const CONFIG = JSON.parse(document.getElementById("config").textContent);
const JOINTS = ["ankle", "knee", "hip"];
const COLOURS = { ankle: "#1b9e77", knee: "#d95f02", hip: "#7570b3" };

// Inputs: the request key (dotted), its label, unit and range. "rebuild": changing it
// changes the problem's structure, so the first solve after it builds a new problem.
const CONTROLS = [
  { group: "Person", key: "subject.mass_kg", label: "Body mass", unit: "kg", min: 30, max: 180, step: 0.5 },
  { group: "Person", key: "subject.height_m", label: "Stature", unit: "m", min: 1.2, max: 2.2, step: 0.01 },
  { group: "Person", key: "subject.sex", label: "Sex", type: "select", options: ["male", "female"] },
  { group: "Person", key: "subject.age_years", label: "Age", unit: "y", min: 18, max: 100, step: 1, optional: true },
  { group: "Strength (× model)", key: "strength.ankle", label: "Ankle", unit: "", min: 0.05, max: 1.5, step: 0.01 },
  { group: "Strength (× model)", key: "strength.knee", label: "Knee", unit: "", min: 0.05, max: 1.5, step: 0.01 },
  { group: "Strength (× model)", key: "strength.hip", label: "Hip", unit: "", min: 0.05, max: 1.5, step: 0.01 },
  { group: "Device", key: "device.on", label: "Device on", type: "checkbox", device: true },
  { group: "Device", key: "device.stiffness_N_m", label: "Stiffness", unit: "N/m", min: 0, max: 4000, step: 10, spring: true },
  { group: "Device", key: "device.free_length_m", label: "Free length", unit: "m", min: 0.8, max: 2.0, step: 0.005, spring: true, optional: true,
    unknown: "given (else chosen by the optimiser with the motion)" },
  { group: "Device", key: "device.ground_x_m", label: "Ground point", unit: "m", min: 0.05, max: 0.6, step: 0.005, device: true },
  { group: "Device", key: "device.force_max_N", label: "Force cap", unit: "N", min: 50, max: 1500, step: 10, device: true, rebuild: true },
  { group: "Task", key: "duration_s", label: "Duration", unit: "s", min: 1.0, max: 4.0, step: 0.05 },
  { group: "Task", key: "capacity", label: "Within strength", type: "checkbox", rebuild: true },
  { group: "Task", key: "goal", label: "Design goal", type: "select", options: ["min-effort", "no-joint-higher", "within-capacity"], device: true },
  { group: "Task", key: "starts", label: "Cold starts", unit: "", min: 1, max: 8, step: 1, rebuild: true },
];

const state = {
  request: null, seq: 0, drawnSeq: 0, lastValid: null, last: null, socket: null,
  sentAt: {}, timings: [], phases: [], lastShown: null, frame: 0, playing: false, errors: [],
};
window.designer = state; // for tests and the curious

function get(obj, key) { return key.split(".").reduce((o, k) => (o == null ? undefined : o[k]), obj); }
function set(obj, key, value) {
  const parts = key.split("."); let o = obj;
  for (const p of parts.slice(0, -1)) { if (typeof o[p] !== "object" || o[p] === null) o[p] = {}; o = o[p]; }
  if (value === undefined) delete o[parts[parts.length - 1]]; else o[parts[parts.length - 1]] = value;
}

// --- state in the URL --------------------------------------------------------------------

function fromHash() {
  const m = location.hash.match(/^#s=(.+)$/);
  if (!m) return null;
  try { return JSON.parse(decodeURIComponent(m[1])); } catch (e) { return null; }
}
function toHash() { history.replaceState(null, "", "#s=" + encodeURIComponent(JSON.stringify(state.request))); }

// --- inputs ------------------------------------------------------------------------------

function buildControls() {
  const base = CONFIG.bases[state.request.scenario];
  const form = document.getElementById("controls");
  form.textContent = "";
  const groups = {};
  for (const c of CONTROLS) {
    if (c.device && !base.device_force) continue;
    if (c.spring && base.device_force !== "spring") continue;
    if (!groups[c.group]) {
      const fs = document.createElement("fieldset");
      const lg = document.createElement("legend"); lg.textContent = c.group; fs.appendChild(lg);
      form.appendChild(fs); groups[c.group] = fs;
    }
    groups[c.group].appendChild(control(c));
  }
  const note = document.createElement("p"); note.className = "note";
  note.textContent = "⟳: a new problem is built on change (seconds). The spring's free length "
    + "is chosen by the optimiser with the motion unless given (ticking it builds once; then it "
    + "re-solves like the stiffness); the lock length is the device's length at standing.";
  form.appendChild(note);
}

function control(c) {
  const row = document.createElement("div");
  row.className = "control" + (c.rebuild ? " rebuild" : "");
  const id = "in-" + c.key.replace(/\./g, "-");
  const label = document.createElement("label"); label.htmlFor = id; label.textContent = c.label;
  row.appendChild(label);
  const value = get(state.request, c.key);
  let input;
  const out = document.createElement("output");
  if (c.type === "select") {
    input = document.createElement("select");
    for (const o of c.options) { const opt = document.createElement("option"); opt.value = opt.textContent = o; input.appendChild(opt); }
    input.value = value === undefined ? c.options[0] : value;
    input.addEventListener("change", () => changed(c.key, input.value));
  } else if (c.type === "checkbox") {
    input = document.createElement("input"); input.type = "checkbox"; input.checked = !!value;
    input.addEventListener("change", () => changed(c.key, input.checked));
  } else {
    input = document.createElement("input"); input.type = "range";
    input.min = c.min; input.max = c.max; input.step = c.step;
    const show = (v) => { out.textContent = v === undefined ? "—" : `${(+v).toFixed(c.step < 0.01 ? 3 : c.step < 1 ? 2 : 0)} ${c.unit}`; };
    input.value = value === undefined ? (c.min + c.max) / 2 : value;
    show(value);
    input.addEventListener("input", () => { show(input.value); changed(c.key, +input.value); });
    if (c.optional) {
      const known = document.createElement("input"); known.type = "checkbox"; known.checked = value !== undefined;
      known.title = c.unknown || "given (else unknown: the strength model's 18-25 group)";
      known.addEventListener("change", () => { input.disabled = !known.checked; const v = known.checked ? +input.value : undefined; show(v); changed(c.key, v); });
      input.disabled = !known.checked;
      label.prepend(known); // the tick box before the name: the row keeps its three cells
      row.appendChild(input); row.appendChild(out);
      input.id = id; input.dataset.key = c.key;
      return row;
    }
  }
  input.id = id; input.dataset.key = c.key;
  row.appendChild(input); row.appendChild(out);
  return row;
}

function changed(key, value) {
  set(state.request, key, value);
  toHash();
  send();
}

// --- the channel -------------------------------------------------------------------------

function connect() {
  const ws = new WebSocket(`ws://${location.host}/api/ws?token=${encodeURIComponent(CONFIG.token)}`);
  state.socket = ws;
  ws.onopen = () => send();
  ws.onmessage = (event) => receive(JSON.parse(event.data));
  ws.onclose = () => { state.socket = null; setStatus("error", "connection to the designer lost; retrying…"); setTimeout(connect, 1000); };
}

function send() {
  const ws = state.socket;
  if (!ws || ws.readyState !== WebSocket.OPEN) return;
  state.seq += 1;
  state.sentAt[state.seq] = performance.now();
  ws.send(JSON.stringify({ seq: state.seq, request: state.request }));
  setStatus("solving", "solving…");
}

function receive(message) {
  const arrived = performance.now();
  const seq = message.seq;
  if (message.superseded) { delete state.sentAt[seq]; return; }
  if (seq < state.drawnSeq) return; // an older answer than the one shown
  if (message.error) {
    state.errors.push(message.error);
    if (seq === state.seq || seq === 0) { setStatus("error", message.error); showStale(); }
    return;
  }
  const result = message.result;
  state.drawnSeq = seq;
  state.last = result;
  if (result.valid) {
    state.lastValid = result;
    draw(result, false);
    const s = result.solve;
    setStatus(seq === state.seq ? "solved" : "solving",
      `${result.status} — ${s.method} solve ${(1000 * s.solve_s).toFixed(0)} ms` +
      (s.build_s > 0.05 ? `, build ${s.build_s.toFixed(1)} s` : "") + (seq === state.seq ? "" : " (newer change solving…)"));
  } else {
    setStatus("invalid", `${result.status}: the last valid rise is shown greyed`);
    showVerdict(result.verdict, false);
    showStale();
  }
  const t0 = state.sentAt[seq];
  if (t0 !== undefined) {
    const now = performance.now();
    state.timings.push(now - t0); // the change sent to its figures drawn, ms
    state.phases.push({ answer: arrived - t0, draw: now - arrived });
    delete state.sentAt[seq];
  }
  document.body.dataset.drawnSeq = String(seq);
}

function setStatus(kind, text) {
  const el = document.getElementById("status");
  el.dataset.status = kind; el.textContent = text;
  document.body.dataset.state = kind;
}

function showStale() {
  document.getElementById("views").classList.add("greyed");
  if (state.lastValid) draw(state.lastValid, true);
}

function showVerdict(lines, valid) {
  const el = document.getElementById("verdict");
  el.textContent = "";
  for (const line of lines) { const p = document.createElement("p"); p.textContent = line; el.appendChild(p); }
  el.dataset.verdict = valid ? "valid" : "invalid";
}

// --- drawing -----------------------------------------------------------------------------
// uPlot (vendored, MIT: static/vendor/uPlot.LICENSE.txt) draws the time series on canvas,
// a few milliseconds a redraw; the stick figure is drawn on a canvas of its own.

const charts = {}; // id -> {plot, shape}: a chart is rebuilt only when its series change
const ranges = {}; // id -> what its range function reads (set before each setData)

function chart(id, shape, makeOpts, data) {
  const el = document.getElementById(id);
  // the chart's canvas (axes included; its legend goes below it): data-height px high
  const width = el.clientWidth || 600, height = +(el.dataset.height || 200);
  const kept = charts[id];
  if (kept && kept.shape === shape) {
    kept.plot.setData(data);
    if (kept.plot.width !== width || kept.plot.height !== height) kept.plot.setSize({ width, height });
    return kept.plot;
  }
  if (kept) kept.plot.destroy();
  el.textContent = "";
  const opts = makeOpts();
  const hooks = { draw: [timeCursor] };
  const plot = new uPlot({ width, height, legend: { show: true, live: false }, cursor: { sync: { key: "t" } }, hooks, ...opts }, data, el);
  charts[id] = { plot, shape };
  return plot;
}

function timeCursor(u) {
  // the stick figure's instant, as a vertical line on every chart
  const shown = state.lastShown;
  if (!shown) return;
  const times = shown.figure.time_s;
  const x = Math.round(u.valToPos(times[Math.min(state.frame, times.length - 1)], "x", true));
  const g = u.ctx;
  g.save(); g.strokeStyle = "rgba(0,0,0,0.35)"; g.lineWidth = 1; g.setLineDash([3, 3]);
  g.beginPath(); g.moveTo(x, u.bbox.top); g.lineTo(x, u.bbox.top + u.bbox.height); g.stroke(); g.restore();
}

function draw(result, greyed) {
  state.lastShown = result;
  document.getElementById("views").classList.toggle("greyed", greyed);
  if (!greyed) showVerdict(result.verdict, true);
  drawFigure(result);
  drawTorques(result);
  drawDevice(result);
  drawFeet(result);
  const s = result.summary, tr = result.trajectory;
  document.getElementById("footer").textContent =
    `${s.scenario}: ${s.subject.mass_kg} kg, ${s.subject.height_m} m, ${s.subject.sex}; ` +
    `duration ${s.duration_s.toFixed(2)} s; effort ${s.dynamic_effort_human_joints.toFixed(0)} N²m²s` +
    (s.design && s.design.free_length_m ? `; spring free length ${s.design.free_length_m.toFixed(3)} m (chosen)` : "") +
    (tr.device_force_N ? `; preload at seat-off ${tr.device_force_N[0].toFixed(0)} N` : "") +
    (tr.device_length_m ? `; lock (standing) length ${tr.device_length_m[tr.device_length_m.length - 1].toFixed(3)} m` : "") +
    ` · sitstand ${CONFIG.version}`;
}

function drawFigure(result) {
  const f = result.figure;
  const k = Math.min(state.frame, f.time_s.length - 1);
  document.getElementById("time").max = f.time_s.length - 1;
  document.getElementById("time-label").textContent = `${f.time_s[k].toFixed(2)} s`;
  const canvas = document.getElementById("figure");
  const box = canvas.parentElement;
  const ratio = window.devicePixelRatio || 1;
  const W = box.clientWidth, H = box.clientHeight;
  if (canvas.width !== Math.round(W * ratio) || canvas.height !== Math.round(H * ratio)) {
    canvas.width = Math.round(W * ratio); canvas.height = Math.round(H * ratio);
    canvas.style.width = W + "px"; canvas.style.height = H + "px";
  }
  const g = canvas.getContext("2d");
  g.setTransform(ratio, 0, 0, ratio, 0, 0);
  g.clearRect(0, 0, W, H);
  const [x0, x1, y0, y1] = f.bounds;
  const top = 24, s = Math.min(W / (x1 - x0), (H - top) / (y1 - y0));
  const ox = (W - s * (x1 - x0)) / 2, oy = H - (H - top - s * (y1 - y0)) / 2;
  const X = (x) => ox + (x - x0) * s, Y = (y) => oy - (y - y0) * s;
  const line = (pts, colour, width) => {
    g.strokeStyle = colour; g.lineWidth = width; g.beginPath();
    pts.forEach((q, i) => (i ? g.lineTo(X(q[0]), Y(q[1])) : g.moveTo(X(q[0]), Y(q[1])))); g.stroke();
  };
  const arrow = (at, force, colour) => {
    if (!at || !force) return;
    const to = [at[0] + force[0] * f.arrow_m_per_N, at[1] + force[1] * f.arrow_m_per_N];
    line([at, to], colour, 3);
    const a = Math.atan2(-(to[1] - at[1]), to[0] - at[0]), h = 9;
    g.fillStyle = colour; g.beginPath(); g.moveTo(X(to[0]), Y(to[1]));
    g.lineTo(X(to[0]) - h * Math.cos(a - 0.4), Y(to[1]) - h * Math.sin(a - 0.4));
    g.lineTo(X(to[0]) - h * Math.cos(a + 0.4), Y(to[1]) - h * Math.sin(a + 0.4)); g.fill();
  };
  line([[x0, 0], [x1, 0]], "#999", 1); // the floor
  g.fillStyle = "#bbb"; g.fillRect(X(f.foot[0]), Y(0), (f.foot[1] - f.foot[0]) * s, 5); // the foot
  const seat = [Math.min(...f.seat_x), Math.max(...f.seat_x)];
  g.fillStyle = "#a98"; g.fillRect(X(seat[0]), Y(f.seat_height), (seat[1] - seat[0]) * s, 6); // the chair
  line([[seat[1], 0], [seat[1], f.seat_height]], "#a98", 3);
  const p = (name) => (f[name] ? f[name][k] : null);
  if (f.tip) line([p("shoulder"), p("tip")], "#c60", 5);
  line([p("ankle"), p("knee"), p("hip"), p("shoulder")], "#333", 6);
  g.fillStyle = "#333";
  for (const j of ["ankle", "knee", "hip", "shoulder"]) { g.beginPath(); g.arc(X(p(j)[0]), Y(p(j)[1]), 4, 0, 2 * Math.PI); g.fill(); }
  g.beginPath(); g.arc(X(p("head_centre")[0]), Y(p("head_centre")[1]), f.head_radius * s, 0, 2 * Math.PI); g.fill();
  const com = p("com");
  if (com && com[0] !== null) {
    g.strokeStyle = "#06c"; g.lineWidth = 2; g.beginPath(); g.arc(X(com[0]), Y(com[1]), 6, 0, 2 * Math.PI); g.stroke();
    line([[com[0], com[1] - 8 / s], [com[0], com[1] + 8 / s]], "#06c", 1.5);
    line([[com[0] - 8 / s, com[1]], [com[0] + 8 / s, com[1]]], "#06c", 1.5);
  }
  arrow(p("feet_point"), p("feet_force"), "#2a2");
  if (f.tip) arrow(p("tip"), p("tip_force"), "#a2a");
  g.fillStyle = "#222"; g.font = "13px sans-serif";
  g.fillText(`the rise at t = ${f.time_s[k].toFixed(2)} s`, 8, 16);
  g.font = "11px sans-serif";
  const legend = [["#333", "body"], ["#c60", "device"], ["#06c", "CoM"], ["#2a2", "feet force"], ["#a2a", "tip force"]];
  legend.forEach(([c, label], i) => { g.fillStyle = c; g.fillRect(W - 92, 10 + 15 * i, 12, 4); g.fillStyle = "#444"; g.fillText(label, W - 76, 15 + 15 * i); });
}

function showFrame(k) {
  const result = document.getElementById("views").classList.contains("greyed") ? state.lastValid : state.last;
  if (!result) return;
  state.frame = Math.min(k, result.figure.time_s.length - 1);
  drawFigure(result);
  for (const c of Object.values(charts)) c.plot.redraw(false, false);
  document.getElementById("time").value = state.frame;
}

function drawTorques(result) {
  const tr = result.trajectory;
  const t = tr.time_s;
  const unaided = result.unaided && result.unaided.trajectory.time_s.length === t.length ? result.unaided.trajectory : null;
  for (const j of JOINTS) {
    const own = tr[`${j}_tau_Nm`] || t.map(() => 0);
    const data = [t, result.capacity[j].upper, result.capacity[j].lower, own];
    if (unaided) data.push(unaided[`${j}_tau_Nm`]);
    const peak = Math.max(1, ...own.map(Math.abs), ...(unaided ? unaided[`${j}_tau_Nm`].map(Math.abs) : []));
    const id = `plot-${j}`;
    ranges[id] = 1.3 * peak; // the torque and both ways of the strength band, N·m
    chart(id, unaided ? "aided" : "alone", () => ({
      title: `${j} torque (N·m); grey: the person's strength`,
      scales: { x: { time: false }, y: { range: () => [-ranges[id], ranges[id]] } },
      series: [
        { label: "t (s)" },
        { label: "strength +", stroke: "rgba(0,0,0,0)", width: 0, points: { show: false } },
        { label: "strength −", stroke: "rgba(0,0,0,0)", width: 0, points: { show: false } },
        { label: unaided ? "with device" : j, stroke: COLOURS[j], width: 2, points: { show: false } },
        ...(unaided ? [{ label: "unaided", stroke: COLOURS[j], width: 1.5, dash: [6, 4], points: { show: false } }] : []),
      ],
      bands: [{ series: [1, 2], fill: "rgba(120,120,120,0.16)" }],
      axes: [{}, { size: 55 }],
    }), data);
  }
}

function drawDevice(result) {
  const tr = result.trajectory;
  const el = document.getElementById("plot-device");
  if (!tr.device_force_N) {
    if (charts["plot-device"]) { charts["plot-device"].plot.destroy(); delete charts["plot-device"]; }
    el.textContent = "no device in this rise";
    el.dataset.peak = "";
    return;
  }
  chart("plot-device", "device", () => ({
    title: "device force (N) and length (m)",
    scales: { x: { time: false }, y: { range: (u, min, max) => [0, Math.max(10, max * 1.1)] }, m: {} },
    series: [
      { label: "t (s)" },
      { label: "force (N)", stroke: "#c60", width: 2, scale: "y", points: { show: false } },
      { label: "length (m)", stroke: "#555", width: 1.5, dash: [2, 3], scale: "m", points: { show: false } },
    ],
    axes: [{}, { scale: "y", size: 50 }, { scale: "m", side: 1, grid: { show: false }, size: 50 }],
  }), [tr.time_s, tr.device_force_N, tr.device_length_m]);
  el.dataset.peak = String(Math.max(...tr.device_force_N));
}

function drawFeet(result) {
  const tr = result.trajectory, s = result.summary;
  const heel = s.cop_x_window_m.min, toe = s.cop_x_window_m.max;
  const t = tr.time_s;
  ranges["plot-feet"] = [heel - 0.05, toe + 0.05];
  chart("plot-feet", "feet", () => ({
    title: "feet: ground force (N), centre of pressure in the foot (m)",
    scales: { x: { time: false }, y: {}, m: { range: () => ranges["plot-feet"] } },
    series: [
      { label: "t (s)" },
      { label: "vertical (N)", stroke: "#2a2", width: 2, points: { show: false } },
      { label: "horizontal (N)", stroke: "#8c8", width: 1.5, points: { show: false } },
      { label: "CoP (m)", stroke: "#06c", width: 2, scale: "m", points: { show: false } },
      { label: "toe", stroke: "rgba(0,0,0,0)", width: 0, scale: "m", points: { show: false } },
      { label: "heel", stroke: "rgba(0,0,0,0)", width: 0, scale: "m", points: { show: false } },
    ],
    bands: [{ series: [4, 5], fill: "rgba(0,100,200,0.08)" }],
    axes: [{}, { size: 50 }, { scale: "m", side: 1, grid: { show: false }, size: 55 }],
  }), [t, tr.feet_grf_y_N, tr.feet_grf_x_N, tr.cop_x_m, t.map(() => toe), t.map(() => heel)]);
}

// --- exports -----------------------------------------------------------------------------

async function post(path) {
  const response = await fetch(path, {
    method: "POST", body: JSON.stringify(state.request),
    headers: { "Content-Type": "application/json", "X-Sitstand-Token": CONFIG.token },
  });
  if (!response.ok) {
    let text = `${response.status}`;
    try { text = (await response.json()).error || text; } catch (e) { /* not JSON */ }
    throw new Error(text);
  }
  return response.blob();
}

function download(blob, name) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob); a.download = name;
  document.body.appendChild(a); a.click(); a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}

async function exporting(button, work) {
  const old = button.textContent;
  button.disabled = true; button.textContent = "…";
  try { await work(); } catch (e) { setStatus("error", `export: ${e.message}`); }
  finally { button.disabled = false; button.textContent = old; }
}

async function exportPng() {
  // the stick figure and every chart's canvas, laid out as on the screen, the verdict on top
  const views = document.getElementById("views").getBoundingClientRect();
  const canvases = Array.from(document.querySelectorAll("#views canvas"));
  const lines = Array.from(document.querySelectorAll("#verdict p")).map((p) => p.textContent);
  const ratio = window.devicePixelRatio || 1;
  const top = 10 + 18 * lines.length;
  const out = document.createElement("canvas");
  out.width = Math.round(views.width * ratio); out.height = Math.round((views.height + top) * ratio);
  const g = out.getContext("2d");
  g.scale(ratio, ratio);
  g.fillStyle = "#fff"; g.fillRect(0, 0, views.width, views.height + top);
  g.fillStyle = "#222"; g.font = "13px sans-serif";
  lines.forEach((line, i) => g.fillText(line, 6, 16 + 18 * i));
  for (const c of canvases) {
    const r = c.getBoundingClientRect();
    if (r.width && r.height) g.drawImage(c, r.left - views.left, r.top - views.top + top, r.width, r.height);
  }
  for (const title of document.querySelectorAll("#views .u-title")) {
    const r = title.getBoundingClientRect();
    g.fillStyle = "#222"; g.font = "12px sans-serif"; g.fillText(title.textContent, r.left - views.left + 8, r.top - views.top + top + 13);
  }
  const blob = await new Promise((resolve) => out.toBlob(resolve, "image/png"));
  download(blob, `${state.request.scenario}-view.png`);
}

// --- start -------------------------------------------------------------------------------

function start() {
  const given = fromHash();
  const initial = given && CONFIG.bases[given.scenario] ? given : CONFIG.bases[CONFIG.initial].defaults;
  state.request = JSON.parse(JSON.stringify(initial));
  const select = document.getElementById("base");
  for (const name of Object.keys(CONFIG.bases).sort()) {
    const o = document.createElement("option"); o.value = o.textContent = name; select.appendChild(o);
  }
  select.value = state.request.scenario;
  select.addEventListener("change", () => {
    state.request = JSON.parse(JSON.stringify(CONFIG.bases[select.value].defaults));
    buildControls(); toHash(); send();
  });
  document.getElementById("controls").addEventListener("submit", (e) => e.preventDefault());
  buildControls();
  toHash();
  document.getElementById("time").addEventListener("input", (e) => { state.playing = false; showFrame(+e.target.value); });
  document.getElementById("play").addEventListener("click", () => {
    state.playing = !state.playing;
    const step = () => {
      if (!state.playing || !state.last) return;
      const n = state.last.figure.time_s.length;
      showFrame((state.frame + 2) % n);
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  });
  const exportName = () => state.request.scenario;
  document.getElementById("export-toml").addEventListener("click", (e) => exporting(e.target, async () => download(await post("/api/export/toml"), `${exportName()}.toml`)));
  document.getElementById("export-zip").addEventListener("click", (e) => exporting(e.target, async () => download(await post("/api/export/zip"), `${exportName()}.zip`)));
  document.getElementById("export-png").addEventListener("click", (e) => exporting(e.target, exportPng));
  document.getElementById("copy-link").addEventListener("click", () => {
    if (navigator.clipboard) navigator.clipboard.writeText(location.href).catch(() => {});
    setStatus(document.getElementById("status").dataset.status, "link copied: " + location.href.slice(0, 60) + "…");
  });
  connect();
}

start();
