// sitstand designer: every input change re-solves the rise (in the server's solver
// worker, warm from the current rise) and redraws it. No build step, no CDN: Plotly.js
// is served by the designer from the installed plotly package.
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
  { group: "Device", key: "device.ground_x_m", label: "Ground point", unit: "m", min: 0.05, max: 0.6, step: 0.005, device: true },
  { group: "Device", key: "device.force_max_N", label: "Force cap", unit: "N", min: 50, max: 1500, step: 10, device: true, rebuild: true },
  { group: "Task", key: "duration_s", label: "Duration", unit: "s", min: 1.0, max: 4.0, step: 0.05 },
  { group: "Task", key: "capacity", label: "Within strength", type: "checkbox", rebuild: true },
  { group: "Task", key: "goal", label: "Design goal", type: "select", options: ["min-effort", "no-joint-higher", "within-capacity"], device: true },
  { group: "Task", key: "starts", label: "Cold starts", unit: "", min: 1, max: 8, step: 1, rebuild: true },
];

const state = {
  request: null, seq: 0, drawnSeq: 0, lastValid: null, last: null, socket: null,
  sentAt: {}, timings: [], phases: [], frame: 0, playing: false, errors: [],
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
    + "is chosen by the optimiser with the motion; the lock length is the device's length at standing.";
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
      known.title = "given (else unknown: the strength model's 18-25 group)";
      known.addEventListener("change", () => { input.disabled = !known.checked; const v = known.checked ? +input.value : undefined; show(v); changed(c.key, v); });
      input.disabled = !known.checked;
      row.appendChild(input); row.appendChild(out); row.appendChild(known);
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

const AXIS = { zeroline: false, automargin: true };
const LAYOUT = { margin: { l: 50, r: 50, t: 30, b: 35 }, showlegend: true, legend: { orientation: "h", y: -0.18 }, uirevision: "keep" };
const PLOT_OPTIONS = { displaylogo: false, responsive: true };

function draw(result, greyed) {
  document.getElementById("views").classList.toggle("greyed", greyed);
  if (!greyed) showVerdict(result.verdict, true);
  drawFigure(result);
  drawTorques(result);
  drawDevice(result);
  drawFeet(result);
  const s = result.summary;
  document.getElementById("footer").textContent =
    `${s.scenario}: ${s.subject.mass_kg} kg, ${s.subject.height_m} m, ${s.subject.sex}; ` +
    `duration ${s.duration_s.toFixed(2)} s; effort ${s.dynamic_effort_human_joints.toFixed(0)} N²m²s` +
    (s.design && s.design.free_length_m ? `; spring free length ${s.design.free_length_m.toFixed(3)} m (chosen)` : "") +
    (s.device_length_m ? `; lock (standing) length ${result.trajectory.device_length_m.slice(-1)[0].toFixed(3)} m` : "") +
    ` · sitstand ${CONFIG.version}`;
}

function figureTraces(result, k) {
  const f = result.figure;
  const p = (name) => f[name] ? f[name][k] : null;
  const body = [p("ankle"), p("knee"), p("hip"), p("shoulder")];
  const c = p("head_centre"), r = f.head_radius;
  const head = Array.from({ length: 25 }, (_, i) => [c[0] + r * Math.cos(i * Math.PI / 12), c[1] + r * Math.sin(i * Math.PI / 12)]);
  const arrow = (at, force) => at && force ? [at, [at[0] + force[0] * f.arrow_m_per_N, at[1] + force[1] * f.arrow_m_per_N]] : [];
  const device = f.tip ? [p("shoulder"), p("tip")] : [];
  const xy = (pts) => ({ x: pts.map((q) => q[0]), y: pts.map((q) => q[1]) });
  return [xy(body), xy(head), xy(device), xy(p("com") && p("com")[0] !== null ? [p("com")] : []),
          xy(arrow(p("feet_point"), p("feet_force"))), xy(arrow(p("tip"), p("tip_force")))];
}

function drawFigure(result) {
  const f = result.figure;
  const k = Math.min(state.frame, f.time_s.length - 1);
  const [body, head, device, com, feet, tip] = figureTraces(result, k);
  const traces = [
    { ...body, name: "body", mode: "lines+markers", line: { color: "#333", width: 5 }, marker: { size: 7 } },
    { ...head, name: "head", mode: "lines", fill: "toself", line: { color: "#333" }, showlegend: false },
    { ...device, name: "device", mode: "lines", line: { color: "#c60", width: 4 } },
    { ...com, name: "CoM", mode: "markers", marker: { size: 10, color: "#06c", symbol: "circle-x" } },
    { ...feet, name: "feet force", mode: "lines+markers", line: { color: "#2a2", width: 3 }, marker: { symbol: "arrow", angleref: "previous", size: 12 } },
    { ...tip, name: "tip force", mode: "lines+markers", line: { color: "#a2a", width: 3 }, marker: { symbol: "arrow", angleref: "previous", size: 12 } },
  ];
  const [x0, x1, y0, y1] = f.bounds;
  const shapes = [
    { type: "line", x0, x1, y0: 0, y1: 0, line: { color: "#888" } },
    { type: "rect", x0: f.foot[0], x1: f.foot[1], y0: -0.02, y1: 0.0, fillcolor: "#bbb", line: { width: 0 } },
    { type: "rect", x0: Math.min(...f.seat_x), x1: Math.max(...f.seat_x), y0: f.seat_height - 0.03, y1: f.seat_height, fillcolor: "#a98", line: { width: 0 } },
    { type: "line", x0: Math.min(...f.seat_x), x1: Math.min(...f.seat_x), y0: 0, y1: f.seat_height, line: { color: "#a98", width: 3 } },
  ];
  Plotly.react("plot-figure", traces, {
    ...LAYOUT, title: { text: `the rise at t = ${f.time_s[k].toFixed(2)} s`, font: { size: 13 } },
    xaxis: { ...AXIS, range: [x0, x1], title: { text: "x (m)" } },
    yaxis: { ...AXIS, range: [y0, y1], scaleanchor: "x", title: { text: "y (m)" } }, shapes,
  }, PLOT_OPTIONS);
  document.getElementById("time").max = f.time_s.length - 1;
  document.getElementById("time-label").textContent = `${f.time_s[k].toFixed(2)} s`;
}

function showFrame(k) {
  const result = document.getElementById("views").classList.contains("greyed") ? state.lastValid : state.last;
  if (!result) return;
  state.frame = k;
  const traces = figureTraces(result, Math.min(k, result.figure.time_s.length - 1));
  Plotly.restyle("plot-figure", { x: traces.map((t) => t.x), y: traces.map((t) => t.y) }, [0, 1, 2, 3, 4, 5]);
  document.getElementById("time").value = k;
  document.getElementById("time-label").textContent = `${result.figure.time_s[k].toFixed(2)} s`;
}

function drawTorques(result) {
  const t = result.trajectory.time_s;
  const traces = [];
  const n = JOINTS.length;
  const layout = { ...LAYOUT, title: { text: "joint torques (N·m): with device, unaided (dashed), strength band", font: { size: 13 } },
                   xaxis: { ...AXIS, anchor: "y3", title: { text: "time (s)" } } };
  JOINTS.forEach((j, i) => {
    const axis = i === 0 ? "" : String(i + 1);
    const cap = result.capacity[j];
    const common = { xaxis: "x", yaxis: "y" + axis };
    traces.push({ ...common, x: t, y: cap.upper, mode: "lines", line: { width: 0 }, showlegend: false, hoverinfo: "skip" });
    traces.push({ ...common, x: t, y: cap.lower, mode: "lines", line: { width: 0 }, fill: "tonexty", fillcolor: "rgba(120,120,120,0.15)", name: "strength", showlegend: i === 0, hoverinfo: "skip" });
    const own = result.trajectory[`${j}_tau_Nm`];
    if (own) traces.push({ ...common, x: t, y: own, mode: "lines", name: j, line: { color: COLOURS[j], width: 2 } });
    if (result.unaided) traces.push({ ...common, x: result.unaided.trajectory.time_s, y: result.unaided.trajectory[`${j}_tau_Nm`], mode: "lines", name: `${j} unaided`, line: { color: COLOURS[j], dash: "dash", width: 1.5 } });
    const peak = Math.max(1, ...(own || []).map(Math.abs), ...(result.unaided ? result.unaided.trajectory[`${j}_tau_Nm`].map(Math.abs) : []));
    const top = 1 - i / n, bottom = 1 - (i + 1) / n + 0.06;
    layout["yaxis" + axis] = { ...AXIS, title: { text: j }, range: [-1.3 * peak, 1.3 * peak], domain: [bottom, top] };
  });
  Plotly.react("plot-torques", traces, layout, PLOT_OPTIONS);
}

function drawDevice(result) {
  const tr = result.trajectory;
  const el = document.getElementById("plot-device");
  if (!tr.device_force_N) {
    Plotly.react(el, [], { ...LAYOUT, title: { text: "no device in this rise", font: { size: 13 } }, xaxis: AXIS, yaxis: AXIS }, PLOT_OPTIONS);
    el.dataset.peak = "";
    return;
  }
  const traces = [
    { x: tr.time_s, y: tr.device_force_N, name: "device force (N)", mode: "lines", line: { color: "#c60", width: 2 } },
    { x: tr.time_s, y: tr.device_length_m, name: "device length (m)", yaxis: "y2", mode: "lines", line: { color: "#555", dash: "dot" } },
  ];
  Plotly.react(el, traces, {
    ...LAYOUT, title: { text: "device force and length", font: { size: 13 } },
    xaxis: { ...AXIS, title: { text: "time (s)" } }, yaxis: { ...AXIS, title: { text: "N" }, rangemode: "tozero" },
    yaxis2: { ...AXIS, title: { text: "m" }, overlaying: "y", side: "right" },
  }, PLOT_OPTIONS);
  el.dataset.peak = String(Math.max(...tr.device_force_N));
}

function drawFeet(result) {
  const tr = result.trajectory;
  const s = result.summary;
  const traces = [
    { x: tr.time_s, y: tr.feet_grf_y_N, name: "feet vertical (N)", mode: "lines", line: { color: "#2a2", width: 2 } },
    { x: tr.time_s, y: tr.feet_grf_x_N, name: "feet horizontal (N)", mode: "lines", line: { color: "#8c8", width: 1.5 } },
    { x: tr.time_s, y: tr.cop_x_m, name: "CoP x (m)", yaxis: "y2", mode: "lines", line: { color: "#06c", width: 2 } },
  ];
  const heel = s.cop_x_window_m.min, toe = s.cop_x_window_m.max;
  Plotly.react("plot-feet", traces, {
    ...LAYOUT, title: { text: "feet: ground force and centre of pressure in the foot band", font: { size: 13 } },
    xaxis: { ...AXIS, title: { text: "time (s)" } }, yaxis: { ...AXIS, title: { text: "N" } },
    yaxis2: { ...AXIS, title: { text: "CoP (m from ankle)" }, overlaying: "y", side: "right", range: [heel - 0.05, toe + 0.05] },
    shapes: [{ type: "rect", xref: "paper", x0: 0, x1: 1, yref: "y2", y0: heel, y1: toe, fillcolor: "rgba(0,100,200,0.08)", line: { width: 0 } }],
  }, PLOT_OPTIONS);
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
  const ids = ["plot-figure", "plot-torques", "plot-device", "plot-feet"];
  const images = await Promise.all(ids.map(async (id) => {
    const el = document.getElementById(id);
    const url = await Plotly.toImage(el, { format: "png", width: el.clientWidth, height: el.clientHeight });
    const img = new Image(); img.src = url; await img.decode(); return img;
  }));
  const lines = Array.from(document.querySelectorAll("#verdict p")).map((p) => p.textContent);
  const w = Math.max(images[0].width, images[2].width) + Math.max(images[1].width, images[3].width);
  const top = 20 + 18 * lines.length;
  const h = top + Math.max(images[0].height, images[1].height) + Math.max(images[2].height, images[3].height);
  const canvas = document.createElement("canvas"); canvas.width = w; canvas.height = h;
  const g = canvas.getContext("2d");
  g.fillStyle = "#fff"; g.fillRect(0, 0, w, h);
  g.fillStyle = "#222"; g.font = "14px sans-serif";
  lines.forEach((line, i) => g.fillText(line, 10, 18 + 18 * i));
  g.drawImage(images[0], 0, top); g.drawImage(images[1], images[0].width, top);
  const row2 = top + Math.max(images[0].height, images[1].height);
  g.drawImage(images[2], 0, row2); g.drawImage(images[3], images[2].width, row2);
  const blob = await new Promise((resolve) => canvas.toBlob(resolve, "image/png"));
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
