"""The OMCT tab in a real Chromium: A and B traces in ten Bode pairs, an example criterion band,
the K, P points, a redraw after a drag, and the OMCT in the HTML report."""

from __future__ import annotations

import shutil

import pytest
from mt_browser import ARTIFACTS, open_dashboard, point_position, shot, wait_js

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
