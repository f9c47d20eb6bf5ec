// motiontune dashboard: wires the panels together.
//
// State lives in one store (store.js): handlers only say what changed, with
// setState(patch, meta); the follow-up work is the list of effects subscribed below ("Effects"),
// each naming the state keys it draws from.  Every drive goes through the one DriveClient
// (drive_client.js: at most one POST /api/drive in flight, the latest state wins, stale answers
// dropped), whose answers come back as setState({drive}).

import * as api from "./api.js";
import { AXES } from "./units.js";
import { escapeHtml } from "./html.js";
import { store } from "./store.js";
import { DriveClient } from "./drive_client.js";
import { FidelityCharts } from "./fidelity.js";
import { ParamsTable } from "./params_table.js";
import { Overlays } from "./overlays.js";
import { MetricsPanel } from "./metrics.js";
import { TravelPlots } from "./travel.js";
import { LegPlots } from "./legs.js";
import { TrajectoryPanel } from "./trajectory.js";
import { OptimizePanel, DEFAULT_WEIGHTS } from "./optimize.js";
import { TradeoffPanel } from "./tradeoff.js";
import { Viewer } from "./viewer.js";
import { OmctTab } from "./omct.js";
import { GroupPanel } from "./groups.js";
import { GroupEditor } from "./group_edit.js";
import { installControls } from "./controls.js";
import { defaults, drawPickers, fetchSets, findSet as findIn, installSetControls, loadOptimized, normaliseSet, paramsRef,
         withAxis } from "./sets.js";
import { installGroupView } from "./group_client.js";
import { testHooks } from "./test_hooks.js";
import { LiveTab } from "./live.js";

const $ = (id) => document.getElementById(id);
const S = store.state;
const { setState, subscribe } = store;
setState({ weights: { ...DEFAULT_WEIGHTS } });

const MT = testHooks(S, store);   // window.__mt (test_hooks.js)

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
const legPlots = new LegPlots($("legs"), $("legs-card"), (t) => viewer.seek(t, true), $("legs-margin"));
table.attachExtras($("pextras").querySelector("tbody"));
const metrics = new MetricsPanel({ chart: $("rms-chart"), table: $("rms-table"), emc: $("emc"), bars: $("travel-bars"),
                                   tail: $("tail-table"), violations: $("violations"), legs: $("leg-table") });
const trajPanel = new TrajectoryPanel({
  select: $("traj-select"), meta: $("traj-meta"), dropzone: $("dropzone"), fileInput: $("file-input"),
  fileButton: $("file-button"), messages: $("upload-messages"), mapping: $("mapping-select"),
}, (t, group) => setState({ traj: t, t: 0, group: group ?? null, groupEval: null }));
new GroupEditor({
  newButton: $("group-new"), deleteButton: $("group-delete"), confirm: $("group-delete-confirm"),
  confirmText: $("group-delete-text"), confirmYes: $("group-delete-yes"), confirmNo: $("group-delete-no"),
  form: $("group-form"), nameInput: $("group-form-name"), nameMsg: $("group-form-name-msg"),
  descInput: $("group-form-desc"), members: $("group-form-members"), membersMsg: $("group-form-members-msg"),
  dropzone: $("group-form-drop"), filesButton: $("group-form-files-button"), fileInput: $("group-form-files"),
  uploadMsgs: $("group-form-uploads"), createButton: $("group-form-create"), cancelButton: $("group-form-cancel"),
  formMsg: $("group-form-msg"),
}, trajPanel);
const groupPanel = new GroupPanel({ card: $("group-card"), name: $("group-name"), sub: $("group-sub"),
                                    strip: $("group-strip"), table: $("group-table"), messages: $("group-messages") });
const viewer = new Viewer({ frame: $("viewer-frame"), status: $("viewer-status"), play: $("play"),
                            slider: $("time-slider"), label: $("time-label") }, (t) => setState({ t }));
MT.viewer = viewer;
const optimize = new OptimizePanel({
  weights: $("weights"), margin: $("margin"), seed: $("seed"), slot: $("result-slot"),
  start: $("opt-start"), cancel: $("opt-cancel"), progress: $("opt-progress"), status: $("opt-status"),
  result: $("opt-result"), method: $("opt-method"), perAxis: $("opt-per-axis"), perAxisTol: $("opt-per-axis-tol"),
  minFid: $("opt-min-fid"), tuneTilt: $("opt-tune-tilt"), tuneInit: $("opt-tune-init"), objective: $("opt-objective"),
  keepCues: $("opt-keep-cues"), cueFloor: $("opt-cue-floor"), otolith: $("opt-otolith"),
}, {
  // a group: one set for its tuning members (robust), the held-out ones reported with the result
  getRequest: () => (!S.traj || !S.a ? null
    : S.group ? { group: S.group.id, robust: $("opt-robust").value, start: paramsRef(S.a), simulator: S.sim }
      : { trajectory: S.traj.id, start: paramsRef(S.a), simulator: S.sim }),
  onDone: onOptimized,
  onMargin: (margin) => setState({ margin }),
  onWeights: (weights) => setState({ weights }),
});

// The trade-off sweep runs for set A with the optimise panel's weights, seed, objective and options
// (the method is the sweep's own); a clicked point becomes set B (an unsaved set, sent in full).
const tradeoffPanel = new TradeoffPanel({
  margins: $("tradeoff-margins"), start: $("tradeoff-start"), cancel: $("tradeoff-cancel"),
  progress: $("tradeoff-progress"), status: $("tradeoff-status"), card: $("tradeoff-card"),
  plot: $("tradeoff-plot"), summary: $("tradeoff-summary"),
}, {
  getRequest: () => {
    if (!S.traj || !S.a) return null;
    const { method: _m, ...opts } = optimize.options();
    return { trajectory: S.traj.id, start: paramsRef(S.a), simulator: S.sim, weights: optimize.weights(),
             seed: optimize.lastSeed, ...opts };
  },
  onPick: (pt, result) => {
    const pctm = Math.round(pt.margin * 1000) / 10;
    const b = normaliseSet({ ...pt.params, name: `trade-off ${pctm} % (${result.start?.name ?? "set A"})`,
                             origin: "tradeoff" });
    b.notes = `optimum at travel margin ${pt.margin} from ${result.start?.name ?? "set A"} (trade-off sweep): ` +
              `E_MC ${pt.emc} at that margin`;
    b.tradeoffMargin = pt.margin;
    setState({ b }, { edit: true });
    setMessage("ok", `Set B is the trade-off optimum at ${pctm} % travel (not saved: “Swap A ⇄ B”, then “Save A” keeps it).`);
  },
});
MT.tradeoff = tradeoffPanel;

// ------------------------------------------------------------------------- parameter sets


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

/** The region curves for a simulator (its washout damping). */
function loadRegions(sim) {
  return api.get(`api/fidelity/regions?simulator=${encodeURIComponent(sim)}`);
}


const findSet = (id) => findIn(S, id);

function boundsOf(set) {
  return set && !set.modified && set.id !== undefined && set.id !== null ? S.atBounds[String(set.id)] ?? [] : [];
}

function onDrag(axis, gain, omega, phase, eventTime) {
  const meta = { phase, axis, eventTime };
  if (phase === "end") meta.edit = true;
  setState({ a: withAxis(S.a, axis, gain, omega) }, meta);
}

function onCellEdit(axis, field, value) {
  const cur = S.a.axes[axis];
  setState({ a: withAxis(S.a, axis, field === "gain" ? value : cur.gain, field === "washout" ? value : cur.washout) },
           { axis, edit: true });
}

installSetControls({ S, setState, $, setMessage });   // sets.js: pickers, revert, swap, save

// an optimisation's result: saved, loaded as set A or B (sets.js)
function onOptimized(job, slot) { return loadOptimized(job, slot, { S, setState, setMessage, groupPanel }); }

// --------------------------------------------------------------------------------- drive

const driveClient = new DriveClient({
  onResult: (d, info) => {
    d.simulatorId = info.body.simulator;
    driveInfo = info;
    setState({ drive: d }, { driveKey: info.key });
  },
  onError: (e) => {
    MT.errors.push(String(e.detail ?? e.message));
    status(`drive failed: ${e.detail ?? e.message}`, true);
  },
  // a change undone while its drive was in flight: the screen shows the wanted state already;
  // the panels held back meanwhile follow
  onSettled: () => { afterPaint().then(drawPanels); },
});
MT.drive = driveClient;
// tests: every panel shows the drive of the state asked for last, and nothing newer is coming
MT.settled = () => !driveClient.busy && drawnKey !== null && drawnKey === driveClient.wantedKey && !panelsStale;
let driveInfo = null;   // {key, requestMs, ...} of the answer in S.drive
let drawnKey = null;    // key of the state the overlays show
let drawSeq = 0;
let edit = null;        // the edit being timed: {key, eventTime}
let panelsStale = false; // the overlays show a newer answer than the other panels
let lastTimes = { request: 0, overlays: 0, path: null };

function driveBody() {
  return {
    trajectory: S.traj.id,
    params: paramsRef(S.a),
    compare: S.b ? paramsRef(S.b) : null,
    simulator: S.sim,
    weights: S.weights,
    margin: S.margin,
    // the overlays need no more points per curve than a subplot is wide (min/max pairs keep every peak)
    max_points: Math.min(4000, Math.max(100, overlays.pixelWidth())),
  };
}

/** Performance marks for the edit-to-redraw latency (bench/bench_browser.py): mt-edit when the
 *  pointer-up / commit is handled, mt-redraw when the overlays show that state. */
function startEdit(key, eventTime) {
  performance.clearMarks("mt-edit");
  performance.mark("mt-edit");
  edit = { key, eventTime: eventTime ?? null };
}

function finishEdit({ request = 0, render = 0, shown = false, path = null } = {}) {
  performance.mark("mt-redraw");
  const m = performance.measure("mt-drag-to-redraw", "mt-edit", "mt-redraw");
  const now = performance.now();
  MT.latencies.push({ total: m.duration, request, render, shown, path,
                      from_event: edit.eventTime !== null ? now - edit.eventTime : null });
  edit = null;
}

const nextFrame = () => new Promise((r) => requestAnimationFrame(() => r()));
const afterPaint = () => new Promise((r) => requestAnimationFrame(() => setTimeout(r, 0)));

function names() {
  return { a: S.a.name + (S.a.modified ? " (edited)" : ""), b: S.b?.name ?? "–" };
}

function renderPanels() {
  const d = S.drive;
  if (!d) return Promise.resolve();
  return Promise.all([metrics.render(d, S.units, names(), S.margin), travel.render(d, S.units, S.margin)]);
}

/** The overlays first (the interactive path), then, unless a newer answer is on its way, the
 *  metrics, the travel plots and the live bars. */
async function drawDrive() {
  const d = S.drive, info = driveInfo;
  if (!d) return;
  const job = ++drawSeq;
  const t1 = performance.now();
  await overlays.render(d, S.units);
  await nextFrame();
  const t2 = performance.now();
  drawnKey = info?.key ?? null;
  MT.overlayDraws += 1;
  if (edit && info && (info.key === edit.key || info.key === driveClient.wantedKey)) {
    finishEdit({ request: info.requestMs, render: t2 - t1, path: overlays.lastPath });
  }
  panelsStale = true;
  lastTimes = { request: info?.requestMs ?? 0, overlays: t2 - t1, path: overlays.lastPath };
  await afterPaint();   // the overlays reach the screen before the other panels take the main thread
  await drawPanels();
}

/** Metrics, travel plots and live bars for S.drive, unless a newer answer is on its way or a
 *  point is still held (they follow the release; the overlays alone follow the drag). */
async function drawPanels() {
  if (!panelsStale || driveClient.busy || fidelity.dragging) return;
  panelsStale = false;
  const job = drawSeq;
  const t0 = performance.now();
  await renderPanels();
  if (job !== drawSeq) return;
  updateLive(S.t);
  if (legsStale) store.run(["legs"]);
  MT.drives += 1;
  $("drive-time").textContent = `drive ${lastTimes.request.toFixed(0)} ms · overlays ${lastTimes.overlays.toFixed(0)} ms` +
    ` (${lastTimes.path}) · other panels ${(performance.now() - t0).toFixed(0)} ms`;
  status(`${S.traj.name} · ${S.sim} · A ${S.a.name}${S.a.modified ? " (edited)" : ""}${S.b ? ` · B ${S.b.name}` : ""}`);
  if (!MT.ready) {
    MT.ready = true;
    performance.mark("mt-ready");
    document.body.dataset.ready = "1";
  }
}

// ----------------------------------------------------------------------- time and viewer

// The 3D view shows one set (S.view: "a" | "b"); the caption names it, and a small bar per axis
// shows |position(t)| / limit of that set from the drawn drive, red within 5 % of the limit.
function viewedSet() {
  return S.view === "b" && S.b ? S.b : S.a;
}

function captionHtml() {
  const lv = MT.live?.state;   // while a live session flies, the cab is its pose (server/live/hub.py), not set A's drive
  if (lv?.running && lv.slot) {
    return `Live · <span class="${lv.slot}">set ${lv.slot.toUpperCase()} · ${escapeHtml(lv.set ?? "")}</span> flying<br>` +
      `<span class="muted">the cab follows the live session on ${escapeHtml(lv.simulator ?? "")}</span>`;
  }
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

/** innerHTML, written only when it changes (a drag updates the caption's inputs on every move). */
const written = new WeakMap();
function setHtml(el, html) {
  if (written.get(el) !== html) { el.innerHTML = html; written.set(el, html); }
}

function updateLive(t) {
  const box = $("live-bars");
  const d = S.drive;
  setHtml($("viewer-caption"), captionHtml());
  if (!d || MT.live?.state?.running) { setHtml(box, ""); return; }   // live: the Live tab has its own bars
  const src = viewedSet() === S.a ? d : d.compare;
  if (!src?.position) { setHtml(box, ""); return; }
  const i = indexAt(d.time, t);
  setHtml(box, AXES.map((axis) => {
    const lim = d.limits?.[axis];
    const v = i >= 0 && lim ? Math.abs(src.position[axis][i] ?? 0) / lim : 0;
    const near = v >= 0.95;
    const cls = `${viewedSet() === S.a ? "" : "b"}${near ? " near" : ""}`;
    return `<span>${axis}</span><div class="lb-track" data-axis="${axis}"><div class="lb-fill ${cls}" ` +
      `style="width:${Math.min(v, 1) * 100}%"></div></div><span class="lb-pct${near ? " near" : ""}">${(v * 100).toFixed(0)}%</span>`;
  }).join(""));
}
MT.updateLive = updateLive;

let sceneTimer = null;
function sceneSoon(t = null) {
  clearTimeout(sceneTimer);
  sceneTimer = setTimeout(() => {
    if (!S.traj || !S.a) return;
    if (t !== null) viewer.seek(t, false);
    viewer.loadScene(S.traj.id, paramsRef(viewedSet()), S.sim, Number(S.traj.duration_s) || 0);
  }, 250);
}

// OMCT tab (web/omct.js): told of every change of A, B or the simulator (it debounces and skips repeats)
const omct = new OmctTab(() => (S.a ? { a: paramsRef(S.a), b: S.b ? paramsRef(S.b) : null, sim: S.sim, names: names() } : null));
MT.omct = omct;   // tests: redraw the tables after changing state (e.g. atBounds)

// ---------------------------------------------------------------------------------- effects
//
// In run order.  The drive goes first so that a request is on the network while the charts
// redraw.  meta: {phase: "move" | "end", axis, edit, eventTime} from the handlers.

subscribe(["traj", "a", "b", "sim", "weights", "margin"], function drive(_s, _changed, meta) {
  if (!S.traj || !S.a) return;
  const body = driveBody();
  const key = DriveClient.key(body);
  if (meta.edit) startEdit(key, meta.eventTime);
  driveClient.request(body, { urgent: meta.phase !== "move" });
  if (drawnKey === key) {
    // nothing new to draw: the overlays show this state already (painted: drawnKey is set a
    // frame after they were drawn), e.g. a release whose last move's answer is in; the panels
    // held back during the drag follow after the next paint
    if (edit?.key === key) finishEdit({ shown: true });
    afterPaint().then(drawPanels);
  }
});

subscribe(["a", "b", "sim"], function omctTab() { omct.changed(); });

subscribe(["sets", "a", "b"], function pickers(_s, changed) {
  drawPickers(S, changed, $("set-a"), $("set-b"), tradeoffPanel);
});

subscribe(["a", "b", "atBounds", "units", "drive", "regions"], function paramsTable() {
  const bounds = { a: boundsOf(S.a), b: boundsOf(S.b) };
  table.update(S.a, S.b, classes(S.a), bounds, S.units);
  $("bounds-hint").hidden = !(bounds.a.length || bounds.b.length);
});

subscribe(["a", "b", "regions"], function fidelityCharts(_s, changed, meta) {
  if (!S.regions || !S.a) return;
  if (changed.size === 1 && changed.has("a") && meta.axis) fidelity.moveA(S.a, meta.axis);
  else fidelity.render(S.a, S.b);
});

subscribe(["drive", "units"], function drawn() { drawDrive(); });

// The leg-stroke panel (hexapod simulators; hidden otherwise).  Like the travel plots it follows
// the release: while a point is held or a newer answer is on its way it waits, and drawPanels()
// re-runs it.  A drive for another simulator than the one chosen hides it until that one's answer.
let legsStale = false;
const HINT_BOX = "Orange box: travel envelope (± position limits). Bars: |position| / limit now; red within 5 % of a limit.";
const HINT_HEXAPOD = "Orange mesh: reachable envelope of the platform from neutral (level, every leg within its stroke). " +
  "Legs coloured by stroke use (grey-blue to amber), red within 5 % of a length limit. " +
  "Bars: |position| / per-axis limit now (for reference; the legs are the limits).";
subscribe(["drive", "units", "sim"], function legs() {
  const d = S.drive;
  // the 3D view's legend follows what the viewer draws for this simulator (hexapod: legs + workspace)
  if (d && d.simulatorId === S.sim) $("viewer-hint").textContent = d.legs ? HINT_HEXAPOD : HINT_BOX;
  if (!d || d.simulatorId !== S.sim) { legsStale = false; legPlots.render(null, S.units); return; }
  if (fidelity.dragging || driveClient.busy) { legsStale = true; return; }
  legsStale = false;
  legPlots.render(d, S.units, S.margin).then(() => { MT.legDraws = (MT.legDraws ?? 0) + 1; });
});

subscribe(["t"], function cursor() {
  overlays.setCursor(S.t);
  travel.setCursor(S.t);
  legPlots.setCursor(S.t);
});

subscribe(["drive", "t", "view", "units", "a", "b", "traj", "sim"], function live(_s, changed) {
  // while the drive answer is redrawn the bars follow in drawDrive()
  if (changed.has("drive")) return;
  updateLive(S.t);
});

subscribe(["traj", "a", "b", "sim", "view"], function scene(_s, changed, meta) {
  if (meta.phase === "move") return;                       // the cab follows the release
  if (changed.size === 1 && changed.has("b") && S.view !== "b") return;
  sceneSoon(changed.has("traj") ? 0 : null);
});

subscribe(["units"], function unitButtons() {
  for (const o of document.querySelectorAll(".seg button[data-unit]")) {
    o.classList.toggle("on", S.units[o.dataset.unit] === o.dataset.value);
  }
});

subscribe(["view"], function viewButtons() {
  for (const o of document.querySelectorAll("#viewer-set button")) o.classList.toggle("on", o.dataset.set === S.view);
});

installGroupView({ S, store, $, groupPanel, names, paramsRef, MT });   // group_client.js

// tests: redraw the tables and charts after changing sets in place (e.g. atBounds, set B)
MT.refreshSets = () => store.run(["pickers", "paramsTable", "fidelityCharts"]);

// ------------------------------------------------------------------------ controls and tabs

installControls({ S, setState, $, metrics, fidelity, omct, tradeoffPanel });   // controls.js

$("sim-select").addEventListener("change", async () => {
  const sim = $("sim-select").value;
  let regions = S.regions;
  try { regions = await loadRegions(sim); } catch (e) { status(`fidelity regions: ${e.detail ?? e.message}`, true); }
  fidelity.setRegions(regions);
  setState({ sim, regions }, { edit: true });
});

// Live tab (live.js): the server's live session flies the page's set A or B; a recording, once
// stored, joins the trajectory list and opens in the tuning view on a click
const live = new LiveTab({
  getSets: () => (S.a ? { a: paramsRef(S.a), b: S.b ? paramsRef(S.b) : null, names: S.a ? names() : {} } : null),
  getUnits: () => S.units,
  omct,
  onState: () => updateLive(S.t),
  onRecorded: async (e) => {
    await trajPanel.load(trajPanel.select.value);
    const div = document.createElement("div");
    div.className = "msg ok";
    div.innerHTML = `${escapeHtml(e.text)} <button type="button" class="btn" id="live-open-rec">Open in the tuning view</button>`;
    const box = document.getElementById("live-messages");
    box.innerHTML = "";
    box.append(div);
    div.querySelector("button").addEventListener("click", async () => {
      document.getElementById("tab-time").click();
      await trajPanel.reload(e.trajectory);
    });
  },
});
MT.live = live;

// ---------------------------------------------------------------------------------- start

async function main() {
  try {
    const [sims, sets] = await Promise.all([api.get("api/simulators"), fetchSets(), trajPanel.load()]);
    $("sim-select").innerHTML = sims.map((s) => `<option value="${escapeHtml(s.id)}">${escapeHtml(s.name ?? s.id)}</option>`).join("");
    const sim = sims.find((s) => s.id === "vms")?.id ?? sims[0]?.id ?? "vms";
    $("sim-select").value = sim;
    const regions = await loadRegions(sim);
    fidelity.setRegions(regions);
    viewer.init().then(() => sceneSoon(0));
    const traj = trajPanel.current;
    if (!traj) status("no trajectories stored yet: drop a CSV to begin");
    setState({ simulators: sims, sets, sim, regions, ...defaults(sets), traj });
  } catch (e) {
    status(`could not load: ${e.detail ?? e.message}`, true);
    MT.errors.push(String(e.detail ?? e.message));
  }
}

main();
