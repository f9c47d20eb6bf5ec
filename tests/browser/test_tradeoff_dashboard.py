"""The trade-off sweep on the dashboard, in a real Chromium against a real server: a short sweep
(3 margins on a short trajectory) with progress, the E_MC / perceived plot with the paper's 85 %
marked, a click on a point loads that point's set as B (overlays, metrics and picker follow), the
objective choice reaches the job, the perceived RMS toggle, and the report's perceived and
trade-off sections."""

from __future__ import annotations

import json
import time

import pytest
from mt_browser import ARTIFACTS, T, open_dashboard, overlay_series, shot
from mt_testutil import timeout_factor
from test_dashboard import small_pulse_csv, upload

pytestmark = [pytest.mark.browser, pytest.mark.timeout(400)]


def run_sweep(page, margins: str = "0.7:0.9:0.1") -> dict:  # type: ignore[no-untyped-def, type-arg]
    page.fill("#tradeoff-margins", margins)
    with page.expect_request(lambda r: r.url.endswith("/api/jobs") and r.method == "POST") as req:
        page.click("#tradeoff-start")
    body = json.loads(req.value.post_data or "{}")
    seen: list[str] = []
    deadline = time.monotonic() + 300 * timeout_factor()
    while time.monotonic() < deadline:
        txt = page.locator("#tradeoff-status").inner_text()
        seen.append(txt)
        if txt.startswith(("done", "failed", "cancelled", "interrupted")):
            break
        page.wait_for_timeout(100)
    assert seen[-1].startswith("done"), seen[-1]
    return {"body": body, "seen": seen}


def test_tradeoff_sweep_click_loads_b(page, mt_server, tmp_path, browser) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    upload(page, small_pulse_csv(tmp_path / "tradeoff_pulse.csv"))
    page.wait_for_selector("#upload-messages .msg.ok >> text=Loaded")
    page.wait_for_function("() => window.__mt.state.drive && window.__mt.state.drive.time.at(-1) < 5")
    assert not page.locator("#tradeoff-card").is_visible()   # no plot before a sweep
    page.select_option("#opt-objective", "emc")
    out = run_sweep(page)
    body = out["body"]
    assert body["kind"] == "tradeoff" and body["margins"] == "0.7:0.9:0.1" and "method" not in body
    assert "otolith_model" not in body   # only the perceived objective names an otolith model
    assert body["objective"] == "emc" and body["trajectory"] == page.evaluate("() => window.__mt.state.traj.id")
    assert any(s.startswith("running · margin") for s in out["seen"]), sorted(set(out["seen"]))[:5]
    assert page.get_attribute("#tradeoff-progress", "aria-valuenow") == "100"
    # the plot: E_MC and perceived against the margin in %, the paper's 85 % marked
    page.wait_for_function("() => document.getElementById('tradeoff-plot').data?.length === 2")
    res = page.evaluate("() => window.__mt.tradeoff.result")
    assert [p["margin"] for p in res["points"]] == [0.7, 0.8, 0.9]
    plot = page.evaluate("""() => { const el = document.getElementById('tradeoff-plot');
        return {x: Array.from(el.data[0].x), y: Array.from(el.data[0].y), y2: Array.from(el.data[1].y),
                shapes: el.layout.shapes.map((s) => [s.name, s.x0]),
                notes: el.layout.annotations.map((a) => a.text)}; }""")
    assert plot["x"] == pytest.approx([70, 80, 90])
    assert plot["y"] == pytest.approx([p["emc"] for p in res["points"]])
    assert plot["y2"] == pytest.approx([p["perceived"] for p in res["points"]])
    assert ["paper-85", 85] in plot["shapes"] and any("85 %" in t for t in plot["notes"])
    # monotone (envelope): never a better E_MC at a smaller margin within one regime of the rule
    pts = res["points"]
    for a, b in zip(pts, pts[1:], strict=False):
        if a["per_axis_rule"] == b["per_axis_rule"] and a["feasible"] and b["feasible"]:
            assert b["emc"] <= a["emc"] + 1e-9, (a["margin"], a["emc"], b["margin"], b["emc"])
    page.locator("#tradeoff-card").scroll_into_view_if_needed()
    shot(page, "tradeoff-sweep")
    page.locator("#tradeoff-card").screenshot(path=str(ARTIFACTS / "tradeoff-card.png"))

    # click the 0.8 point on the plot (a real mouse click at the marker's pixel position)
    i = next(k for k, p in enumerate(pts) if p["margin"] == 0.8)
    assert pts[i]["feasible"], pts[i]
    xy = page.evaluate("""(i) => { const el = document.getElementById('tradeoff-plot'), fl = el._fullLayout;
        const r = el.getBoundingClientRect(), xa = fl.xaxis, ya = fl.yaxis;
        return {x: r.left + xa._offset + xa.l2p(el.data[0].x[i]), y: r.top + ya._offset + ya.l2p(el.data[0].y[i])}; }""", i)
    page.mouse.click(xy["x"], xy["y"])
    page.wait_for_function("() => window.__mt.state.b && window.__mt.state.b.tradeoffMargin === 0.8")
    want = pts[i]["params"]["axes"]
    assert page.evaluate("() => window.__mt.state.b.axes") == want
    assert page.evaluate("() => window.__mt.state.b.tilt ?? null") == pts[i]["params"].get("tilt")
    # the overlays, metrics and picker follow: the drive's B is that set, its E_MC is the point's at 0.8
    page.wait_for_function("""(g) => { const d = window.__mt.state.drive;
        return window.__mt.settled() && d.compare && d.compare.params?.axes?.surge?.gain === g; }""",
                           arg=want["surge"]["gain"])
    assert overlay_series(page, "surge", "set B")
    assert "trade-off 80 %" in page.locator("#set-b option:checked").inner_text()
    page.select_option("#margin", "1")
    page.wait_for_function("() => window.__mt.settled() && window.__mt.state.margin === 1")
    emc_b = page.evaluate("() => window.__mt.state.drive.compare.metrics.emc")
    assert emc_b == pytest.approx(pts[i]["emc"], rel=1e-6)   # E_MC does not depend on the margin
    assert page.locator("#emc-b").inner_text() not in ("", "–")
    assert "set B = the 80 % optimum" in page.locator("#tradeoff-summary").inner_text()
    sizes = page.evaluate("() => Array.from(document.getElementById('tradeoff-plot').data[0].marker.size)")
    assert sizes[i] > max(s for k, s in enumerate(sizes) if k != i)   # the loaded point is marked
    page.locator("#tradeoff-card").scroll_into_view_if_needed()
    shot(page, "tradeoff-clicked")
    page.locator("#tradeoff-card").screenshot(path=str(ARTIFACTS / "tradeoff-card-clicked.png"))

    # the perceived RMS toggle: per-axis sensed RMS of A and B, and the time felt
    page.click("#rms-kind button[data-kind=perceived]")
    page.wait_for_function("() => document.getElementById('rms-table').dataset.kind === 'perceived'")
    d = page.evaluate("() => window.__mt.state.drive")
    bars_a = page.evaluate("() => document.getElementById('rms-chart').data.filter((t) => t.name.startsWith('A:'))"
                           ".flatMap((t) => Array.from(t.y))")
    # display units: ft/s^2 for the otolith axes, deg/s for the canals
    exp = [d["metrics"]["perceived"]["rms"][a] / 0.3048 for a in ("surge", "sway", "heave")] + \
          [d["metrics"]["perceived"]["rms"][a] * 180 / 3.141592653589793 for a in ("roll", "pitch", "yaw")]
    assert bars_a == pytest.approx(exp, rel=1e-9)
    felt = page.locator("#rms-table tr[data-axis=surge] td[data-k=felt-b]").inner_text()
    assert felt == f"{d['compare']['metrics']['perceived']['time_above_s']['surge']:.1f} s"
    assert "deg/s" in page.locator("#rms-table tr[data-axis=roll]").inner_text()
    page.locator("#rms-chart").scroll_into_view_if_needed()
    page.locator(".grid2").screenshot(path=str(ARTIFACTS / "rms-perceived.png"))
    page.click("#rms-kind button[data-kind=accel]")
    page.wait_for_function("() => document.getElementById('rms-table').dataset.kind === 'accel'")

    # the report: perceived error of A and B, and the trade-off curve
    with page.expect_download(timeout=T(60_000)) as dl:
        page.click("#export-report")
    rp = tmp_path / "report.html"
    dl.value.save_as(rp)
    html = rp.read_text(encoding="utf-8")
    assert "Perceived-motion error" in html and 'id="perceived-table"' in html
    assert 'id="tradeoff-table"' in html and "85 %" in html
    data = json.loads(html.split('id="motiontune-data">')[1].split("</script>")[0])
    assert [p["margin"] for p in data["tradeoff"]] == [0.7, 0.8, 0.9]
    ctx = browser.new_context(offline=True)   # the report opens with every network request refused
    rpage = ctx.new_page()
    rpage.goto(rp.as_uri())
    assert rpage.locator("#perceived-table tr").count() == 7
    assert rpage.locator("#tradeoff-table tr").count() == 4
    rpage.locator("#perceived-table").scroll_into_view_if_needed()
    rpage.screenshot(path=str(ARTIFACTS / "tradeoff-report.png"), full_page=True)
    ctx.close()
    assert page.mt_log.problems() == []


def test_objective_reaches_the_jobs(page, mt_server, tmp_path) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    upload(page, small_pulse_csv(tmp_path / "objective_pulse.csv", seconds=3.0))
    page.wait_for_selector("#upload-messages .msg.ok >> text=Loaded")
    page.wait_for_function("() => window.__mt.state.drive && window.__mt.state.drive.time.at(-1) < 4")
    assert not page.locator("#opt-otolith").is_visible()   # the otolith model matters only to "perceived"
    page.select_option("#opt-objective", "perceived")
    page.select_option("#opt-otolith", "telban_cardullo")
    page.click("#opt-options summary")
    page.select_option("#opt-method", "local")
    with page.expect_request(lambda r: r.url.endswith("/api/jobs") and r.method == "POST") as req:
        page.click("#opt-start")
    body = json.loads(req.value.post_data or "{}")
    assert body["objective"] == "perceived" and body["kind"] == "optimize"
    assert body["otolith_model"] == "telban_cardullo"
    page.wait_for_function("() => document.getElementById('opt-status').textContent.match(/^(done|failed|cancelled)/)",
                           timeout=240_000)
    assert "minimised: perceived error (otolith Telban–Cardullo)" in page.locator("#opt-result").inner_text()
    # the sweep takes the same objective; a bad margins text is refused before anything is sent
    page.fill("#tradeoff-margins", "1:0.5:0.1")
    page.click("#tradeoff-start")
    assert page.locator("#tradeoff-status").inner_text().startswith("margins:")
    page.fill("#tradeoff-margins", "0.8, 1")
    with page.expect_request(lambda r: r.url.endswith("/api/jobs") and r.method == "POST") as req:
        page.click("#tradeoff-start")
    body = json.loads(req.value.post_data or "{}")
    assert body["kind"] == "tradeoff" and body["objective"] == "perceived" and body["margins"] == [0.8, 1]
    page.wait_for_function("() => document.getElementById('tradeoff-status').textContent.match(/^(done|failed|cancel)/)",
                           timeout=240_000)
    res = page.evaluate("() => window.__mt.tradeoff.result")
    assert all(p["params"]["provenance"]["objective"] == "perceived" for p in res["points"])
    assert page.mt_log.problems() == []

