"""The OMCT tab in a real Chromium: A and B traces in ten Bode pairs, an example criterion band,
the K, P points, a redraw after a drag, and the OMCT in the HTML report."""

from __future__ import annotations

import shutil

import pytest
from mt_browser import ARTIFACTS, open_dashboard, point_position, shot, wait_js

from motioncore.omct import CriterionPoint
from motioncore.omct._criteria import _in_band

pytestmark = [pytest.mark.browser, pytest.mark.timeout(300)]


def _open_tab(page) -> None:  # type: ignore[no-untyped-def]
    page.click("#tab-omct")
    wait_js(page, "document.getElementById('omct-panel').dataset.drawn >= '1'", timeout=60_000)


def _traces(page, el: str) -> dict[str, int]:  # type: ignore[no-untyped-def]
    return page.evaluate("""(id) => {
        const out = {};
        for (const t of document.getElementById(id).data) { const m = t.meta || "none"; out[m] = (out[m] || 0) + 1; }
        return out; }""", el)


def test_omct_tab_shows_a_b_and_an_example_band(page, mt_server) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    assert page.is_visible("#overlays")
    _open_tab(page)
    assert page.is_visible("#omct-bode") and not page.is_visible("#overlays")
    assert page.is_visible("#fid-translation")  # the drag targets stay on screen
    tr = _traces(page, "omct-bode")
    assert tr.get("set-a") == 20 and tr.get("set-b") == 20, tr   # ten tests x (gain, phase) for A and for B
    assert "criterion-band" not in tr                             # no criteria by default
    # the example criterion (an illustration): shaded bands appear, its warning is shown
    n = page.evaluate("Number(document.getElementById('omct-panel').dataset.drawn)")
    page.select_option("#omct-criteria", "example-illustrative")
    wait_js(page, f"Number(document.getElementById('omct-panel').dataset.drawn) > {n}", timeout=60_000)
    tr = _traces(page, "omct-bode")
    assert tr.get("criterion-band", 0) >= 8, tr
    assert "not an ICAO" in page.inner_text("#omct-crit-note")
    # A and B differ (the standard and the optimised Shuttle sets)
    ya, yb = page.evaluate("""() => { const d = document.getElementById('omct-bode').data;
        return [d.find((t) => t.meta === 'set-a').y, d.find((t) => t.meta === 'set-b').y]; }""")
    assert len(ya) == 12 and ya != yb
    kp = _traces(page, "omct-kp")
    assert kp.get("kp-a") == 2 and kp.get("kp-b") == 2, kp  # translation and rotation points
    path = shot(page, "omct-tab")
    (ARTIFACTS / "omct-panel.png").unlink(missing_ok=True)
    page.locator("#omct-panel").screenshot(path=str(ARTIFACTS / "omct-panel.png"))
    assert path.exists()
    assert not page.mt_log.problems(), page.mt_log.problems()


def _inside_drawn_band(bands: list[dict], w: float, ph: float) -> bool:  # type: ignore[type-arg]
    """Whether phase ph at frequency w lies inside one of the drawn band polygons: at a band point's
    frequency a polygon's vertices there span exactly [lower, upper] (+ its shift)."""
    for b in bands:
        ys = [y for x, y in zip(b["x"], b["y"], strict=True) if abs(x / w - 1.0) < 1e-9]
        if ys and min(ys) - 1e-9 <= ph <= max(ys) + 1e-9:
            return True
    return False


def test_phase_bands_are_drawn_where_in_band_is_judged(page, mt_server) -> None:  # type: ignore[no-untyped-def]
    """In band is judged modulo 360 deg; the unwrapped curves can sit a turn away from the band's literal
    values (set A = shuttle-standard, test 5 sway: about -330 deg above 0.6 rad/s, in band of
    [-40, 60]). Every A and B point with a phase band must lie inside a drawn band exactly when its phase
    is in band, and every point flagged in band inside both its drawn gain and phase bands."""
    open_dashboard(page, mt_server)
    _open_tab(page)
    n = page.evaluate("Number(document.getElementById('omct-panel').dataset.drawn)")
    page.select_option("#omct-criteria", "example-illustrative")
    wait_js(page, f"Number(document.getElementById('omct-panel').dataset.drawn) > {n}", timeout=60_000)
    data, res = page.evaluate("""() => [document.getElementById('omct-bode').data.map((t) =>
        ({meta: t.meta, x: Array.from(t.x), y: Array.from(t.y), yaxis: t.yaxis})), window.__mt.omct.result]""")
    assert res["params"]["name"] == "shuttle-standard" and res["compare"] is not None
    bands_of = res["criteria"]["bands"]
    checked = {"a": 0, "b": 0}
    shifted_in_band = 0
    for idx, ta in enumerate(res["tests"]):
        gy, py = ("y" if idx == 0 else f"y{2 * idx + 1}"), f"y{2 * idx + 2}"
        drawn = [t for t in data if t["meta"] == "criterion-band" and t["yaxis"] == py]
        gdrawn = [t for t in data if t["meta"] == "criterion-band" and t["yaxis"] == gy]
        pts = bands_of.get(str(ta["number"]), [])
        for tag, t in (("a", ta), ("b", res["compare"]["tests"][idx])):
            drawn_curve = next(c for c in data if c["meta"] == f"set-{tag}" and c["yaxis"] == py)
            assert drawn_curve["y"] == pytest.approx(t["phase_deg"])      # the curve is drawn unwrapped, as computed
            for p in pts:
                k = min(range(12), key=lambda j: abs(t["frequencies_rad_s"][j] / p["frequency_rad_s"] - 1.0))
                # the drawn band's vertices sit at the criteria file's frequency (0.631), the curve's at 0.63096
                w, bw, ph = t["frequencies_rad_s"][k], p["frequency_rad_s"], t["phase_deg"][k]
                if p["phase_deg"] is not None:
                    band = (p["phase_deg"]["lower"], p["phase_deg"]["upper"])
                    phase_ok = _in_band(CriterionPoint(w, None, band), 0.0, ph)
                    assert _inside_drawn_band(drawn, bw, ph) == phase_ok, (tag, ta["number"], w, ph, band)
                    checked[tag] += 1
                    if tag == "a" and phase_ok and not band[0] <= ph <= band[1]:
                        shifted_in_band += 1
                if t["in_band"][k]:
                    if p["gain"] is not None:
                        assert _inside_drawn_band(gdrawn, bw, max(t["gain"][k], 1e-3)), (tag, ta["number"], w)
                    if p["phase_deg"] is not None:
                        assert _inside_drawn_band(drawn, bw, ph), (tag, ta["number"], w, ph)
    assert checked["a"] >= 40 and checked["b"] >= 40, checked
    # the case that motivated the shift: A's in-band points a whole turn away from the literal band
    t5 = res["tests"][4]
    assert any(v and ph < -300 for v, ph in zip(t5["in_band"], t5["phase_deg"], strict=True)), t5["phase_deg"]
    assert shifted_in_band >= 5, shifted_in_band
    shot(page, "omct-bands-shifted")
    (ARTIFACTS / "omct-panel-bands.png").unlink(missing_ok=True)
    page.locator("#omct-bode").screenshot(path=str(ARTIFACTS / "omct-panel-bands.png"))
    assert not page.mt_log.problems(), page.mt_log.problems()


def test_omct_redraws_after_a_drag(page, mt_server) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    _open_tab(page)
    before = page.evaluate("document.getElementById('omct-bode').data.find((t) => t.meta === 'set-a').y")
    n = page.evaluate("Number(document.getElementById('omct-panel').dataset.drawn)")
    p = point_position(page, "fid-rotation", "pitch")
    page.mouse.move(p["x"], p["y"])
    page.mouse.down()
    for k in range(1, 6):
        page.mouse.move(p["x"] + 10 * k, p["y"] + 5 * k)
    page.mouse.up()
    wait_js(page, f"Number(document.getElementById('omct-panel').dataset.drawn) > {n}", timeout=60_000)
    after = page.evaluate("document.getElementById('omct-bode').data.find((t) => t.meta === 'set-a').y")
    assert after != before                                  # test 1 (pitch) gain follows the dragged pitch point
    # debounced: five mouse moves, far fewer OMCT requests
    assert page.evaluate("window.__mt.omct.requests") <= n + 2
    assert not page.mt_log.problems(), page.mt_log.problems()


def test_report_includes_the_omct(page, mt_server, tmp_path) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)   # OMCT tab never opened: the report computes it
    with page.expect_download() as dl:
        page.click("#export-report")
    path = tmp_path / "report.html"
    dl.value.save_as(str(path))
    html = path.read_text(encoding="utf-8")
    assert "Objective Motion Cueing Test" in html
    assert 'alt="OMCT Bode plots"' in html and 'alt="OMCT K and P' in html
    assert '"omct":{"tests"' in html.replace(" ", "")
    shutil.copy(path, ARTIFACTS / "report-with-omct.html")
