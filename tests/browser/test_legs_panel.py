"""The hexapod part of the dashboard: the leg-stroke panel and the leg use in the metric cards
(real server, real Chromium).  Hidden for the per-axis ``vms``, shown for ``hexapod``."""

from __future__ import annotations

import pytest
from mt_browser import open_dashboard, shot, wait_js

pytestmark = [pytest.mark.browser, pytest.mark.timeout(300)]

FT = 0.3048
LEGS = [f"leg{i}" for i in range(1, 7)]

# what the leg panel shows, read from plotly's own data (display units: ft by default)
PANEL = """() => {
  const el = document.getElementById("legs"), card = document.getElementById("legs-card");
  const data = el.data || [];
  return {
    hidden: card.hidden, visible: card.offsetParent !== null, height: el.getBoundingClientRect().height,
    a: data.filter((t) => /^set A leg/.test(t.name)).map((t) => ({ name: t.name, y: Array.from(t.y),
                                                                  yaxis: t.yaxis, dash: t.line.dash })),
    b: data.filter((t) => /^set B leg/.test(t.name)).map((t) => ({ name: t.name, n: t.y.length, yaxis: t.yaxis,
                                                                  dash: t.line.dash })),
    limits: data.filter((t) => t.name === "stroke limit").map((t) => ({ yaxis: t.yaxis, y: t.y[0], dash: t.line.dash })),
    tailBands: (el.layout?.shapes || []).filter((s) => s.name === "settling tail").length,
  };
}"""


def _select(page, sim: str) -> None:  # type: ignore[no-untyped-def]
    page.select_option("#sim-select", sim)
    wait_js(page, """(sim) => { const m = window.__mt;
      return m.state.drive && m.state.drive.simulatorId === sim && !m.drive.busy; }""", sim, timeout=60_000)


def test_leg_panel_and_leg_use_follow_the_simulator(page, mt_server) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    assert page.evaluate("window.__mt.state.sim") == "vms"
    assert page.evaluate(PANEL)["hidden"] is True
    assert page.evaluate("document.getElementById('leg-table').hidden") is True

    _select(page, "hexapod")
    wait_js(page, "() => !document.getElementById('legs-card').hidden && (document.getElementById('legs').data || []).length > 0",
            timeout=30_000)
    d = page.evaluate("""() => { const d = window.__mt.state.drive;
      return { legs: d.legs, tail: d.tail.time.length, ctail: d.compare?.legs?.tail != null, m: d.metrics.legs,
               mb: d.compare?.metrics?.legs, margin: d.metrics.margin }; }""")
    p = page.evaluate(PANEL)
    assert p["visible"] and p["height"] > 200
    # six A traces, one per subplot, each the leg's run + tail history in ft
    assert sorted(t["name"] for t in p["a"]) == [f"set A {leg}" for leg in LEGS]
    assert len({t["yaxis"] for t in p["a"]}) == 6
    for t in p["a"]:
        leg = t["name"].split()[-1]
        want = [v / FT for v in d["legs"]["length"][leg] + d["legs"]["tail"][leg]]
        assert t["y"] == pytest.approx(want, rel=1e-12), leg
    # set B dashed, over run and tail too
    assert len(p["b"]) == 6 and all(t["dash"] == "dash" for t in p["b"])
    assert {t["n"] for t in p["b"]} == {len(d["legs"]["length"]["leg1"]) + (d["tail"] if d["ctail"] else 0)}
    # the stroke limits: min and max, dashed, on each of the six subplots
    lim = d["legs"]["limits"]
    assert len(p["limits"]) == 12 and len({t["yaxis"] for t in p["limits"]}) == 6
    assert sorted({round(t["y"] * FT, 9) for t in p["limits"]}) == [round(lim["min"], 9), round(lim["max"], 9)]
    assert all(t["dash"] == "dash" for t in p["limits"])
    assert p["tailBands"] == 6

    # the metric cards: the binding leg and its use; red when over the margin
    b = d["m"]["binding"]
    card = page.inner_text("#emc .kpi.a")
    assert f"binding {b['leg']}" in card and f"{b['use'] * 100:.0f} %" in card, card
    over = b["use"] > d["margin"] if b["quantity"] == "stroke" else b["use"] > 1
    assert page.evaluate("document.querySelector('#emc .kpi.a .leg-binding').classList.contains('worse')") is over
    stroke_max = max(max(d["m"]["stroke"][leg], d["m"]["stroke_tail"][leg]) for leg in LEGS)
    sel = "#emc .kpi.a .leg-use-stroke"
    assert f"{stroke_max * 100:.0f} %" in page.inner_text(sel)
    assert page.evaluate(f"document.querySelector('{sel}').classList.contains('worse')") is (stroke_max > d["margin"])
    if d["mb"]:
        assert f"binding {d['mb']['binding']['leg']}" in page.inner_text("#emc .kpi.b")
    # the per-leg table: six legs, the binding one marked
    assert page.evaluate("document.querySelectorAll('#leg-table tbody tr').length") == 6
    assert "◆" in page.inner_text(f"#leg-table tr[data-leg='{b['leg']}']")
    # the smallest leg-stroke margin readout below the panel: the minimum over run + tail of the series
    mm = d["legs"]["min_margin"]["m"] + d["legs"]["tail_min_margin"]["m"]
    legs_at = d["legs"]["min_margin"]["leg"] + d["legs"]["tail_min_margin"]["leg"]
    j = min(range(len(mm)), key=mm.__getitem__)
    ro = page.evaluate("""() => { const r = document.getElementById('legs-margin');
      return { hidden: r.hidden, text: r.innerText, m: Number(r.dataset.minM), leg: Number(r.dataset.minLeg),
               near: r.querySelector('span').classList.contains('near') }; }""")
    assert not ro["hidden"] and ro["m"] == pytest.approx(mm[j], abs=1e-9) and ro["leg"] == legs_at[j]
    assert f"leg{legs_at[j]}" in ro["text"] and f"{mm[j] / FT:.3f}" in ro["text"], ro["text"]
    assert ro["near"] is (100 * mm[j] / (lim["max"] - lim["min"]) < 5)
    shot(page, "hexapod_dashboard")

    # back to the per-axis simulator: the panel and the leg use go away
    _select(page, "vms")
    wait_js(page, "() => document.getElementById('legs-card').hidden === true", timeout=30_000)
    assert page.evaluate("window.__mt.state.drive.legs") is None
    assert page.evaluate(PANEL)["visible"] is False
    assert "binding" not in page.inner_text("#emc")
    assert page.evaluate("document.getElementById('leg-table').hidden") is True
    assert page.evaluate("document.getElementById('legs-margin').hidden") is True
    assert page.mt_log.problems() == []
