// The top bar's and the panels' small controls (split out of app.js): unit toggles, the RMS kind,
// the 3D view's set and expand buttons, and the two exports.

import { buildReport, download, paramSetJson, safeName } from "./export.js";

export function installControls({ S, setState, $, metrics, fidelity, omct, tradeoffPanel }) {
  for (const b of document.querySelectorAll(".seg button[data-unit]")) {
    b.addEventListener("click", () => setState({ units: { ...S.units, [b.dataset.unit]: b.dataset.value } }));
  }
  for (const b of document.querySelectorAll("#viewer-set button")) {
    b.addEventListener("click", () => setState({ view: b.dataset.set }));
  }
  for (const btn of document.querySelectorAll("#rms-kind button")) {
    btn.addEventListener("click", () => {
      for (const o of document.querySelectorAll("#rms-kind button")) o.classList.toggle("on", o === btn);
      const perceived = btn.dataset.kind === "perceived";
      $("rms-title").innerHTML = perceived
        ? `RMS perceived error <span class="sub">(sensed false cue: otolith force, canal rate)</span>`
        : `RMS acceleration error <span class="sub">(Fig. 12)</span>`;
      metrics.setKind(btn.dataset.kind);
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
        omct: () => omct.reportFigures(),
        tradeoff: tradeoffPanel.result,
        els: { fidT: $("fid-translation"), fidR: $("fid-rotation"), overlays: $("overlays"), travel: $("travel"),
               tradeoff: $("tradeoff-card").hidden ? null : $("tradeoff-plot") },
      });
      download(`motiontune-report-${safeName(S.traj?.name)}.html`, html, "text/html");
    } finally {
      btn.disabled = false;
    }
  });
}
