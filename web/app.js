// motiontune dashboard: wires the panels together.
//
// State lives here (current trajectory, simulator, set A being edited, comparison set B,
// display units, weights, margin).  Every change of set A (drag, table edit, picker) goes
// through requestDrive(), which keeps at most one POST /api/drive in flight and always sends
// the latest state once the previous answer has been drawn.

import * as api from "./api.js";
import { AXES, DEFAULT_UNITS } from "./units.js";
import { escapeHtml } from "./html.js";
import { FidelityCharts } from "./fidelity.js";
import { ParamsTable } from "./params_table.js";
import { Overlays } from "./overlays.js";
import { MetricsPanel } from "./metrics.js";
import { TravelPlots } from "./travel.js";
import { TrajectoryPanel } from "./trajectory.js";
import { OptimizePanel, DEFAULT_WEIGHTS } from "./optimize.js";
import { Viewer } from "./viewer.js";
import { buildReport, download, paramSetJson, safeName } from "./export.js";
import { OmctTab } from "./omct.js";

const $ = (id) => document.getElementById(id);
const MAX_POINTS = 800;   // per series; min/max decimation keeps every peak (≈ 1.4 points per pixel)

const S = {
  sets: [],
  simulators: [],
  traj: null,
  sim: "vms",
  a: null,        // {id, name, axes, notes, modified}
  aOrig: null,
  b: null,
  units: { ...DEFAULT_UNITS },
  weights: { ...DEFAULT_WEIGHTS },
  margin: 1,
  drive: null,
  t: 0,
  atBounds: {},   // parameter-set id -> names of parameters an optimisation left at a search bound
};

// Exposed for the browser tests and the benchmark (read-only use).
const MT = { ready: false, state: S, latencies: [], drives: 0, errors: [], viewer: null };
window.__mt = MT;

const clone = (set) => (set ? JSON.parse(JSON.stringify(set)) : null);

function status(text, isError = false) {
  const el = $("status");
  el.textContent = text;
  el.style.color = isError ? "var(--err)" : "";
}

function setMessage(kind, text) {
  const box = $("sets-messages");
  box.innerHTML = "";
  if (!text) return;
  const d = document.createElement("div");
  d.className = `msg ${kind}`;
  d.textContent = text;
  box.append(d);
}

// ---------------------------------------------------------------------------------- panels

const fidelity = new FidelityCharts($("fid-translation"), $("fid-rotation"), onDrag);
const table = new ParamsTable($("ptable").querySelector("tbody"), onCellEdit);
const overlays = new Overlays($("overlays"), (t) => viewer.seek(t, true));
const travel = new TravelPlots($("travel"), (t) => viewer.seek(t, true));
table.attachExtras($("pextras").querySelector("tbody"));
const metrics = new MetricsPanel({ chart: $("rms-chart"), table: $("rms-table"), emc: $("emc"), bars: $("travel-bars"),
                                   tail: $("tail-table"), violations: $("violations") });
const trajPanel = new TrajectoryPanel({
  select: $("traj-select"), meta: $("traj-meta"), dropzone: $("dropzone"), fileInput: $("file-input"),
  fileButton: $("file-button"), messages: $("upload-messages"), mapping: $("mapping-select"),
}, (t) => { S.traj = t; S.t = 0; requestDrive(); sceneSoon(0); });
const viewer = new Viewer({ frame: $("viewer-frame"), status: $("viewer-status"), play: $("play"),
                            slider: $("time-slider"), label: $("time-label") }, onTime);
MT.viewer = viewer;
MT.refreshSets = () => refreshSets();
// OMCT tab (web/omct.js): told of every change of A, B or the simulator (it debounces and skips repeats)
const omct = new OmctTab(() => (S.a ? { a: paramsRef(S.a), b: S.b ? paramsRef(S.b) : null, sim: S.sim, names: names() } : null));
MT.omct = omct;   // tests: redraw the tables after changing state (e.g. atBounds)
const optimize = new OptimizePanel({
  weights: $("weights"), margin: $("margin"), seed: $("seed"), slot: $("result-slot"),
  start: $("opt-start"), cancel: $("opt-cancel"), progress: $("opt-progress"), status: $("opt-status"),
  result: $("opt-result"), method: $("opt-method"), perAxis: $("opt-per-axis"), perAxisTol: $("opt-per-axis-tol"),
  minFid: $("opt-min-fid"), tuneTilt: $("opt-tune-tilt"), tuneInit: $("opt-tune-init"),
}, {
  getRequest: () => (S.traj && S.a ? { trajectory: S.traj.id, start: paramsRef(S.a), simulator: S.sim } : null),
  onDone: onOptimized,
  onMargin: (m) => { S.margin = m; requestDrive(); },
  onWeights: (w) => { S.weights = w; requestDrive(); },
});

// ------------------------------------------------------------------------- parameter sets

function paramsRef(set) {
  // an unmodified stored set goes by id; an edited one is sent in full
  return set.id !== undefined && set.id !== null && !set.modified ? { id: set.id } : paramSetJson(set);
}

/** Fidelity class per axis: the server's (from the last drive of exactly this set and simulator),
 *  else from the server's curves for this simulator while a drag waits for its answer. */
function classes(set) {
  const out = {};
  if (!set) return out;
  const d = S.drive;
  const same = d && d.fidelity && d.simulatorId === S.sim &&
    AXES.every((a) => d.params?.axes?.[a]?.gain === set.axes[a].gain && d.params?.axes?.[a]?.washout === set.axes[a].washout);
  for (const a of AXES) out[a] = same ? d.fidelity[a] : fidelity.classify(a, set.axes[a].gain, set.axes[a].washout);
  return out;
}

/** The region curves for the selected simulator (its washout damping). */
async function loadRegions() {
  const regions = await api.get(`api/fidelity/regions?simulator=${encodeURIComponent(S.sim)}`);
  fidelity.setRegions(regions);
}

function fillSetPickers() {
  const opts = S.sets.map((s) => `<option value="${escapeHtml(s.id)}">${escapeHtml(s.name)}</option>`).join("");
  $("set-a").innerHTML = opts;
  $("set-b").innerHTML = `<option value="">(none)</option>` + opts;
  if (S.a?.id !== undefined) $("set-a").value = String(S.a.id);
  $("set-b").value = S.b?.id !== undefined ? String(S.b.id) : "";
  if (S.a?.modified) markModified();
}

function markModified() {
  const opt = $("set-a").selectedOptions[0];
  if (opt && S.a && !opt.textContent.endsWith(" (edited)")) opt.textContent = `${S.a.name} (edited)`;
}


function findSet(id) {
  return S.sets.find((s) => String(s.id) === String(id)) ?? null;
}

/** A stored parameter set as {id, name, axes, notes, origin, tilt?, initial_position_m?,
 *  schema_version?, provenance?}, whether the server wraps the section 4 JSON in `body` (its
 *  DocPublic form) or returns it flat.  Everything the set carries is kept, so that a dragged
 *  copy re-drives with the same residual tilt and start position. */
function normaliseSet(doc) {
  const body = doc.body && doc.body.axes ? doc.body : doc;
  const set = { id: doc.id, name: doc.name ?? body.name, axes: clone(body.axes), notes: body.notes ?? "",
                origin: doc.origin ?? null };
  for (const k of ["tilt", "initial_position_m", "allow_gain_above_one", "schema_version", "provenance"]) {
    if (body[k] !== undefined && body[k] !== null) set[k] = clone(body[k]);
  }
  return set;
}

function boundsOf(set) {
  return set && !set.modified && set.id !== undefined && set.id !== null ? S.atBounds[String(set.id)] ?? [] : [];
}

async function loadSets() {
  S.sets = (await api.get("api/parameter-sets")).map(normaliseSet);
}

/** The first screen: the Shuttle's standard set (A) against the shipped optimised set (B), as
 *  seeded by server/seed.py under fixed ids; without them, by name, as before. */
function chooseDefaults() {
  const std = findSet("shuttle-standard") ?? S.sets.find((s) => /shuttle[-_ ]?standard/i.test(s.name)) ??
              S.sets.find((s) => /standard/i.test(s.name)) ?? S.sets[0];
  S.a = clone(std);
  S.aOrig = clone(std);
  const other = findSet("shuttle-optimised") ?? S.sets.find((s) => s !== std && /optim/i.test(s.name)) ??
                S.sets.find((s) => s !== std && /illustrative/i.test(s.name)) ?? S.sets.find((s) => s !== std);
  S.b = clone(other ?? null);
}

function refreshSets({ full = true, axis = null } = {}) {
  const bounds = { a: boundsOf(S.a), b: boundsOf(S.b) };
  table.update(S.a, S.b, classes(S.a), bounds, S.units);
  $("bounds-hint").hidden = !(bounds.a.length || bounds.b.length);
  return full ? fidelity.render(S.a, S.b) : fidelity.moveA(S.a, axis);
}

function applyEdit(axis, gain, omega) {
  S.a.axes[axis] = { gain, washout: omega };
  if (!S.a.modified) { S.a.modified = true; markModified(); }
  refreshSets({ full: false, axis });
}

function onDrag(axis, gain, omega, phase) {
  applyEdit(axis, gain, omega);
  if (phase === "end") {
    markEdit();
    sceneSoon();
  }
  requestDrive();
}

function onCellEdit(axis, field, value) {
  const cur = S.a.axes[axis];
  markEdit();
  applyEdit(axis, field === "gain" ? value : cur.gain, field === "washout" ? value : cur.washout);
  requestDrive();
  sceneSoon();
}

$("set-a").addEventListener("change", () => {
  S.a = clone(findSet($("set-a").value));
  S.aOrig = clone(S.a);
  fillSetPickers();
  refreshSets();
  markEdit();
  requestDrive();
  sceneSoon();
});
$("set-b").addEventListener("change", () => {
  S.b = clone(findSet($("set-b").value));
  refreshSets();
  markEdit();
  requestDrive();
  if (S.view === "b") sceneSoon();
});
$("reset-a").addEventListener("click", () => {
  S.a = clone(S.aOrig);
  fillSetPickers();
  refreshSets();
  requestDrive();
  sceneSoon();
});
$("swap-ab").addEventListener("click", () => {
  if (!S.b) return;
  const a = S.a;
  S.a = clone(S.b);
  S.aOrig = clone(S.b);
  S.b = a;
  fillSetPickers();
  refreshSets();
  requestDrive();
  sceneSoon();
});
$("save-a").addEventListener("click", async () => {
  const name = $("save-name").value.trim() || `${S.a.name} (copy)`;
  try {
    const saved = await api.post("api/parameter-sets", { ...paramSetJson(S.a), name });
    await loadSets();
    S.a = clone(findSet(saved.id) ?? normaliseSet(saved));
    S.aOrig = clone(S.a);
    fillSetPickers();
    refreshSets();
    setMessage("ok", `Saved set A as “${saved.name}”.`);
    $("save-name").value = "";
  } catch (e) {
    setMessage("error", `Could not save: ${e.detail ?? e.message}`);
  }
});

async function onOptimized(job, slot) {
  const r = job.result ?? {};
  await loadSets();
  const set = r.parameter_set_id !== undefined && r.parameter_set_id !== null ? findSet(r.parameter_set_id) : null;
  if (!set) { setMessage("error", "The job finished but its parameter set is not in the store."); return; }
  S.atBounds[String(set.id)] = [...(r.at_bounds ?? [])];
  if (slot === "A") {
    S.b = clone(S.a);
    S.a = clone(set);
    S.aOrig = clone(set);
  } else {
    S.b = clone(set);
  }
  fillSetPickers();
  refreshSets();
  setMessage("ok", `Optimised set “${set.name}” saved and loaded as set ${slot}.`);
  markEdit();
  requestDrive();
  sceneSoon();
}

// --------------------------------------------------------------------------------- drive

let inFlight = null;   // {seq, ctrl} of the one request in flight
let pending = false;
let seq = 0;
let editSeq = null;
let drawnSeq = 0;
let compareCache = null;   // {key, compare} — set B's result is reused while B and its context are unchanged

/** Performance mark for the drag/edit-to-redraw latency (bench/bench_browser.py). */
function markEdit() {
  performance.clearMarks("mt-edit");
  performance.mark("mt-edit");
  editSeq = seq + 1;
  // a request still computing the previous state is superseded: drop it and send the new one now
  if (inFlight) { inFlight.ctrl.abort(); }
}

function compareKey() {
  if (!S.b) return null;
  return JSON.stringify([S.traj.id, S.sim, S.weights, S.margin, MAX_POINTS, paramsRef(S.b)]);
}

function driveBody(reuseCompare) {
  return {
    trajectory: S.traj.id,
    params: paramsRef(S.a),
    compare: S.b && !reuseCompare ? paramsRef(S.b) : null,
    simulator: S.sim,
    weights: S.weights,
    margin: S.margin,
    max_points: MAX_POINTS,
  };
}

async function requestDrive() {
  omct.changed();
  if (!S.traj || !S.a) return;
  if (inFlight) { pending = true; return; }
  pending = false;
  const mySeq = ++seq;
  const ctrl = new AbortController();
  inFlight = { seq: mySeq, ctrl };
  const ckey = compareKey();
  const reuse = ckey !== null && compareCache?.key === ckey;
  const t0 = performance.now();
  const sentSim = S.sim;
  let d;
  try {
    d = await api.request("api/drive", { method: "POST", json: driveBody(reuse), signal: ctrl.signal });
  } catch (e) {
    if (e.name === "AbortError") pending = true;
    else {
      MT.errors.push(String(e.detail ?? e.message));
      status(`drive failed: ${e.detail ?? e.message}`, true);
    }
    d = null;
  }
  // the network slot is free again: a newer state goes out while this answer is drawn
  if (inFlight?.seq === mySeq) inFlight = null;
  if (pending) requestDrive();
  if (!d) return;
  if (reuse) d.compare = compareCache.compare;
  else compareCache = ckey !== null && d.compare ? { key: ckey, compare: d.compare } : null;
  if (!S.b) d.compare = null;
  if (mySeq < drawnSeq) return;            // an answer to a newer state was drawn already
  drawnSeq = mySeq;
  const t1 = performance.now();
  d.simulatorId = sentSim;
  S.drive = d;
  table.update(S.a, S.b, classes(S.a), { a: boundsOf(S.a), b: boundsOf(S.b) }, S.units);
  await overlays.render(d, S.units);
  await nextFrame();
  const t2 = performance.now();
  if (editSeq !== null && mySeq >= editSeq) {
    performance.mark("mt-redraw");
    const m = performance.measure("mt-drag-to-redraw", "mt-edit", "mt-redraw");
    MT.latencies.push({ total: m.duration, request: t1 - t0, render: t2 - t1 });
    editSeq = null;
  }
  // metrics and travel follow the overlays; skipped while a newer answer is on its way
  if ((inFlight && mySeq < seq) || mySeq < drawnSeq) return;
  await renderPanels();
  updateLive(S.t);
  const t3 = performance.now();
  MT.drives += 1;
  $("drive-time").textContent =
    `drive ${(t1 - t0).toFixed(0)} ms · overlays ${(t2 - t1).toFixed(0)} ms · all panels ${(t3 - t1).toFixed(0)} ms`;
  status(`${S.traj.name} · ${S.sim} · A ${S.a.name}${S.a.modified ? " (edited)" : ""}${S.b ? ` · B ${S.b.name}` : ""}`);
  if (!MT.ready) {
    MT.ready = true;
    performance.mark("mt-ready");
    document.body.dataset.ready = "1";
  }
}

const nextFrame = () => new Promise((r) => requestAnimationFrame(() => r()));

function names() {
  return { a: S.a.name + (S.a.modified ? " (edited)" : ""), b: S.b?.name ?? "–" };
}

function renderPanels() {
  const d = S.drive;
  if (!d) return Promise.resolve();
  return Promise.all([metrics.render(d, S.units, names(), S.margin), travel.render(d, S.units, S.margin)]);
}

function renderDrive() {
  if (!S.drive) return Promise.resolve();
  return Promise.all([overlays.render(S.drive, S.units), renderPanels()]);
}

// ----------------------------------------------------------------------- time and viewer

function onTime(t) {
  S.t = t;
  overlays.setCursor(t);
  travel.setCursor(t);
  updateLive(t);
}

// The 3D view shows one set (S.view: "a" | "b"); the caption names it, and a small bar per axis
// shows |position(t)| / limit of that set from the drawn drive, red within 5 % of the limit.
S.view = "a";

function viewedSet() {
  return S.view === "b" && S.b ? S.b : S.a;
}

function captionHtml() {
  const set = viewedSet();
  if (!set) return "—";
  const who = set === S.a ? "a" : "b";
  const name = set === S.a ? names().a : names().b;
  const lu = `${S.units.length} / ${S.units.angle}`;
  return `Showing <span class="${who}">set ${who.toUpperCase()} · ${escapeHtml(name)}</span><br>` +
    `<span class="muted">${escapeHtml(S.traj?.name ?? "")} on ${escapeHtml(S.sim)} · positions in ${lu}</span>`;
}

function indexAt(time, t) {
  let lo = 0, hi = time.length - 1;
  if (hi < 0) return -1;
  while (lo < hi) { const m = (lo + hi) >> 1; if (time[m] < t) lo = m + 1; else hi = m; }
  return lo;
}

function updateLive(t) {
  const box = $("live-bars");
  const d = S.drive;
  $("viewer-caption").innerHTML = captionHtml();
  if (!d) { box.innerHTML = ""; return; }
  const src = viewedSet() === S.a ? d : d.compare;
  if (!src?.position) { box.innerHTML = ""; return; }
  const i = indexAt(d.time, t);
  box.innerHTML = AXES.map((axis) => {
    const lim = d.limits?.[axis];
    const v = i >= 0 && lim ? Math.abs(src.position[axis][i] ?? 0) / lim : 0;
    const near = v >= 0.95;
    const cls = `${viewedSet() === S.a ? "" : "b"}${near ? " near" : ""}`;
    return `<span>${axis}</span><div class="lb-track" data-axis="${axis}"><div class="lb-fill ${cls}" ` +
      `style="width:${Math.min(v, 1) * 100}%"></div></div><span class="lb-pct${near ? " near" : ""}">${(v * 100).toFixed(0)}%</span>`;
  }).join("");
}
MT.updateLive = updateLive;

for (const b of document.querySelectorAll("#viewer-set button")) {
  b.addEventListener("click", () => {
    S.view = b.dataset.set;
    for (const o of document.querySelectorAll("#viewer-set button")) o.classList.toggle("on", o === b);
    updateLive(S.t);
    sceneSoon();
  });
}

$("viewer-expand").addEventListener("click", () => {
  const card = $("viewer-card");
  const on = !card.classList.contains("expanded");
  card.classList.toggle("expanded", on);
  $("viewer-expand").setAttribute("aria-pressed", String(on));
  $("viewer-expand").textContent = on ? "✕ close" : "⤢ expand";
});
document.addEventListener("keydown", (e) => {
  if (e.key === "Escape" && $("viewer-card").classList.contains("expanded")) $("viewer-expand").click();
});

let sceneTimer = null;
function sceneSoon(t = null) {
  clearTimeout(sceneTimer);
  sceneTimer = setTimeout(() => {
    if (!S.traj || !S.a) return;
    if (t !== null) viewer.seek(t, false);
    viewer.loadScene(S.traj.id, paramsRef(viewedSet()), S.sim, Number(S.traj.duration_s) || 0);
  }, 250);
}

// ------------------------------------------------------------------------ top-bar controls

for (const b of document.querySelectorAll(".seg button")) {
  b.addEventListener("click", () => {
    S.units[b.dataset.unit] = b.dataset.value;
    for (const o of document.querySelectorAll(`.seg button[data-unit="${b.dataset.unit}"]`)) {
      o.classList.toggle("on", o === b);
    }
    refreshSets();
    renderDrive();
    updateLive(S.t);
  });
}

$("sim-select").addEventListener("change", async () => {
  S.sim = $("sim-select").value;
  try { await loadRegions(); } catch (e) { status(`fidelity regions: ${e.detail ?? e.message}`, true); }
  refreshSets();
  markEdit();
  requestDrive();
  sceneSoon();
});

$("export-json").addEventListener("click", () => {
  if (!S.a) return;
  download(`${safeName(S.a.name)}.json`, JSON.stringify(paramSetJson(S.a), null, 2) + "\n", "application/json");
});

$("export-report").addEventListener("click", async () => {
  if (!S.drive) return;
  const btn = $("export-report");
  btn.disabled = true;
  try {
    const html = await buildReport({
      drive: S.drive, setA: S.a, setB: S.b, units: S.units, trajectory: S.traj, simulator: S.sim,
      margin: S.margin, weights: S.weights,
      classify: (a, g, w) => fidelity.classify(a, g, w),
      els: { fidT: $("fid-translation"), fidR: $("fid-rotation"), overlays: $("overlays"), travel: $("travel") },
      omct: () => omct.reportFigures(),
    });
    download(`motiontune-report-${safeName(S.traj?.name)}.html`, html, "text/html");
  } finally {
    btn.disabled = false;
  }
});

// ---------------------------------------------------------------------------------- start

async function main() {
  try {
    const [sims] = await Promise.all([api.get("api/simulators"), loadSets(), trajPanel.load()]);
    S.simulators = sims;
    $("sim-select").innerHTML = sims.map((s) => `<option value="${escapeHtml(s.id)}">${escapeHtml(s.name ?? s.id)}</option>`).join("");
    S.sim = sims.find((s) => s.id === "vms")?.id ?? sims[0]?.id ?? "vms";
    $("sim-select").value = S.sim;
    await loadRegions();
    chooseDefaults();
    fillSetPickers();
    refreshSets();
    S.traj = trajPanel.current;
    viewer.init().then(() => sceneSoon(0));
    if (!S.traj) { status("no trajectories stored yet: drop a CSV to begin"); return; }
    await requestDrive();
  } catch (e) {
    status(`could not load: ${e.detail ?? e.message}`, true);
    MT.errors.push(String(e.detail ?? e.message));
  }
}

main();
