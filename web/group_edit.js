// Making and deleting a trajectory group from the trajectory card.  "New group…" opens an inline
// form: a name, a description, a checklist of the stored trajectories (each with a "held out"
// toggle) and a drop zone for several CSVs at once, each uploaded (POST /api/trajectories, with the
// card's column mapping) and ticked as a member.  Create posts the group (POST /api/groups); a
// refusal (name in use, no member, every member held out, ...) is shown next to the field the
// server names, and nothing is stored.  On success the picker lists and selects the new group.
// "Delete group" (shown while a group is picked) asks inline, deletes the group only (its
// trajectories stay) and the picker falls back to the first trajectory.

import * as api from "./api.js";
import { escapeHtml as esc } from "./html.js";

export class GroupEditor {
  /** els: ids of the controls in index.html (see the trajectory card); panel: the TrajectoryPanel. */
  constructor(els, panel) {
    Object.assign(this, els);
    this.panel = panel;
    this.uploaded = false;   // a CSV was stored while the form was open: refresh the picker on close
    this.newButton.addEventListener("click", () => (this.form.hidden ? this.open() : this.close()));
    this.cancelButton.addEventListener("click", () => this.close());
    this.form.addEventListener("submit", (e) => { e.preventDefault(); this.create(); });
    this.filesButton.addEventListener("click", () => this.fileInput.click());
    this.fileInput.addEventListener("change", () => {
      const files = [...this.fileInput.files];
      this.fileInput.value = "";
      this.uploadAll(files);
    });
    for (const ev of ["dragenter", "dragover"]) {
      this.dropzone.addEventListener(ev, (e) => { e.preventDefault(); this.dropzone.classList.add("over"); });
    }
    for (const ev of ["dragleave", "drop"]) {
      this.dropzone.addEventListener(ev, (e) => { e.preventDefault(); this.dropzone.classList.remove("over"); });
    }
    this.dropzone.addEventListener("drop", (e) => this.uploadAll([...(e.dataTransfer?.files ?? [])]));
    // ticking "held out" ticks the member too; unticking the member clears "held out"
    this.members.addEventListener("change", (e) => {
      const row = e.target.closest(".member");
      if (!row) return;
      const pick = row.querySelector(".m-pick"), held = row.querySelector(".m-held");
      if (e.target === held && held.checked) pick.checked = true;
      if (e.target === pick && !pick.checked) held.checked = false;
      this._fieldMessage(this.membersMsg, "");
    });
    this.nameInput.addEventListener("input", () => this._fieldMessage(this.nameMsg, ""));
    this.deleteButton.addEventListener("click", () => this.askDelete());
    this.confirmNo.addEventListener("click", () => { this.confirm.hidden = true; });
    this.confirmYes.addEventListener("click", () => this.deleteGroup());
    panel.listeners.push((g) => this._picked(g));
  }

  _picked(group) {
    this.deleteButton.hidden = !group;
    this.confirm.hidden = true;
  }

  _fieldMessage(el, text) {
    el.textContent = text;
    el.hidden = !text;
  }

  _row(t, { checked = false, held = false, fresh = false } = {}) {
    const div = document.createElement("div");
    div.className = `member${fresh ? " fresh" : ""}`;
    div.dataset.id = String(t.id);
    div.innerHTML =
      `<label class="m-name" title="${esc(t.name)}"><input type="checkbox" class="m-pick"${checked ? " checked" : ""}> ` +
      `${esc(t.name)}${fresh ? ` <span class="chip">uploaded</span>` : ""}</label>` +
      `<label class="m-held-label"><input type="checkbox" class="m-held"${held ? " checked" : ""}> held out</label>`;
    return div;
  }

  async open() {
    this.form.hidden = false;
    this.newButton.setAttribute("aria-expanded", "true");
    this.nameInput.value = "";
    this.descInput.value = "";
    this.uploadMsgs.innerHTML = "";
    this.panel.messages.innerHTML = "";   // an old "Created ..." would read as this form's answer
    for (const el of [this.nameMsg, this.membersMsg, this.formMsg]) this._fieldMessage(el, "");
    this.members.innerHTML = `<div class="hint">loading the stored trajectories…</div>`;
    try {
      const items = await api.get("api/trajectories");
      this.members.innerHTML = "";
      for (const t of items) this.members.append(this._row(t));
      if (!items.length) this.members.innerHTML = `<div class="hint">no trajectories stored yet: drop CSVs below</div>`;
    } catch (e) {
      this.members.innerHTML = "";
      this._fieldMessage(this.membersMsg, `could not list the trajectories: ${e.detail ?? e.message}`);
    }
    this.nameInput.focus();
  }

  async close() {
    this.form.hidden = true;
    this.newButton.setAttribute("aria-expanded", "false");
    if (this.uploaded) {
      // trajectories uploaded in the form are stored: list them, keep what is picked
      this.uploaded = false;
      await this.panel.load(this.panel.select.value);
    }
  }

  /** Upload each CSV (one after the other, the card's column mapping); each stored one is ticked. */
  async uploadAll(files) {
    for (const file of files) {
      const pending = document.createElement("div");
      pending.className = "msg ok";
      pending.innerHTML = `Uploading <b>${esc(file.name)}</b>…`;
      this.uploadMsgs.append(pending);
      const form = new FormData();
      form.append("file", file, file.name);
      form.append("name", file.name.replace(/\.[^.]+$/, ""));
      if (this.panel.mapping?.value) form.append("mapping", this.panel.mapping.value);
      try {
        const t = await api.request("api/trajectories", { method: "POST", form });
        this.uploaded = true;
        this.members.querySelector(".hint")?.remove();
        this.members.append(this._row(t, { checked: true, fresh: true }));
        pending.innerHTML = `Stored <b>${esc(t.name)}</b>: ${Number(t.duration_s).toFixed(1)} s at ` +
          `${Number(t.rate_hz).toFixed(0)} Hz, ticked as a member.`;
        for (const w of t.warnings ?? []) {
          const div = document.createElement("div");
          div.className = "msg warning";
          div.textContent = `Warning (${file.name}): ${w}`;
          this.uploadMsgs.append(div);
        }
      } catch (e) {
        pending.className = "msg error";
        const status = e.status === 413 ? "File too large" : `Upload rejected${e.status ? ` (${e.status})` : ""}`;
        pending.innerHTML = `<b>${esc(file.name)} — ${status}:</b> ${esc(e.detail ?? e.message)}`;
      }
    }
  }

  /** The members in checklist order: ticked rows, with their held-out flag. */
  chosen() {
    return [...this.members.querySelectorAll(".member")]
      .filter((row) => row.querySelector(".m-pick").checked)
      .map((row) => ({ trajectory: row.dataset.id, held_out: row.querySelector(".m-held").checked }));
  }

  async create() {
    for (const el of [this.nameMsg, this.membersMsg, this.formMsg]) this._fieldMessage(el, "");
    const body = { name: this.nameInput.value.trim(), description: this.descInput.value.trim(), members: this.chosen() };
    this.createButton.disabled = true;
    try {
      const g = await api.post("api/groups", body);
      this.uploaded = false;
      this.form.hidden = true;
      this.newButton.setAttribute("aria-expanded", "false");
      await this.panel.reload(`group:${g.id}`);
      this.panel.messages.innerHTML = "";
      this.panel.show("ok", `Created the group <b>${esc(g.name)}</b>: ${g.n_tuning} tuning + ${g.n_held_out} held-out members.`);
    } catch (e) {
      // the server names the field first ("name: ...", "members[1].trajectory: ...")
      const text = e.detail ?? e.message;
      const el = /^name\b/.test(text) ? this.nameMsg : /^members\b/.test(text) ? this.membersMsg : this.formMsg;
      this._fieldMessage(el, e.status ? `${text} (${e.status})` : text);
    } finally {
      this.createButton.disabled = false;
    }
  }

  askDelete() {
    const g = this.panel.group;
    if (!g) return;
    this.confirmText.innerHTML = `Delete the group <b>${esc(g.name)}</b>? Its ${g.members.length} trajectories stay stored.`;
    this.confirm.hidden = false;
    this.confirmNo.focus();
  }

  async deleteGroup() {
    const g = this.panel.group;
    this.confirm.hidden = true;
    if (!g) return;
    this.panel.messages.innerHTML = "";
    try {
      await api.del(`api/groups/${encodeURIComponent(g.id)}`);
      await this.panel.reload(null, { first: true });
      this.panel.show("ok", `Deleted the group <b>${esc(g.name)}</b>; its trajectories stay.`);
    } catch (e) {
      this.panel.show("error", `<b>Group not deleted${e.status ? ` (${e.status})` : ""}:</b> ${esc(e.detail ?? e.message)}`);
    }
  }
}
