// undulate serve: the page. Every number shown comes from the JSON API (docs/serve.md); this
// module keeps the controls, sends the model as `set` overrides (or the editor's TOML), and draws
// what comes back. A newer change supersedes the older request (same `session`), so dragging a
// slider never queues stale solves.

import { fitView, drawWorm, drawKymograph, drawTraces, drawHeatmap } from "./draw.js";

const SESSION = (globalThis.crypto && crypto.randomUUID) ? crypto.randomUUID()
  : `page-${Math.random().toString(36).slice(2)}-${Date.now()}`;

/** Slider range and step of each control key: [min, max, step]. The model's bounds are the
 *  server's; these only say how far a slider goes (the number box takes any value). */
const RANGES = {
  "coupling.gap": [0, 0.2, 0.001],
  "coupling.head_inhibition": [-1, 0, 0.005],
  "coupling.body_inhibition": [-0.5, 0.5, 0.005],
  "coupling.drive": [-0.05, 0.1, 0.001],
  "neurons.head.alpha": [0.3, 0.6, 0.001],
  "neurons.body.alpha": [0.3, 0.6, 0.001],
  "network.pairs": [1, 48, 1],
  "body.kappa": [0, 2, 0.01],
  "muscles.sigma": [0.5, 20, 0.1],
  "simulation.t_end": [100, 10000, 10],
  "environment.medium": [0, 1, 0.01],
};
/** Controls that are a choice among words rather than a number. */
const CHOICES = { "body.mechanics": ["kinematic", "elastic"] };
/** Real worms' speed of crawling on agar, mm/s: the one band the analysis's comparison does not
 *  carry (its frequency and wavelength bands are shown beside the body wave). */
const CRAWLING_SPEED_MM_PER_S = { low: 0.1, high: 0.3, note: "", sources: "Fang-Yen et al. 2010, PNAS 107:20323; Pierce-Shimomura et al. 2008, PNAS 105:20982" };
const INTEGER_KEYS = new Set(["network.pairs"]);
const FPS = 25;

const $ = (sel) => document.querySelector(sel);
const state = {
  start: null,        // GET /api/model
  sets: {},           // key -> value, sent as `set`
  toml: null,         // the editor's text once applied (replaces the start model)
  editorDirty: false,
  gen: 0,             // newest request sent
  answered: 0,        // requests finished: answered (any status) or aborted by a newer change
  inflight: null,     // the AbortController of the newest request
  result: null,       // last good /api/simulate answer
  view: null,
  frame: 0,
  playing: true,
  lastTick: 0,
  pending: null,      // {gen, t0}: a change whose worm is not drawn yet
  sweepAbort: null,
  sweep: null,
  cellAt: null,
};
window.undulateTimings = [];
// For tests and the curious: the page's state (read-only by convention).
window.undulate = { state, session: SESSION };

function lookup(obj, key) {
  let v = obj;
  for (const p of key.split(".")) {
    if (v === null || typeof v !== "object") return undefined;
    v = v[p];
  }
  return v;
}

function showAlert(message) {
  const a = $("#alert");
  a.textContent = message;
  a.hidden = false;
}

function clearAlert() {
  const a = $("#alert");
  a.textContent = "";
  a.hidden = true;
}

function setStatus(text) {
  $("#status").textContent = text;
}

function fmt(x) {
  if (x === null || x === undefined) return "–";
  if (typeof x === "boolean") return x ? "yes" : "no";
  if (typeof x !== "number") return String(x);
  if (!Number.isFinite(x)) return String(x);
  if (Number.isInteger(x)) return String(x);
  return Math.abs(x) >= 1000 ? x.toFixed(1) : String(+x.toPrecision(5));
}

// ------------------------------------------------------------------------------------------
// Controls

function buildControls(controls, model) {
  const form = $("#sliders");
  form.textContent = "";
  for (const key of controls) {
    const [min, max, step] = RANGES[key] || [0, 1, "any"];
    const value = lookup(model, key);
    const row = document.createElement("div");
    row.className = "control";
    const label = document.createElement("label");
    label.textContent = key;
    label.htmlFor = `range-${key}`;
    if (CHOICES[key]) {
      const select = document.createElement("select");
      Object.assign(select, { name: key, id: `range-${key}` });
      for (const c of CHOICES[key]) select.append(new Option(c, c));
      select.value = value;
      select.addEventListener("change", () => change(key, select.value));
      row.append(label, select);
      form.append(row);
      continue;
    }
    const range = document.createElement("input");
    Object.assign(range, { type: "range", name: key, id: `range-${key}`, min, max, step, value });
    const num = document.createElement("input");
    Object.assign(num, { type: "number", name: key, step: "any", value });
    num.setAttribute("aria-label", `${key} value`);
    range.addEventListener("input", () => {
      num.value = range.value;
      change(key, range.value);
    });
    num.addEventListener("change", () => {
      range.value = num.value;
      change(key, num.value);
    });
    row.append(label, range, num);
    form.append(row);
  }
}

/** Puts the resolved model's values into the controls (without running anything). */
function syncControls(model) {
  for (const key of state.start.controls) {
    const v = lookup(model, key);
    if (v === undefined) continue;
    for (const input of document.querySelectorAll(`#sliders [name="${key}"]`)) input.value = v;
  }
}

function parseValue(key, text) {
  const t = String(text).trim();
  if (t === "") return t;
  const x = Number(t);
  if (!Number.isFinite(x)) return t; // sent as typed: the server says what is wrong with it
  return INTEGER_KEYS.has(key) && Number.isInteger(x) ? Math.trunc(x) : x;
}

function change(key, text) {
  state.sets[key] = parseValue(key, text);
  run();
}

// ------------------------------------------------------------------------------------------
// Requests

function modelBody() {
  const body = { session: SESSION, set: { ...state.sets } };
  if (state.toml !== null) body.toml = state.toml;
  return body;
}

/** The frame step: half a time unit, or the model's sampling interval if coarser. */
function frameStep() {
  const m = state.result ? state.result.model : state.start.model;
  const tEnd = lookup(m, "simulation.t_end");
  const t0 = lookup(m, "simulation.t_start");
  const n = lookup(m, "simulation.samples");
  const sets = state.sets;
  const end = typeof sets["simulation.t_end"] === "number" ? sets["simulation.t_end"] : tEnd;
  const dt = (end - t0) / Math.max(1, n - 1);
  return Math.max(0.5, dt);
}

/** The body the next request solves: the control's choice, else the model's. */
function mechanics() {
  const m = state.toml !== null && state.result ? state.result.model : state.start.model;
  return state.sets["body.mechanics"] ?? lookup(m, "body.mechanics");
}

/** The Lyapunov time of the metrics: the server's default, except for the elastic body, whose
 *  closed-loop exponent (tangents of the whole coupled system) costs many times its solve and is
 *  measured only when its box is ticked. */
function lyapunovTime() {
  if (mechanics() === "elastic" && !$("#closed-loop-lyapunov").checked) return 0;
  return state.start.view.lyapunov_time;
}

async function run() {
  const gen = ++state.gen;
  const t0 = performance.now();
  setStatus("solving…");
  const body = {
    ...modelBody(), frame_step: frameStep(), window: 200,
    lyapunov_time: lyapunovTime(), stream: true,
  };
  // A newer change aborts the older request: the browser frees its connection at once (it keeps
  // only a few per server) and the server, told by the same session, stops the older solve.
  if (state.inflight) state.inflight.abort();
  const ctl = new AbortController();
  state.inflight = ctl;
  try {
    const resp = await fetch("/api/simulate", {
      method: "POST",
      headers: { "content-type": "application/json" },
      body: JSON.stringify(body),
      signal: ctl.signal,
    });
    if (!resp.ok) {
      // Refused before any work (a bad value, a limit): the command line's message.
      const json = await resp.json().catch(() => ({}));
      if (gen === state.gen && resp.status !== 409) {
        showAlert(json.error || `HTTP ${resp.status}`);
        setStatus("refused (the last good result stays)");
      }
      return;
    }
    // Two parts, one JSON object a line: the drawing as soon as the solve is drawn, then the
    // metrics once analysed.
    const reader = resp.body.getReader();
    const decoder = new TextDecoder();
    let buf = "";
    for (;;) {
      const { value, done } = await reader.read();
      if (value) buf += decoder.decode(value, { stream: true });
      let cut;
      while ((cut = buf.indexOf("\n")) >= 0) {
        const line = buf.slice(0, cut);
        buf = buf.slice(cut + 1);
        if (line.trim()) part(gen, t0, JSON.parse(line));
      }
      if (done) break;
      if (gen !== state.gen) { reader.cancel(); break; } // superseded: stop reading
    }
  } catch (e) {
    if (gen === state.gen) { showAlert(`the server did not answer: ${e}`); setStatus("offline"); }
  } finally {
    state.answered++;
    if (state.inflight === ctl) state.inflight = null;
  }
}

function part(gen, t0, p) {
  if (gen !== state.gen) return;
  if (p.error !== undefined) {
    $("#solve-progress").hidden = true;
    if (p.status !== 409) {
      showAlert(p.error);
      setStatus("refused (the last good result stays)");
    }
    return;
  }
  if (p.part === "progress") {
    // The solve's progress (a closed loop takes seconds): a bar and the share done.
    const bar = $("#solve-progress");
    bar.hidden = false;
    bar.max = p.total;
    bar.value = p.done;
    const pct = p.total > 0 ? Math.round((100 * p.done) / p.total) : 0;
    setStatus(`${p.phase === "solve" ? "solving" : p.phase}… ${pct}%`);
    document.body.dataset.progressGeneration = String(gen);
    return;
  }
  if (p.part === "drawing") {
    $("#solve-progress").hidden = true;
    clearAlert();
    state.pending = { gen, t0 };
    state.drawnTiming = p.timing_ms;
    show(p);
    setStatus("analysing…");
  } else if (p.part === "metrics") {
    state.result.metrics = p.metrics;
    showMetrics(p.metrics);
    $("#notes").textContent = (p.notes || []).join(" ");
    const t = state.drawnTiming || {};
    $("#timing").textContent =
      `solve ${(t.solve ?? 0).toFixed(1)} ms, frames ${(t.draw ?? 0).toFixed(1)} ms, analysis ${p.timing_ms.analyze.toFixed(1)} ms`;
    document.body.dataset.metricsGeneration = String(gen);
    setStatus("ready");
  }
}

function show(r) {
  const keepFrame = state.result && state.result.drawing.t.length === r.drawing.t.length;
  state.result = r;
  state.view = fitView(r.drawing, $("#worm").width, $("#worm").height);
  if (!keepFrame) state.frame = 0;
  const scrub = $("#scrub");
  scrub.max = Math.max(0, r.drawing.t.length - 1);
  if (r.metrics) showMetrics(r.metrics);
  $("#source").textContent = `${r.source}${r.overrides.length ? " + " + r.overrides.join(" ") : ""}`;
  if (!state.editorDirty && document.activeElement !== $("#toml-editor")) $("#toml-editor").value = r.model_toml;
  drawAll();
}

function showMetrics(m) {
  for (const el of document.querySelectorAll("#metrics [data-metric], #locomotion [data-metric]")) {
    el.textContent = fmt(lookup(m, el.dataset.metric));
  }
  const pairs = $("#pairs tbody");
  pairs.textContent = "";
  for (const p of m.pairs || []) {
    const tr = document.createElement("tr");
    const cells = [["pair", p.pair], ["firing_ratio", p.firing_ratio], ["locked", p.locked],
      ["lag", p.lag], ["lag_fraction", p.lag_fraction]];
    for (const [k, v] of cells) {
      const td = document.createElement("td");
      td.dataset.metric = `pairs.${p.pair}.${k}`;
      td.textContent = fmt(v);
      tr.append(td);
    }
    pairs.append(tr);
  }
  const comp = $("#comparison tbody");
  comp.textContent = "";
  for (const row of m.comparison || []) {
    const tr = document.createElement("tr");
    for (const text of [`${row.quantity}${row.unit ? " (" + row.unit + ")" : ""}`, fmt(row.model), band(row.crawling), band(row.swimming)]) {
      const td = document.createElement("td");
      td.textContent = text;
      tr.append(td);
    }
    comp.append(tr);
  }
  showLocomotion(m);
}

/** A real-worm band as text. */
function band(p) {
  if (!p) return "–";
  return p.low === null && p.high === null ? (p.note || "–")
    : p.low === p.high || p.high === null ? fmt(p.low) : `${fmt(p.low)} – ${fmt(p.high)}`;
}

/** The locomotion table: speed and body wave beside the real-worm bands (the analysis's
 *  comparison rows for frequency and wavelength). The body wave is the elastic body's alone. */
function showLocomotion(m) {
  const row = (q) => (m.comparison || []).find((r) => r.quantity === q);
  const freq = row("undulation frequency"), wave = row("wavelength");
  const bands = {
    "locomotion.speed_mm_per_s": [CRAWLING_SPEED_MM_PER_S, null],
    "locomotion.speed_body_lengths_per_cycle": [null, null],
    "body_wave.frequency_hz": [freq && freq.crawling, freq && freq.swimming],
    "body_wave.wavelength_body_lengths": [wave && wave.crawling, wave && wave.swimming],
  };
  for (const tr of document.querySelectorAll("#locomotion tbody tr")) {
    const [crawl, swim] = bands[tr.querySelector("[data-metric]").dataset.metric] || [null, null];
    tr.querySelector(".crawling").textContent = band(crawl);
    tr.querySelector(".swimming").textContent = band(swim);
  }
}

// ------------------------------------------------------------------------------------------
// Animation

function drawAll() {
  const r = state.result;
  if (!r) return;
  const d = r.drawing;
  const i = Math.min(state.frame, d.t.length - 1);
  drawWorm($("#worm"), d, state.view, i);
  drawKymograph($("#kymograph"), d, i);
  drawTraces($("#traces"), d, i);
  $("#scrub").value = i;
  $("#frame-time").textContent = d.t.length ? `t = ${d.t[i].toFixed(1)}` : "t = –";
  if (state.pending) {
    const ms = performance.now() - state.pending.t0;
    window.undulateTimings.push(ms);
    document.body.dataset.latencyMs = ms.toFixed(1);
    document.body.dataset.drawnGeneration = String(state.pending.gen);
    state.pending = null;
  }
}

function tick(now) {
  if (state.result && state.playing && now - state.lastTick >= 1000 / FPS) {
    state.lastTick = now;
    const n = state.result.drawing.t.length;
    state.frame = n ? (state.frame + 1) % n : 0;
    drawAll();
  }
  requestAnimationFrame(tick);
}

// ------------------------------------------------------------------------------------------
// Downloads

async function download(kind) {
  setStatus(`preparing ${kind}…`);
  const resp = await fetch(`/api/export/${kind}`, {
    method: "POST",
    headers: { "content-type": "application/json" },
    body: JSON.stringify({ ...modelBody(), session: undefined, frame_step: frameStep(), window: 200 }),
  });
  if (!resp.ok) {
    const j = await resp.json().catch(() => ({}));
    showAlert(j.error || `HTTP ${resp.status}`);
    setStatus("refused");
    return;
  }
  const blob = await resp.blob();
  const cd = resp.headers.get("content-disposition") || "";
  const name = (cd.match(/filename="([^"]+)"/) || [])[1] || `undulate.${kind}`;
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
  setStatus("ready");
}

// ------------------------------------------------------------------------------------------
// Sweep

function linspace(key, from, to, n) {
  n = Math.max(1, Math.floor(n));
  const out = [];
  for (let i = 0; i < n; i++) {
    const x = n === 1 ? from : from + ((to - from) * i) / (n - 1);
    out.push(INTEGER_KEYS.has(key) ? Math.round(x) : +x.toPrecision(10));
  }
  return [...new Set(out)];
}

async function runSweep(ev) {
  ev.preventDefault();
  if (state.sweepAbort) state.sweepAbort.abort();
  const f = new FormData($("#sweep-form"));
  const parameters = {};
  const xk = f.get("x_key");
  parameters[xk] = linspace(xk, +f.get("x_from"), +f.get("x_to"), +f.get("x_n"));
  const yk = f.get("y_key");
  if (yk && yk !== xk) parameters[yk] = linspace(yk, +f.get("y_from"), +f.get("y_to"), +f.get("y_n"));
  const body = { ...modelBody(), parameters, metric: f.get("metric") };
  const abort = new AbortController();
  state.sweepAbort = abort;
  $("#sweep-status").textContent = "starting…";
  $("#sweep-progress").value = 0;
  $("#sweep-plot").removeAttribute("src");
  let resp;
  try {
    resp = await fetch("/api/sweep", {
      method: "POST",
      headers: { "content-type": "application/json" },
      body: JSON.stringify(body),
      signal: abort.signal,
    });
  } catch (e) {
    $("#sweep-status").textContent = `stopped (${e.name})`;
    return;
  }
  if (!resp.ok) {
    const j = await resp.json().catch(() => ({}));
    showAlert(j.error || `HTTP ${resp.status}`);
    $("#sweep-status").textContent = "refused";
    return;
  }
  const reader = resp.body.getReader();
  const decoder = new TextDecoder();
  let buf = "";
  try {
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      buf += decoder.decode(value, { stream: true });
      let cut;
      while ((cut = buf.indexOf("\n\n")) >= 0) {
        const block = buf.slice(0, cut);
        buf = buf.slice(cut + 2);
        let name = "message", data = "";
        for (const line of block.split("\n")) {
          if (line.startsWith("event:")) name = line.slice(6).trim();
          else if (line.startsWith("data:")) data += line.slice(5).trim();
        }
        if (data) sweepEvent(name, JSON.parse(data));
      }
    }
  } catch (e) {
    $("#sweep-status").textContent = `stopped (${e.name})`;
  }
}

function sweepEvent(name, d) {
  if (name === "start") {
    state.sweep = { ...d, cells: [] };
    $("#sweep-progress").max = d.runs;
    $("#sweep-status").textContent = `0 / ${d.runs} runs`;
  } else if (name === "progress") {
    state.sweep.cells.push(...d.cells);
    $("#sweep-progress").value = d.done;
    $("#sweep-status").textContent = `${d.done} / ${d.total} runs`;
  } else if (name === "done") {
    $("#sweep-progress").value = d.total;
    $("#sweep-status").textContent = `${d.total} runs in ${d.wall_s.toFixed(1)} s: click a cell to load it`;
    if (d.png_base64) $("#sweep-plot").src = `data:image/png;base64,${d.png_base64}`;
  } else if (name === "error") {
    $("#sweep-status").textContent = d.error;
    showAlert(d.error);
  }
  if (state.sweep) state.cellAt = drawHeatmap($("#heatmap"), state.sweep);
}

function loadCell(ev) {
  if (!state.cellAt) return;
  const c = $("#heatmap");
  const r = c.getBoundingClientRect();
  const cell = state.cellAt((ev.clientX - r.left) * (c.width / r.width), (ev.clientY - r.top) * (c.height / r.height));
  if (!cell) return;
  for (const s of cell.sets) {
    const i = s.indexOf("=");
    const key = s.slice(0, i);
    state.sets[key] = parseValue(key, s.slice(i + 1));
  }
  for (const [k, v] of Object.entries(state.sets)) {
    for (const input of document.querySelectorAll(`#sliders [name="${k}"]`)) input.value = v;
  }
  run();
}

// ------------------------------------------------------------------------------------------
// Start

async function init() {
  const resp = await fetch("/api/model");
  const start = await resp.json();
  if (!resp.ok) { showAlert(start.error || `HTTP ${resp.status}`); return; }
  state.start = start;
  buildControls(start.controls, start.model);
  $("#toml-editor").value = start.toml;
  $("#source").textContent = start.source;
  for (const sel of [$("#sweep-form [name=x_key]"), $("#sweep-form [name=y_key]")]) {
    if (sel.name === "y_key") sel.append(new Option("(none)", ""));
    for (const k of start.controls) if (!CHOICES[k]) sel.append(new Option(k, k));
  }
  $("#sweep-form [name=x_key]").value = "coupling.gap";
  $("#sweep-form [name=y_key]").value = "coupling.head_inhibition";

  $("#toml-editor").addEventListener("input", () => { state.editorDirty = true; });
  $("#apply-toml").addEventListener("click", () => {
    state.toml = $("#toml-editor").value;
    state.sets = {};
    state.editorDirty = false;
    run().then(() => { if (state.result) syncControls(state.result.model); });
  });
  $("#reset").addEventListener("click", () => {
    state.toml = null;
    state.sets = {};
    state.editorDirty = false;
    syncControls(start.model);
    run();
  });
  $("#play").addEventListener("click", () => {
    state.playing = !state.playing;
    $("#play").textContent = state.playing ? "Pause" : "Play";
  });
  $("#scrub").addEventListener("input", () => {
    state.frame = +$("#scrub").value;
    drawAll();
  });
  for (const b of document.querySelectorAll("[data-export]")) {
    b.addEventListener("click", () => download(b.dataset.export));
  }
  $("#closed-loop-lyapunov").addEventListener("change", () => { if (mechanics() === "elastic") run(); });
  $("#sweep-form").addEventListener("submit", runSweep);
  $("#sweep-stop").addEventListener("click", () => { if (state.sweepAbort) state.sweepAbort.abort(); });
  $("#heatmap").addEventListener("click", loadCell);
  requestAnimationFrame(tick);
  await run();
}

init();
