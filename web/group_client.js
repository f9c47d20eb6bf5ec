// The group view's client (split out of app.js): once the state settles (after a release, not per
// drag move) every member of the picked group is driven with A and B; the latest request wins.

import * as api from "./api.js";

export function installGroupView({ S, store, $, groupPanel, names, paramsRef, MT }) {
  let groupSeq = 0, groupTimer = null, groupPending = false;
  MT.groupEvals = 0;
  store.subscribe(["group", "a", "b", "sim", "weights", "margin"], function groupView(_s, changed, meta) {
    $("opt-robust-row").hidden = !S.group;
    if (!S.group) { clearTimeout(groupTimer); groupSeq += 1; groupPending = false; groupPanel.hide(); return; }
    if (changed.has("group")) { groupPanel.message("", ""); groupPanel.render(S.group, null, names(), S.margin); }
    if (meta.phase === "move" || !S.a) return;
    clearTimeout(groupTimer);
    const seq = ++groupSeq;
    groupPending = true;
    groupTimer = setTimeout(async () => {
      const g = S.group, body = (set) => ({ params: paramsRef(set), simulator: S.sim, weights: S.weights, margin: S.margin });
      try {
        const [a, b] = await Promise.all([api.post(`api/groups/${encodeURIComponent(g.id)}/evaluate`, body(S.a)),
                                          S.b ? api.post(`api/groups/${encodeURIComponent(g.id)}/evaluate`, body(S.b)) : null]);
        if (seq !== groupSeq) return;
        store.setState({ groupEval: { a, b } });
        await groupPanel.render(g, { a, b }, names(), S.margin);
        MT.groupEvals += 1;
        groupPending = false;
      } catch (e) {
        if (seq !== groupSeq) return;
        groupPending = false;
        groupPanel.message("error", `group evaluation failed: ${e.detail ?? e.message}`);
        MT.errors.push(String(e.detail ?? e.message));
      }
    }, 150);
  });
  // tests: the group view shows the state asked for last
  MT.groupSettled = () => !!S.group && !!S.groupEval && !groupPending && !$("group-card").hidden;
}
