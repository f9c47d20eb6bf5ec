// The twelve-number parameter table (G and Omega per axis), synced both ways with the
// fidelity charts: editing a cell calls onEdit(axis, field, value); update() refreshes the
// cells after a drag (without stealing focus from a cell being typed in).
//
// Below it, read-only, what else a set may carry: its residual-tilt settings and the cab's
// initial position (applied over the simulator's; "sim" = the simulator's own).  Parameters an
// optimisation left at a search bound are flagged (⚑) in both tables.

import { AXES, fmt, label, toDisplay } from "./units.js";
import { check, clearError, hasError, showError } from "./validate.js";

const FLAG = "⚑";
const BOUND_TITLE = "at a search bound of the optimisation that made this set: the optimum may lie beyond it";

/** Rows of the extras table: [bound name, label, getter(set) -> SI value or undefined, display kind]. */
const EXTRAS = [
  ["tilt.surge.lowpass_omega_rad_s", "tilt surge low-pass ω", (s) => s.tilt?.surge?.lowpass_omega_rad_s, "omega"],
  ["tilt.surge.max_tilt_rad", "tilt surge max", (s) => s.tilt?.surge?.max_tilt_rad, "pitch"],
  ["tilt.sway.lowpass_omega_rad_s", "tilt sway low-pass ω", (s) => s.tilt?.sway?.lowpass_omega_rad_s, "omega"],
  ["tilt.sway.max_tilt_rad", "tilt sway max", (s) => s.tilt?.sway?.max_tilt_rad, "roll"],
  ["initial_position.surge", "start surge", (s) => s.initial_position_m?.surge, "surge"],
  ["initial_position.sway", "start sway", (s) => s.initial_position_m?.sway, "sway"],
  ["initial_position.heave", "start heave", (s) => s.initial_position_m?.heave, "heave"],
];

function unitOf(kind, units) {
  return kind === "omega" ? "rad/s" : label(kind, "position", units);
}

function shown(v, kind, units) {
  if (v === undefined || v === null) return null;
  return kind === "omega" ? v : toDisplay(v, kind, "position", units);
}

const LIMITS = { gain: [0.001, 1], washout: [0, 20] };

export class ParamsTable {
  constructor(tbody, onEdit) {
    this.tbody = tbody;
    this.onEdit = onEdit;
    this.inputs = {};
    this.cells = {};
    for (const axis of AXES) {
      const tr = document.createElement("tr");
      tr.dataset.axis = axis;
      const th = document.createElement("td");
      th.textContent = axis;
      tr.append(th);
      this.inputs[axis] = {};
      for (const field of ["gain", "washout"]) {
        const td = document.createElement("td");
        const inp = document.createElement("input");
        inp.type = "number";
        inp.step = "0.01";
        inp.min = String(LIMITS[field][0]);
        inp.max = String(LIMITS[field][1]);
        inp.dataset.axis = axis;
        inp.dataset.field = field;
        inp.dataset.key = `${axis}-${field}`;
        inp.setAttribute("aria-label", `set A ${axis} ${field === "gain" ? "G" : "Omega"}`);
        inp.addEventListener("change", () => this._commit(inp));
        inp.addEventListener("keydown", (e) => { if (e.key === "Enter") { e.preventDefault(); this._commit(inp); } });
        inp.addEventListener("blur", () => { if (hasError(inp)) inp.value = this._kept(axis, field); });
        td.append(inp);
        tr.append(td);
        this.inputs[axis][field] = inp;
      }
      const fid = document.createElement("td");
      fid.innerHTML = '<span class="badge"></span>';
      const bg = document.createElement("td"); bg.className = "b";
      const bw = document.createElement("td"); bw.className = "b";
      tr.append(fid, bg, bw);
      this.cells[axis] = { fid: fid.firstChild, bg, bw };
      tbody.append(tr);
    }
  }

  _kept(axis, field) {
    const v = this.current?.axes[axis][field];
    return v === undefined || v === null ? "" : String(Math.round(v * 1000) / 1000);
  }

  _commit(inp) {
    const { axis, field } = inp.dataset;
    const [lo, hi] = LIMITS[field];
    const spec = { min: lo, max: hi, name: field === "gain" ? `${axis} G` : `${axis} Ω`, unit: field === "gain" ? "" : "rad/s" };
    const r = check(inp.value, spec);
    if (!r.ok) {
      showError(inp, r.message, this._kept(axis, field));
      return;
    }
    clearError(inp);
    const v = r.value;
    if (this.current?.axes[axis][field] === v) return;   // Enter then change: commit once
    this.onEdit(axis, field, v);
  }

  /** Refresh cells from set A / set B; `classes` maps axis -> fidelity level of set A;
   *  `bounds` = {a: [...], b: [...]} names of parameters at a search bound ("surge.gain", ...). */
  update(setA, setB, classes, bounds = { a: [], b: [] }, units = null) {
    this._lastSet = this.current;
    this.current = setA;
    const ba = new Set(bounds.a ?? []), bb = new Set(bounds.b ?? []);
    for (const axis of AXES) {
      for (const field of ["gain", "washout"]) {
        const inp = this.inputs[axis][field];
        const v = setA ? setA.axes[axis][field] : null;
        const text = v === null ? "" : String(Math.round(v * 1000) / 1000);
        // a field showing a validation message keeps it (and the typed text while focused) while the
        // value in use is still the one the message says was kept (a refresh with an equal set A,
        // e.g. after the sets are re-fetched, must not wipe it)
        const invalid = hasError(inp) && (inp.dataset.kept !== undefined ? inp.dataset.kept === text
                                                                         : this.current === this._lastSet);
        // never overwrite what the user is typing (a focused cell whose text is not what we last wrote)
        const typing = document.activeElement === inp && inp.value !== (inp.dataset.shown ?? inp.value);
        if (!invalid && !typing && inp.value !== text && !(document.activeElement === inp && Number(inp.value) === v)) {
          inp.value = text;
        }
        if (!invalid && !typing) inp.dataset.shown = text;
        if (!invalid) clearError(inp);
        const at = ba.has(`${axis}.${field}`);
        inp.classList.toggle("at-bound", at);
        if (!invalid) inp.title = at ? BOUND_TITLE : "";
        inp.parentElement.dataset.bound = at ? "1" : "";
      }
      const c = this.cells[axis];
      const level = classes?.[axis] ?? "";
      c.fid.className = `badge ${level}`;
      c.fid.textContent = level;
      for (const [cell, field] of [[c.bg, "gain"], [c.bw, "washout"]]) {
        const at = bb.has(`${axis}.${field}`);
        cell.textContent = setB ? (at ? `${FLAG} ` : "") + fmt(setB.axes[axis][field], 3) : "–";
        cell.classList.toggle("at-bound", !!setB && at);
        cell.title = setB && at ? BOUND_TITLE : "";
      }
    }
    if (this.extras) this._extras(setA, setB, ba, bb, units ?? { length: "ft", angle: "deg" });
  }

  /** The tilt / initial-position table (tbody element). */
  attachExtras(tbody) { this.extras = tbody; }

  _extras(setA, setB, ba, bb, units) {
    const rows = EXTRAS.filter(([, , get]) => (setA && get(setA) !== undefined) || (setB && get(setB) !== undefined));
    if (!rows.length) {
      this.extras.innerHTML = `<tr><td colspan="3" class="muted">both sets use the simulator's residual tilt and start position</td></tr>`;
      return;
    }
    const cell = (set, name, get, kind, marks, cls) => {
      if (!set) return `<td class="${cls}">–</td>`;
      const v = shown(get(set), kind, units);
      const at = marks.has(name);
      return `<td class="${cls}${at ? " at-bound" : ""}" data-param="${name}"${at ? ` title="${BOUND_TITLE}"` : ""}>` +
        (v === null ? `<span class="muted">sim</span>` : `${at ? `${FLAG} ` : ""}${fmt(v, 3)}`) + `</td>`;
    };
    this.extras.innerHTML = rows.map(([name, text, get, kind]) =>
      `<tr data-param="${name}"><td>${text} <span class="muted">[${unitOf(kind, units)}]</span></td>` +
      cell(setA, name, get, kind, ba, "a") + cell(setB, name, get, kind, bb, "b") + `</tr>`).join("");
  }
}
