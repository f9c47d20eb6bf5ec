// Trajectory panel: pick a stored trajectory or a trajectory group (optgroup "groups", values
// "group:<id>"), or upload a CSV by drag-and-drop or the file picker.  Server errors (which name
// the row, the column and the fix) and warnings are shown inline under the drop zone.  Picking a
// group calls onSelect(first tuning member, group): the overlays show that member.
// group_edit.js makes and deletes groups through listeners (every selection) and reload(value).

import * as api from "./api.js";
import { escapeHtml as esc } from "./html.js";


export class TrajectoryPanel {
  constructor({ select, meta, dropzone, fileInput, fileButton, messages, mapping }, onSelect) {
    Object.assign(this, { select, meta, dropzone, fileInput, fileButton, messages, mapping, onSelect });
    this.items = [];
    this.groups = [];
    this.listeners = [];   // called with the picked group (or null) on every selection
    select.addEventListener("change", () => this._selected(true));
    fileButton.addEventListener("click", () => fileInput.click());
    dropzone.addEventListener("keydown", (e) => { if (e.key === "Enter" || e.key === " ") fileInput.click(); });
    fileInput.addEventListener("change", () => {
      if (fileInput.files.length) this.upload(fileInput.files[0]);
      fileInput.value = "";
    });
    for (const ev of ["dragenter", "dragover"]) {
      dropzone.addEventListener(ev, (e) => { e.preventDefault(); dropzone.classList.add("over"); });
    }
    for (const ev of ["dragleave", "drop"]) {
      dropzone.addEventListener(ev, (e) => { e.preventDefault(); dropzone.classList.remove("over"); });
    }
    dropzone.addEventListener("drop", (e) => {
      const f = e.dataTransfer?.files?.[0];
      if (f) this.upload(f);
    });
    // a file dropped anywhere else must not navigate the page away
    window.addEventListener("dragover", (e) => e.preventDefault());
    window.addEventListener("drop", (e) => e.preventDefault());
  }

  /** The picked group (or null). */
  get group() {
    const v = this.select.value;
    return v.startsWith("group:") ? this.groups.find((g) => `group:${g.id}` === v) ?? null : null;
  }

  /** The picked trajectory; for a group its nominal member (the first one not held out). */
  get current() {
    const g = this.group;
    if (g) {
      const m = g.members.find((x) => !x.held_out) ?? g.members[0];
      return m ? { id: m.trajectory, name: m.name, filename: m.filename, duration_s: m.duration_s,
                   rate_hz: m.rate_hz, n: m.n } : null;
    }
    return this.items.find((t) => String(t.id) === this.select.value) ?? null;
  }

  async load(preferId = null) {
    const [items, groups] = await Promise.all([api.get("api/trajectories"), api.get("api/groups").catch(() => [])]);
    this.items = items;
    this.groups = groups;
    const trajOpts = this.items.map((t) => `<option value="${esc(t.id)}">${esc(t.name)}</option>`).join("");
    const groupOpts = this.groups.map((g) => `<option value="group:${esc(g.id)}">${esc(g.name)} ` +
      `(${g.n_tuning} + ${g.n_held_out} held out)</option>`).join("");
    this.select.innerHTML = groupOpts
      ? `<optgroup label="trajectories">${trajOpts}</optgroup><optgroup label="groups">${groupOpts}</optgroup>`
      : trajOpts;
    const pick = preferId !== null ? String(preferId)
      : (this.items.find((t) => /shuttle/i.test(t.name)) ?? this.items[0])?.id;
    if (pick !== undefined) this.select.value = String(pick);
    this._selected(false);
  }

  _selected(notify) {
    const t = this.current, g = this.group;
    this.meta.textContent = g
      ? `group · ${g.n_tuning} tuning + ${g.n_held_out} held-out members · showing ${t?.name ?? "–"}`
      : t ? `${Number(t.duration_s).toFixed(1)} s · ${Number(t.rate_hz).toFixed(0)} Hz · ${t.n} samples`
        : "no trajectory";
    for (const f of this.listeners) f(g);
    if (notify && t) this.onSelect(t, g);
  }

  /** Refresh the list, pick `value` (an id or "group:<id>"; with first, the first trajectory) and
   * tell the page, as a pick by hand does. */
  async reload(value, { first = false } = {}) {
    await this.load(first ? null : value);
    if (first && this.items.length) this.select.value = String(this.items[0].id);
    this._selected(true);
  }

  show(kind, html) {
    const div = document.createElement("div");
    div.className = `msg ${kind}`;
    div.innerHTML = html;
    this.messages.append(div);
    return div;
  }

  async upload(file) {
    this.messages.innerHTML = "";
    const pending = this.show("ok", `Uploading <b>${esc(file.name)}</b>…`);
    const form = new FormData();
    form.append("file", file, file.name);
    form.append("name", file.name.replace(/\.[^.]+$/, ""));
    if (this.mapping?.value) form.append("mapping", this.mapping.value);
    try {
      const t = await api.request("api/trajectories", { method: "POST", form });
      // refresh the list and select the new trajectory first, so the page is consistent when
      // the confirmation appears
      await this.load(t.id);
      pending.remove();
      this.show("ok", `Loaded <b>${esc(t.name)}</b>: ${Number(t.duration_s).toFixed(1)} s at ${Number(t.rate_hz).toFixed(0)} Hz.`);
      for (const w of t.warnings ?? []) this.show("warning", `Warning: ${esc(w)}`);
      this.onSelect(this.current, null);
    } catch (e) {
      pending.remove();
      const status = e.status === 413 ? "File too large" : `Upload rejected${e.status ? ` (${e.status})` : ""}`;
      this.show("error", `<b>${status}:</b> ${esc(e.detail ?? e.message)}`);
    }
  }
}
