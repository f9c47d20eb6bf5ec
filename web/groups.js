// Group view (a trajectory group picked in the trajectory panel): every member driven with set A
// and set B (POST /api/groups/{id}/evaluate, one call per set), as a strip plot — E_MC and the
// largest travel (run or settling tail, fraction of the limit) per member, A and B side by side,
// held-out members hollow, the band past the travel margin red — and a table that compares A and
// B member by member (the weighted mean over the tuning members in its last row).

import { COLORS, PLOT_CONFIG } from "./plots.js";
import { fmt } from "./units.js";
import { escapeHtml as esc } from "./html.js";

export class GroupPanel {
  constructor({ card, name, sub, strip, table, messages }) {
    Object.assign(this, { card, nameEl: name, subEl: sub, strip, table, messages });
  }

  hide() {
    this.card.hidden = true;
  }

  message(kind, text) {
    this.messages.innerHTML = text ? `<div class="msg ${kind}">${esc(text)}</div>` : "";
  }

  /** group: GET /api/groups/{id}; ev: {a, b} evaluate answers (b may be null); names {a, b}. */
  render(group, ev, names, margin) {
    this.card.hidden = false;
    this.nameEl.textContent = `“${group.name}”`;
    this.subEl.textContent = `${group.n_tuning} tuning + ${group.n_held_out} held-out members · travel margin ${fmt(margin, 3)}`;
    if (!ev?.a) { this.table.innerHTML = ""; return Promise.resolve(); }
    const a = ev.a, b = ev.b ?? null;
    const over = (x) => x !== null && x !== undefined && x > margin + 1e-12;
    const cell = (v, digits, bad) => `<td class="${bad ? "over" : ""}">` +
      `${v === null || v === undefined ? "–" : fmt(v, digits)}${bad ? " ✕" : ""}</td>`;
    const prefix = `${group.name} / `;
    const short = (n) => (n.startsWith(prefix) && n.length > prefix.length ? n.slice(prefix.length) : n);
    const ok = (f) => (f ? `<span class="better">✓</span>` : `<span class="worse">✕</span>`);
    const rows = a.members.map((m, i) => {
      const mb = b?.members?.[i] ?? null;
      const cls = m.held_out ? "held" : "";
      return `<tr class="${cls}" data-member="${esc(m.trajectory)}" data-held-out="${m.held_out ? 1 : 0}">` +
        `<td title="${esc(m.name)}">${esc(short(m.name))}${m.held_out ? ` <span class="chip">held out</span>` : ""}</td>` +
        cell(m.emc, 4, false) + (b ? cell(mb?.emc, 4, false) : "") +
        cell(m.max_travel, 3, over(m.max_travel)) + (b ? cell(mb?.max_travel, 3, over(mb?.max_travel)) : "") +
        `<td>${ok(m.feasible)}${b ? ` / ${ok(mb?.feasible)}` : ""}</td></tr>`;
    }).join("");
    const feas = (e) => `${e.members.filter((m) => m.feasible).length}/${e.members.length}`;
    this.table.innerHTML =
      `<thead><tr><th>member</th><th class="a">E<sub>MC</sub> A</th>${b ? `<th class="b">E<sub>MC</sub> B</th>` : ""}` +
      `<th class="a">max travel A</th>${b ? `<th class="b">max travel B</th>` : ""}<th>feasible A${b ? " / B" : ""}</th></tr></thead>` +
      `<tbody>${rows}</tbody>` +
      `<tfoot><tr class="mean"><td title="weighted mean E_MC and largest travel over the tuning members; feasible: all members">tuning: mean · max</td>${cell(a.mean.emc, 4, false)}${b ? cell(b.mean.emc, 4, false) : ""}` +
      `${cell(a.max_travel, 3, over(a.max_travel))}${b ? cell(b.max_travel, 3, over(b.max_travel)) : ""}` +
      `<td>${feas(a)}${b ? ` · ${feas(b)}` : ""}</td></tr></tfoot>`;
    return this._strip(a, b, names, margin);
  }

  _strip(a, b, names, margin) {
    const prefix = `${a.group?.name ?? ""} / `;
    const labels = a.members.map((m) => {
      const n = m.name.startsWith(prefix) ? m.name.slice(prefix.length) : m.name;
      return m.held_out ? `${n} (held out)` : n;
    }).map((l, i, all) => (all.indexOf(l) !== i ? `${l} #${i + 1}` : l));  // one row per member, names may repeat
    const data = [];
    const sets = [["a", a, names.a, "circle"], ...(b ? [["b", b, names.b, "diamond"]] : [])];
    for (const [who, e, nm, sym] of sets) {
      const symbols = e.members.map((m) => (m.held_out ? `${sym}-open` : sym));
      data.push({ type: "scatter", mode: "markers", name: `${who.toUpperCase()} · ${nm}`, x: e.members.map((m) => m.emc),
                  y: labels, xaxis: "x", yaxis: "y", marker: { color: COLORS[who], size: 9, symbol: symbols, line: { width: 2, color: COLORS[who] } },
                  hovertemplate: `set ${who.toUpperCase()} %{y}: E_MC %{x:.4g}<extra></extra>` });
      data.push({ type: "scatter", mode: "markers", name: `${who.toUpperCase()} travel`, x: e.members.map((m) => m.max_travel),
                  y: labels, xaxis: "x2", yaxis: "y2", marker: { color: COLORS[who], size: 9, symbol: symbols, line: { width: 2, color: COLORS[who] } },
                  hovertemplate: `set ${who.toUpperCase()} %{y}: max travel %{x:.3f} of the limit<extra></extra>` });
    }
    const emax = Math.max(1e-9, ...sets.flatMap(([, e]) => e.members.map((m) => m.emc ?? 0)));
    const tmax = Math.max(1.1, margin * 1.1, ...sets.flatMap(([, e]) => e.members.map((m) => (m.max_travel ?? 0) * 1.05)));
    const layout = {
      margin: { l: 8, r: 12, t: 24, b: 34 }, height: Math.max(160, 40 + 22 * labels.length),
      paper_bgcolor: "#ffffff", plot_bgcolor: "#ffffff", showlegend: false, font: { size: 11, color: "#233042" },
      xaxis: { domain: [0, 0.47], range: [-0.04 * emax, 1.08 * emax], title: { text: "E_MC", standoff: 2 },
               gridcolor: "#eef1f5", zeroline: false },
      yaxis: { autorange: "reversed", gridcolor: "#eef1f5", automargin: true },
      xaxis2: { domain: [0.53, 1], anchor: "y2", range: [-0.03 * tmax, tmax], title: { text: "max travel / limit (run and tail)", standoff: 2 },
                gridcolor: "#eef1f5", zeroline: false },
      yaxis2: { anchor: "x2", autorange: "reversed", showticklabels: false, gridcolor: "#eef1f5", matches: "y" },
      shapes: [
        { type: "rect", xref: "x2", yref: "y2 domain", x0: margin, x1: tmax, y0: 0, y1: 1, fillcolor: "rgba(179, 38, 30, 0.10)", line: { width: 0 }, layer: "below" },
        { type: "line", xref: "x2", yref: "y2 domain", x0: margin, x1: margin, y0: 0, y1: 1, line: { color: "#b3261e", width: 1.2, dash: "dot" } },
      ],
      annotations: [
        { text: "E<sub>MC</sub> per member", xref: "x domain", yref: "paper", x: 0, y: 1.01, xanchor: "left", yanchor: "bottom", showarrow: false },
        { text: `travel used · past the margin ${fmt(margin, 3)} in red`, xref: "x2 domain", yref: "paper", x: 0, y: 1.01, xanchor: "left", yanchor: "bottom", showarrow: false },
      ],
    };
    return Plotly.react(this.strip, data, layout, PLOT_CONFIG);
  }
}
