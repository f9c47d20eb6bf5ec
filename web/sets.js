// Parameter sets on the page: how a stored set is read, referred to in a request, picked first,
// edited one axis at a time, and shown in the A / B pickers (split out of app.js).

import * as api from "./api.js";
import { escapeHtml } from "./html.js";
import { paramSetJson } from "./export.js";

export const clone = (set) => (set ? JSON.parse(JSON.stringify(set)) : null);
export const UNSAVED = "__unsaved_b";

/** A set in a request: an unmodified stored set goes by id; an edited one is sent in full. */
export function paramsRef(set) {
  return set.id !== undefined && set.id !== null && !set.modified ? { id: set.id } : paramSetJson(set);
}

/** A stored parameter set as {id, name, axes, notes, origin, tilt?, initial_position_m?,
 *  schema_version?, provenance?}, whether the server wraps the section 4 JSON in `body` (its
 *  DocPublic form) or returns it flat.  Everything the set carries is kept, so that a dragged
 *  copy re-drives with the same residual tilt and start position. */
export function normaliseSet(doc) {
  const body = doc.body && doc.body.axes ? doc.body : doc;
  const set = { id: doc.id, name: doc.name ?? body.name, axes: clone(body.axes), notes: body.notes ?? "",
                origin: doc.origin ?? null };
  for (const k of ["tilt", "initial_position_m", "allow_gain_above_one", "schema_version", "provenance"]) {
    if (body[k] !== undefined && body[k] !== null) set[k] = clone(body[k]);
  }
  return set;
}

export async function fetchSets() {
  return (await api.get("api/parameter-sets")).map(normaliseSet);
}

/** The first screen: the Shuttle's standard set (A) against the shipped optimised set (B), as
 *  seeded by server/seed.py under fixed ids; without them, by name, as before. */
export function defaults(sets) {
  const byId = (id) => sets.find((s) => String(s.id) === id) ?? null;
  const std = byId("shuttle-standard") ?? sets.find((s) => /shuttle[-_ ]?standard/i.test(s.name)) ??
              sets.find((s) => /standard/i.test(s.name)) ?? sets[0];
  const other = byId("shuttle-optimised") ?? sets.find((s) => s !== std && /optim/i.test(s.name)) ??
                sets.find((s) => s !== std && /illustrative/i.test(s.name)) ?? sets.find((s) => s !== std);
  return { a: clone(std ?? null), aOrig: clone(std ?? null), b: clone(other ?? null) };
}

/** Set A with one axis moved (a new object: the store sees the change). */
export function withAxis(set, axis, gain, omega) {
  return { ...set, modified: true, axes: { ...set.axes, [axis]: { ...set.axes[axis], gain, washout: omega } } };
}

export function findSet(S, id) {
  return S.sets.find((s) => String(s.id) === String(id)) ?? null;
}

/** The A and B pickers for the state S (the "pickers" effect). */
export function drawPickers(S, changed, selA, selB, tradeoffPanel) {
  if (changed.has("sets")) {
    const opts = S.sets.map((s) => `<option value="${escapeHtml(s.id)}">${escapeHtml(s.name)}</option>`).join("");
    selA.innerHTML = opts;
    selB.innerHTML = `<option value="">(none)</option>` + opts;
  }
  const va = S.a?.id !== undefined && S.a?.id !== null ? String(S.a.id) : "";
  if (selA.value !== va) selA.value = va;
  // an unsaved set B (a trade-off point) is named in the picker, not shown as "(none)"
  const unsavedB = S.b && (S.b.id === undefined || S.b.id === null);
  selB.querySelector("option[data-unsaved]")?.remove();
  if (unsavedB) {
    const o = document.createElement("option");
    o.value = UNSAVED;
    o.dataset.unsaved = "1";
    o.textContent = `${S.b.name} (unsaved)`;
    selB.append(o);
  }
  const vb = unsavedB ? UNSAVED : S.b?.id !== undefined && S.b?.id !== null ? String(S.b.id) : "";
  if (selB.value !== vb) selB.value = vb;
  if (changed.has("b") && tradeoffPanel.picked !== null && S.b?.tradeoffMargin !== tradeoffPanel.picked) {
    tradeoffPanel.setPicked(S.b?.tradeoffMargin ?? null);
  }
  // the selected set A reads "(edited)" once it is
  for (const opt of selA.options) {
    const base = findSet(S, opt.value)?.name ?? opt.textContent;
    const text = S.a?.modified && opt.value === va ? `${base} (edited)` : base;
    if (opt.textContent !== text) opt.textContent = text;
  }
}

/** The set A / B pickers' and buttons' handlers: pick, revert A, swap A and B, save A as a copy. */
export function installSetControls({ S, setState, $, setMessage }) {
  $("set-a").addEventListener("change", () => {
    const a = clone(findSet(S, $("set-a").value));
    setState({ a, aOrig: clone(a) }, { edit: true });
  });
  $("set-b").addEventListener("change", () => {
    if ($("set-b").value === UNSAVED) return;
    setState({ b: clone(findSet(S, $("set-b").value)) }, { edit: true });
  });
  $("reset-a").addEventListener("click", () => setState({ a: clone(S.aOrig) }));
  $("swap-ab").addEventListener("click", () => {
    if (!S.b) return;
    setState({ a: clone(S.b), aOrig: clone(S.b), b: S.a });
  });
  $("save-a").addEventListener("click", async () => {
    const name = $("save-name").value.trim() || `${S.a.name} (copy)`;
    try {
      const saved = await api.post("api/parameter-sets", { ...paramSetJson(S.a), name });
      const sets = await fetchSets();
      const a = clone(sets.find((s) => String(s.id) === String(saved.id)) ?? normaliseSet(saved));
      setState({ sets, a, aOrig: clone(a) });
      setMessage("ok", `Saved set A as “${saved.name}”.`);
      $("save-name").value = "";
    } catch (e) {
      setMessage("error", `Could not save: ${e.detail ?? e.message}`);
    }
  });
}

/** An optimisation job's result: the store's new set, loaded as set ``slot`` (A: the old A becomes B). */
export async function loadOptimized(job, slot, { S, setState, setMessage, groupPanel }) {
  const r = job.result ?? {};
  const sets = await fetchSets();
  const found = r.parameter_set_id !== undefined && r.parameter_set_id !== null
    ? sets.find((s) => String(s.id) === String(r.parameter_set_id)) : null;
  if (!found) { setState({ sets }); setMessage("error", "The job finished but its parameter set is not in the store."); return; }
  const patch = { sets, atBounds: { ...S.atBounds, [String(found.id)]: [...(r.at_bounds ?? [])] } };
  if (slot === "A") Object.assign(patch, { b: clone(S.a), a: clone(found), aOrig: clone(found) });
  else patch.b = clone(found);
  setState(patch, { edit: true });
  setMessage("ok", `Optimised set “${found.name}” saved and loaded as set ${slot}.`);
  if (r.group && S.group && r.group.id === S.group.id) {
    const held = r.held_out ?? [];
    const prefix = `${S.group.name} / `;
    const bad = held.filter((m) => !m.feasible).map((m) => (m.name.startsWith(prefix) ? m.name.slice(prefix.length) : m.name));
    groupPanel.message(bad.length ? "error" : "ok",
      `Robust (${r.robust?.mode ?? "mean"}) set over ${(r.members ?? []).length} members` +
      (held.length ? (bad.length ? `: past the travel margin ${r.margin ?? ""} on held-out ${bad.join(", ")}.`
        : `: inside the travel margin on ${held.length === 1 ? "the held-out member" : `all ${held.length} held-out members`}.`) : "."));
  }
}
