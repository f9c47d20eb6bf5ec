// The twelve-number parameter table (G and Omega per axis), synced both ways with the
// fidelity charts: editing a cell calls onEdit(axis, field, value); update() refreshes the
// cells after a drag (without stealing focus from a cell being typed in).

import { AXES, fmt } from "./units.js";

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
        inp.setAttribute("aria-label", `set A ${axis} ${field === "gain" ? "G" : "Omega"}`);
        inp.addEventListener("change", () => this._commit(inp));
        inp.addEventListener("keydown", (e) => { if (e.key === "Enter") { e.preventDefault(); this._commit(inp); } });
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

  _commit(inp) {
    const { axis, field } = inp.dataset;
    const v = Number(inp.value);
    const [lo, hi] = LIMITS[field];
    if (inp.value === "" || !Number.isFinite(v) || v < lo || v > hi) {
      inp.classList.add("invalid");
      inp.title = `${field === "gain" ? "G" : "Ω"} must be in [${lo}, ${hi}]`;
      return;
    }
    inp.classList.remove("invalid");
    inp.title = "";
    if (this.current?.axes[axis][field] === v) return;   // Enter then change: commit once
    this.onEdit(axis, field, v);
  }

  /** Refresh cells from set A / set B; `classes` maps axis -> fidelity level of set A. */
  update(setA, setB, classes) {
    this.current = setA;
    for (const axis of AXES) {
      for (const field of ["gain", "washout"]) {
        const inp = this.inputs[axis][field];
        const v = setA ? setA.axes[axis][field] : null;
        const text = v === null ? "" : String(Math.round(v * 1000) / 1000);
        if (inp.value !== text && !(document.activeElement === inp && Number(inp.value) === v)) inp.value = text;
        inp.classList.remove("invalid");
      }
      const c = this.cells[axis];
      const level = classes?.[axis] ?? "";
      c.fid.className = `badge ${level}`;
      c.fid.textContent = level;
      c.bg.textContent = setB ? fmt(setB.axes[axis].gain, 3) : "–";
      c.bw.textContent = setB ? fmt(setB.axes[axis].washout, 3) : "–";
    }
  }
}
