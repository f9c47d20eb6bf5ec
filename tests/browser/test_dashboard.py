"""The dashboard in a real Chromium against a real motiontune server (product spec section 7).

Run with ``pytest -m browser tests/browser``.  Screenshots land in ``test-artifacts/``.
"""

from __future__ import annotations

import json
import math
import re
import time
from pathlib import Path

import pytest
from mt_browser import (
    ARTIFACTS,
    BLOCKED,
    Server,
    T,
    assert_fidelity_geometry,
    open_dashboard,
    overlay_series,
    point_position,
    press_and_move,
    shot,
)

pytestmark = [pytest.mark.browser, pytest.mark.timeout(300)]

HEADER = "time [s],surge [ft/s^2],sway [ft/s^2],heave [ft/s^2],roll [deg/s^2],pitch [deg/s^2],yaw [deg/s^2]"


def small_pulse_csv(path: Path, seconds: float = 4.0) -> Path:
    """A short surge double pulse with a little pitch: optimises in seconds."""
    rows = [HEADER]
    for i in range(int(seconds * 100) + 1):
        t = i / 100
        surge = 6.0 if 0.5 <= t < 1.5 else (-6.0 if 2.0 <= t < 3.0 else 0.0)
        rows.append(f"{t:.2f},{surge},0,-32.174,0,{0.5 * math.sin(t):.5f},0")
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def upload(page, path: Path) -> None:  # type: ignore[no-untyped-def]
    page.set_input_files("#file-input", str(path))


def select_trajectory(page, name: str) -> None:  # type: ignore[no-untyped-def]
    value = page.evaluate(
        "(n) => [...document.querySelectorAll('#traj-select option')].find((o) => o.textContent === n)?.value", name)
    assert value is not None, f"trajectory {name} not in the picker"
    page.select_option("#traj-select", value)
    # every panel shows this trajectory's drive (a new answer, or the one already on screen when
    # the selection came back to it while another drive was in flight) and nothing newer is coming
    page.wait_for_function(
        "(id) => window.__mt.settled() && JSON.parse(window.__mt.drive.deliveredKey).trajectory === id", arg=value)


def test_page_loads_without_console_errors(page, mt_server) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    # the Shuttle sample and the standard set are the defaults
    assert "shuttle" in page.locator("#traj-select option:checked").inner_text().lower()
    assert "standard" in page.locator("#set-a option:checked").inner_text().lower()
    assert page.locator("#set-b").input_value() != ""
    # both fidelity charts: shaded regions + two sets of points
    for cid in ("fid-translation", "fid-rotation"):
        names = page.evaluate(f"document.getElementById('{cid}').data.map((t) => t.name)")
        assert {"high", "medium", "set A", "set B"} <= set(names)
    # six overlays with desired, A and B; heave plotted as A+g (about 0 at rest)
    for axis in ("surge", "sway", "heave", "roll", "pitch", "yaw"):
        for name in ("desired", "set A", "set B"):
            assert overlay_series(page, axis, name), (axis, name)
    heave = overlay_series(page, "heave", "desired")
    assert abs(heave[0]) < 3.0, "heave should be shown as A+g (0 at rest)"
    # metrics: RMS table, E_MC for A and B, travel bars for six axes
    assert page.locator("#rms-table tbody tr").count() == 6
    assert re.match(r"^[\d.]+", page.locator("#emc-a").inner_text())
    assert re.match(r"^[\d.]+", page.locator("#emc-b").inner_text())
    assert page.locator("#travel-bars .track").count() == 6
    # the settling tail: on the travel plots after the run (shaded, labelled), and in the metrics
    travel = page.evaluate("""(() => { const el = document.getElementById('travel'), d = window.__mt.state.drive;
        return {bands: el.layout.shapes.filter((s) => s.name === 'settling tail' && s.type === 'rect')
                                     .map((s) => [s.x0, s.x1]),
                labels: el.layout.annotations.filter((a) => a.text.startsWith('settling tail (rest')).length,
                xmax: el.layout.xaxis.range[1], tEnd: d.time.at(-1), tail: d.tail.time.at(-1),
                npts: el.data.find((tr) => tr.name === 'set A' && tr.yaxis === 'y').x.length,
                nrun: d.time.length, ntail: d.tail.time.length}; })()""")
    assert len(travel["bands"]) == 6 and travel["labels"] >= 1, travel
    assert all(b == [travel["tEnd"], travel["tail"]] for b in travel["bands"]), travel
    assert travel["xmax"] == travel["tail"] and travel["tail"] > travel["tEnd"] + 20
    assert travel["npts"] == travel["nrun"] + travel["ntail"]  # the curve goes on into the tail
    assert page.locator("#tail-table tbody tr").count() == 6
    assert page.locator("#tail-table tr[data-axis=surge] td[data-k=tail-a]").inner_text().endswith("%")
    # the limit lines span the run and the tail
    lim = page.evaluate("document.getElementById('travel').data.filter((t) => t.yaxis === 'y' && t.line.dash === 'dash' && !t.name).map((t) => t.x)")
    assert lim and all(x == [0, travel["tail"]] for x in lim)
    # the viewer iframe connected and drew its first scene, and the page polled the viewer's time since:
    # whatever those would log has been logged
    page.wait_for_function("window.__mt.viewer && window.__mt.viewer.scenes > 0 && !window.__mt.viewer.loading")
    polls = page.evaluate("performance.getEntriesByType('resource').filter((e) => e.name.includes('/api/viewer')).length")
    page.wait_for_function("(n) => performance.getEntriesByType('resource')"
                           ".filter((e) => e.name.includes('/api/viewer')).length > n", arg=polls)
    shot(page, "dashboard")
    assert page.mt_log.problems() == [], page.mt_log.problems()


def test_upload_good_and_bad_csv(page, mt_server, tmp_path) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    good = small_pulse_csv(tmp_path / "upload_good.csv")
    upload(page, good)
    page.wait_for_selector("#upload-messages .msg.ok >> text=Loaded")
    assert page.locator("#traj-select option:checked").inner_text() == "upload_good"
    page.wait_for_function("window.__mt.state.drive && window.__mt.state.drive.time.at(-1) < 5")

    # a file with an exact duplicate row: accepted, and the server's warning is shown inline
    lines = good.read_text().splitlines()
    dup = tmp_path / "upload_dup.csv"
    dup.write_text("\n".join(lines[:50] + [lines[49]] + lines[50:]) + "\n", encoding="utf-8")
    upload(page, dup)
    warn = page.wait_for_selector("#upload-messages .msg.warning")
    assert "duplicate" in warn.inner_text().lower(), warn.inner_text()
    select_trajectory(page, "upload_good")

    # a bad file, dropped on the drop zone: the server's message (row, column, fix) appears inline
    bad = HEADER + "\n0,0,0,-32.17,0,0,0\n0.01,abc,0,-32.17,0,0,0\n"
    page.evaluate(
        """(text) => {
             const dt = new DataTransfer();
             dt.items.add(new File([text], "upload_bad.csv", {type: "text/csv"}));
             const z = document.getElementById("dropzone");
             z.dispatchEvent(new DragEvent("dragover", {dataTransfer: dt, bubbles: true, cancelable: true}));
             z.dispatchEvent(new DragEvent("drop", {dataTransfer: dt, bubbles: true, cancelable: true}));
           }""", bad)
    err = page.wait_for_selector("#upload-messages .msg.error")
    text = err.inner_text()
    assert "row 3" in text and "surge" in text and "fix" in text, text
    # nothing changed: the good upload is still selected
    assert page.locator("#traj-select option:checked").inner_text() == "upload_good"
    shot(page, "upload-error")
    # the 4xx answer shows up as a failed resource load in Chromium's console; nothing else may
    problems = [p for p in page.mt_log.problems() if "status of 422" not in p]
    assert problems == [], problems


def test_upload_foreign_log_with_mapping(page, mt_server, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A JSBSim output log goes in through the 'jsbsim' mapping preset; without it, a clear error."""
    log = Path(__file__).resolve().parents[1] / "data" / "jsbsim_log.csv"
    if not log.exists():
        pytest.skip("tests/data/jsbsim_log.csv not present")
    src = tmp_path / "jsbsim_flight.csv"
    src.write_bytes(log.read_bytes())
    open_dashboard(page, mt_server)
    upload(page, src)
    page.wait_for_selector("#upload-messages .msg.error")
    page.select_option("#mapping-select", "jsbsim")
    upload(page, src)
    page.wait_for_selector("#upload-messages .msg.ok >> text=Loaded", timeout=T(30_000))
    assert page.locator("#traj-select option:checked").inner_text() == "jsbsim_flight"
    page.wait_for_function("window.__mt.state.drive && window.__mt.state.traj.name === 'jsbsim_flight'")
    problems = [p for p in page.mt_log.problems() if "status of 422" not in p]
    assert problems == [], problems


def test_drag_fidelity_point_updates_table_and_overlay(page, mt_server) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    before_cell = page.input_value("#ptable input[data-axis=surge][data-field=washout]")
    before_gain = page.input_value("#ptable input[data-axis=surge][data-field=gain]")
    before_curve = overlay_series(page, "surge", "set A")
    n0 = page.evaluate("window.__mt.latencies.length")
    press_and_move(page, "fid-translation", "surge", steps=8, dx=-12, dy=6, wait_ms=25)
    page.mouse.up()
    page.wait_for_function("(n) => window.__mt.latencies.length > n", arg=n0)
    after_cell = page.input_value("#ptable input[data-axis=surge][data-field=washout]")
    after_gain = page.input_value("#ptable input[data-axis=surge][data-field=gain]")
    assert float(after_cell) < float(before_cell), (before_cell, after_cell)
    assert float(after_gain) < float(before_gain), (before_gain, after_gain)
    # the point sits where the table says
    a = page.evaluate("window.__mt.state.a.axes.surge")
    assert abs(a["washout"] - float(after_cell)) < 1e-9
    xs = page.evaluate("(() => { const el = document.getElementById('fid-translation'); return el.data.find((t) => t.name === 'set A').x; })()")
    assert abs(xs[0] - a["washout"]) < 1e-9
    # the overlay was redrawn from a new drive
    page.wait_for_function("(w) => window.__mt.state.drive && window.__mt.state.drive.params.axes.surge.washout === w",
                           arg=a["washout"])
    after_curve = overlay_series(page, "surge", "set A")
    assert after_curve != before_curve
    assert "(edited)" in page.locator("#set-a option:checked").inner_text()
    shot(page, "after-drag")
    assert page.mt_log.problems() == []


def test_table_edit_moves_point_and_redrives(page, mt_server) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    before = overlay_series(page, "pitch", "set A")
    cell = page.locator("#ptable input[data-axis=pitch][data-field=gain]")
    cell.fill("0.33")
    cell.press("Enter")
    page.wait_for_function(
        "(() => { const t = document.getElementById('fid-rotation').data.find((t) => t.name === 'set A'); return Math.abs(t.y[1] - 0.33) < 1e-9; })()")
    page.wait_for_function("window.__mt.state.drive.params.axes.pitch.gain === 0.33")
    assert overlay_series(page, "pitch", "set A") != before
    # an out-of-range value is refused inline, not sent
    cell.fill("1.7")
    cell.press("Enter")
    assert "invalid" in (cell.get_attribute("class") or "")
    assert page.evaluate("window.__mt.state.a.axes.pitch.gain") == 0.33
    assert page.mt_log.problems() == []


def test_units_toggle(page, mt_server) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    ft = overlay_series(page, "surge", "desired")
    assert page.locator("#rms-table tr[data-axis=surge] td").nth(1).inner_text() == "ft/s²"
    page.click(".seg button[data-value=m]")
    page.click(".seg button[data-value=rad]")
    page.wait_for_function("document.querySelector('#rms-table tr[data-axis=roll] td:nth-child(2)').textContent === 'rad/s²'")
    m = overlay_series(page, "surge", "desired")
    i = max(range(len(ft)), key=lambda k: abs(ft[k]))
    assert m[i] == pytest.approx(ft[i] * 0.3048, rel=1e-9)
    titles = page.evaluate("document.getElementById('travel').layout.annotations.map((a) => a.text)")
    assert any("[m]" in t for t in titles) and any("[rad]" in t for t in titles)


def test_optimisation_progress_and_comparison(page, mt_server, tmp_path) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    upload(page, small_pulse_csv(tmp_path / "opt_pulse.csv"))
    page.wait_for_selector("#upload-messages .msg.ok >> text=Loaded")
    page.wait_for_function("window.__mt.state.drive && window.__mt.state.drive.time.at(-1) < 5")
    page.fill("#seed", "3")
    b_before = page.evaluate("window.__mt.state.b && window.__mt.state.b.id")
    page.click("#opt-start")
    seen: list[float] = []
    deadline = time.monotonic() + T(240_000) / 1000   # a ceiling: the loop ends on the job's end
    while time.monotonic() < deadline:
        seen.append(float(page.get_attribute("#opt-progress", "aria-valuenow") or 0))
        if page.locator("#opt-status").inner_text().startswith(("done", "failed", "cancelled", "interrupted")):
            break
        page.wait_for_timeout(150)
    status = page.locator("#opt-status").inner_text()
    assert status.startswith("done"), status
    assert any(0 < v < 100 for v in seen), f"progress never moved between 0 and 100: {sorted(set(seen))}"
    assert seen[-1] == 100 or float(page.get_attribute("#opt-progress", "aria-valuenow")) == 100
    # the result is a stored set, now set B, and the comparison is drawn ("done" shows before the
    # page has fetched the new set: wait for set B to change, the first screen's B is optimised too)
    page.wait_for_function("(id) => window.__mt.state.b && window.__mt.state.b.id !== id", arg=b_before)
    b_name = page.locator("#set-b option:checked").inner_text()
    assert "optim" in b_name.lower(), b_name
    page.wait_for_function("(n) => window.__mt.state.drive.compare && window.__mt.state.b.name === n", arg=b_name)
    assert overlay_series(page, "surge", "set B")
    assert_fidelity_geometry(page)  # the job's set as B: every marker and label inside its chart, none overlapping
    assert page.locator("#emc-b").inner_text() not in ("", "–")
    pct = page.locator("#rms-table tr[data-axis=surge] td").nth(4).inner_text()
    assert pct.endswith("%"), pct
    # the result card: status, the per-axis rule's state and reason, the parameters at a bound
    card = page.locator("#opt-result")
    assert card.is_visible()
    job = page.evaluate("fetch('api/jobs', {credentials: 'same-origin'}).then((r) => r.json()).then((j) => j[0])")
    res = job["result"]
    assert page.locator("#opt-result .res-status").get_attribute("data-status") == res["status"]
    rule = res["rules"]["no_worse"]
    assert page.locator("#opt-result .res-rule").get_attribute("data-active") == ("1" if rule["active"] else "0")
    assert rule["reason"] in card.inner_text()
    # every parameter left at a bound is flagged on set B (the result), nowhere else
    flagged = page.evaluate("""[...document.querySelectorAll('#ptable td.b.at-bound, #pextras td.b.at-bound')].length""")
    assert flagged == len(res["at_bounds"]), (flagged, res["at_bounds"])
    assert page.locator("#ptable input.at-bound, #pextras td.a.at-bound").count() == 0
    # each in words (motioncore.labels), its internal name in the chip's title
    for name, label in zip(res["at_bounds"], res["labels"]["at_bounds"], strict=True):
        assert label in card.inner_text() and name not in card.inner_text()
        assert page.locator(f'#opt-result .res-bounds code.chip[title="{name}"]').inner_text() == label
    # the result set carries its tuned tilt, shown next to the table
    assert page.evaluate("window.__mt.state.b.tilt") == res["params"]["tilt"]
    assert page.locator("#pextras tr[data-param='tilt.surge.max_tilt_rad'] td.b").inner_text() != "sim"
    shot(page, "optimised")
    assert page.mt_log.problems() == []


def test_bound_flags_follow_the_set(page, mt_server) -> None:  # type: ignore[no-untyped-def]
    """Flags are drawn from state.atBounds for an unedited set; editing the set drops them."""
    open_dashboard(page, mt_server)
    page.evaluate("""(() => { const s = window.__mt.state;
        s.atBounds[String(s.a.id)] = ['surge.gain', 'heave.washout'];
        s.atBounds[String(s.b.id)] = ['yaw.washout'];
        window.__mt.refreshSets(); })()""")
    assert page.locator("#ptable input.at-bound").count() == 2
    assert "at-bound" in (page.get_attribute("#ptable input[data-axis=surge][data-field=gain]", "class") or "")
    assert "at-bound" in (page.get_attribute("#ptable input[data-axis=heave][data-field=washout]", "class") or "")
    assert page.locator("#ptable td.b.at-bound").count() == 1
    assert page.locator("#ptable tr[data-axis=yaw] td.b.at-bound").inner_text().startswith("⚑")
    assert page.locator("#bounds-hint").is_visible()
    cell = page.locator("#ptable input[data-axis=roll][data-field=gain]")
    cell.fill("0.5")
    cell.press("Enter")
    page.wait_for_function("window.__mt.state.a.modified === true")
    assert page.locator("#ptable input.at-bound").count() == 0   # an edited set is no longer the optimiser's
    assert page.locator("#ptable td.b.at-bound").count() == 1
    assert page.mt_log.problems() == []


def test_optimisation_options_reach_the_job(page, mt_server, tmp_path) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    upload(page, small_pulse_csv(tmp_path / "opt_options.csv"))
    page.wait_for_selector("#upload-messages .msg.ok >> text=Loaded")
    page.wait_for_function("window.__mt.state.drive && window.__mt.state.drive.time.at(-1) < 5")
    assert not page.locator("#opt-method").is_visible()   # the options are folded away at first
    page.click("#opt-options summary")
    assert page.locator("#opt-per-axis").is_checked() and page.locator("#opt-tune-tilt").is_checked()
    assert not page.locator("#opt-tune-init").is_checked()
    assert page.input_value("#minfid-surge") == ""
    page.select_option("#opt-method", "local")
    page.uncheck("#opt-per-axis")
    assert page.locator("#opt-per-axis-tol").is_disabled()
    page.select_option("#minfid-pitch", "medium")
    page.uncheck("#opt-tune-tilt")
    page.check("#opt-tune-init")
    shot(page, "optimise-options")
    with page.expect_request(lambda r: r.url.endswith("/api/jobs") and r.method == "POST") as req:
        page.click("#opt-start")
    body = json.loads(req.value.post_data or "{}")
    assert body["method"] == "local" and body["per_axis"] is False and body["min_fidelity"] == {"pitch": "medium"}
    assert body["tune_tilt"] is False and body["tune_initial_position"] is True
    page.wait_for_function("document.getElementById('opt-status').textContent.match(/^(done|failed|cancelled)/)",
                           timeout=240_000)
    job = page.evaluate("fetch('api/jobs', {credentials: 'same-origin'}).then((r) => r.json()).then((j) => j[0])")
    assert job["request"]["method"] == "local" and job["request"]["per_axis"] is False
    res = job["result"]
    assert res["method"] == "local" and res["rules"]["no_worse"]["active"] is False
    assert res["rules"]["min_fidelity"] == {"pitch": "medium"} and res["rules"]["tune_tilt"] is False
    assert page.locator("#opt-result .res-rule").get_attribute("data-active") == "0"
    assert "per-axis rule off" in page.locator("#opt-result").inner_text()
    assert "least fidelity: pitch medium" in page.locator("#opt-result").inner_text()
    assert page.mt_log.problems() == []


def test_cue_options_reach_the_job_and_lost_cues_are_flagged(page, mt_server, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The optimise panel's keep-cues controls (issue 21): on by default at 50 %; off, the job runs without
    the rule and the result card flags each axis of ``cues_lost`` as it flags ``at_bounds``."""
    open_dashboard(page, mt_server)
    upload(page, small_pulse_csv(tmp_path / "opt_cues.csv"))
    page.wait_for_selector("#upload-messages .msg.ok >> text=Loaded")
    page.wait_for_function("window.__mt.state.drive && window.__mt.state.drive.time.at(-1) < 5")
    assert page.locator("#opt-keep-cues").is_checked() and page.input_value("#opt-cue-floor") == "50"
    page.fill("#opt-cue-floor", "60")
    page.locator("#opt-cue-floor").dispatch_event("change")
    page.uncheck("#opt-keep-cues")
    assert page.locator("#opt-cue-floor").is_disabled()
    with page.expect_request(lambda r: r.url.endswith("/api/jobs") and r.method == "POST") as req:
        page.click("#opt-start")
    body = json.loads(req.value.post_data or "{}")
    assert body["keep_cues"] is False and body["cue_floor"] == pytest.approx(0.6)
    page.wait_for_function("document.getElementById('opt-status').textContent.match(/^(done|failed|cancelled)/)",
                           timeout=240_000)
    jid = req.value.response().json()["id"]  # this job, by the id the POST answered
    job = page.evaluate("(id) => fetch(`api/jobs/${id}`, {credentials: 'same-origin'}).then((r) => r.json())", jid)
    assert job["request"]["keep_cues"] is False and job["request"]["cue_floor"] == pytest.approx(0.6)
    res = job["result"]
    assert res["rules"]["keep_cues"]["active"] is False and res["rules"]["keep_cues"]["cue_floor"] == pytest.approx(0.6)
    lost = res["cues_lost"]
    # this pulse demands surge (and a little pitch) only: without the rule the other axes drop their cue
    assert lost, res["cues"]
    card = page.locator("#opt-result .res-cues")
    assert card.get_attribute("data-lost") == str(len(lost))
    text = card.inner_text()
    assert "cue lost" in text and "rule off" in text and all(a in text for a in lost)
    assert card.locator(".flag").count() == 1 and card.locator(".chip").count() == len(lost)
    page.locator("#opt-panel").screenshot(path=str(Path(__file__).resolve().parents[2] / "docs" / "img"
                                                  / "optimise-cues-lost.png"))
    page.check("#opt-keep-cues")
    assert not page.locator("#opt-cue-floor").is_disabled()
    assert page.mt_log.problems() == []


def test_set_with_tilt_and_start_position_round_trips(page, mt_server) -> None:  # type: ignore[no-untyped-def]
    """A set carrying tilt and an initial position keeps them through selection, a drag and Save."""
    open_dashboard(page, mt_server)
    axes = {"surge": (0.7, 0.4), "sway": (0.6, 0.8), "heave": (0.5, 1.2), "roll": (0.7, 0.4), "pitch": (0.6, 0.8),
            "yaw": (0.5, 1.2)}
    body = {"name": "tilted-start", "axes": {a: {"gain": g, "washout": w} for a, (g, w) in axes.items()},
            "tilt": {"surge": {"lowpass_omega_rad_s": 0.7, "max_tilt_rad": 0.12}, "sway": {"max_tilt_rad": 0.06}},
            "initial_position_m": {"surge": 0.15, "sway": 0.0, "heave": -0.1}}
    made = page.evaluate("""(b) => fetch('api/parameter-sets', {method: 'POST', credentials: 'same-origin',
        headers: {'content-type': 'application/json'}, body: JSON.stringify(b)}).then((r) => r.json())""", body)
    open_dashboard(page, mt_server)   # reload: the new set is in the pickers
    before = page.evaluate("window.__mt.drives")
    page.select_option("#set-a", made["id"])
    page.wait_for_function("(n) => window.__mt.drives > n && window.__mt.state.drive.params.name === 'tilted-start'",
                           arg=before)
    assert page.evaluate("window.__mt.state.a.tilt") == body["tilt"]
    d = page.evaluate("window.__mt.state.drive")
    assert d["params"]["tilt"] == body["tilt"] and d["params"]["initial_position_m"] == body["initial_position_m"]
    assert d["position"]["surge"][0] == pytest.approx(0.15, abs=2e-3)   # the cab starts where the set says
    # shown beside the table, in display units (ft, deg)
    start_cell = page.locator("#pextras tr[data-param='initial_position.surge'] td.a").inner_text()
    assert float(start_cell) == pytest.approx(0.15 / 0.3048, rel=1e-2)
    # drag a point: the edited set is sent in full, with its tilt and start position
    p = point_position(page, "fid-translation", "heave")
    n0 = page.evaluate("window.__mt.latencies.length")
    with page.expect_request(lambda r: r.url.endswith("/api/drive") and r.method == "POST"
                             and '"modified"' not in (r.post_data or "")
                             and json.loads(r.post_data or "{}").get("params", {}).get("axes") is not None) as req:
        page.mouse.move(p["x"], p["y"])
        page.mouse.down()
        for k in range(1, 6):
            page.mouse.move(p["x"] + 8 * k, p["y"] + 4 * k)
            page.wait_for_timeout(25)
        page.mouse.up()
    sent = json.loads(req.value.post_data or "{}")["params"]
    assert sent["tilt"] == body["tilt"] and sent["initial_position_m"] == body["initial_position_m"]
    page.wait_for_function("(n) => window.__mt.latencies.length > n", arg=n0)
    page.wait_for_function("window.__mt.state.drive.params.axes.heave.washout !== 1.2")
    d = page.evaluate("window.__mt.state.drive.params")
    assert d["tilt"] == body["tilt"] and d["initial_position_m"] == body["initial_position_m"]
    assert "(edited)" in page.locator("#set-a option:checked").inner_text()
    # save the edited copy: the stored set keeps them too
    page.fill("#save-name", "tilted-start-edited")
    page.click("#save-a")
    page.wait_for_selector("#sets-messages .msg.ok")
    sets = page.evaluate("fetch('api/parameter-sets', {credentials: 'same-origin'}).then((r) => r.json())")
    saved = next(s for s in sets if s["name"] == "tilted-start-edited")["body"]
    assert saved["tilt"] == body["tilt"] and saved["initial_position_m"] == body["initial_position_m"]
    assert saved["axes"]["heave"]["washout"] != 1.2
    assert page.mt_log.problems() == []


def long_csv(path: Path, seconds: float = 200.0) -> Path:
    """A long, busy trajectory: its optimisation runs long enough to be cancelled mid-run."""
    rows = [HEADER]
    for i in range(int(seconds * 100) + 1):
        t = i / 100
        rows.append(f"{t:.2f},{4 * math.sin(0.7 * t) + 2 * math.sin(3.1 * t):.4f},{math.sin(0.4 * t):.4f},"
                    f"{-32.174 + 3 * math.sin(1.3 * t):.4f},{2 * math.sin(0.9 * t):.4f},{3 * math.sin(0.5 * t):.4f},"
                    f"{math.sin(0.2 * t):.4f}")
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def test_cancel_optimisation(page, mt_server, tmp_path) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    upload(page, long_csv(tmp_path / "long_busy.csv"))
    page.wait_for_selector("#upload-messages .msg.ok >> text=Loaded", timeout=T(60_000))
    page.wait_for_function("window.__mt.state.drive && window.__mt.state.drive.time.at(-1) > 150")
    page.click("#opt-start")
    try:
        page.wait_for_function("!document.getElementById('opt-cancel').disabled", timeout=30_000)
    except Exception:
        raise AssertionError("cancel never enabled; status: " + page.locator("#opt-status").inner_text()) from None
    page.click("#opt-cancel")
    try:
        page.wait_for_function("document.getElementById('opt-status').textContent.startsWith('cancelled')",
                               timeout=90_000)
    except Exception:
        jobs = page.evaluate("fetch('api/jobs', {credentials: 'same-origin'}).then((r) => r.json())")
        last = {k: jobs[-1].get(k) for k in ("id", "status", "progress", "error")} if jobs else None
        raise AssertionError(f"not cancelled; page: {page.locator('#opt-status').inner_text()!r}; job: {last}") from None
    assert page.locator("#opt-start").is_enabled()
    assert "cancelled" in (page.get_attribute("#opt-progress", "class") or "")
    assert page.mt_log.problems() == []


def test_simulator_switch_changes_limits(page, mt_server) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    vms = page.evaluate("window.__mt.state.drive.limits.surge")
    page.select_option("#sim-select", "hexapod")
    page.wait_for_function("(v) => window.__mt.state.drive.limits.surge !== v", arg=vms)
    hexa = page.evaluate("window.__mt.state.drive.limits.surge")
    assert hexa < vms
    # the dashed limit lines of the travel plot follow (display units: ft)
    ys = page.evaluate("document.getElementById('travel').data.filter((t) => t.yaxis === 'y' && t.line.dash === 'dash' && !t.name).map((t) => t.y[0])")
    assert max(ys) == pytest.approx(hexa / 0.3048, rel=1e-9)
    assert page.mt_log.problems() == []


def test_viewer_iframe_and_time_cursor(page, mt_server) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    src = page.get_attribute("#viewer-frame", "src")
    assert src and src.startswith("http://127.0.0.1:"), src
    canvas = page.frame_locator("#viewer-frame").locator("canvas").first
    canvas.wait_for(state="visible", timeout=T(60_000))
    box = canvas.bounding_box()
    assert box and box["width"] > 100 and box["height"] > 100
    # slider -> cursor on the plots and the viewer's time
    page.wait_for_function("window.__mt.viewer.scenes > 0 && !window.__mt.viewer.loading", timeout=60_000)
    assert float(page.get_attribute("#time-slider", "max")) > 50
    page.evaluate("(() => { const s = document.getElementById('time-slider'); s.value = '40'; s.dispatchEvent(new Event('input')); })()")
    page.wait_for_function("document.getElementById('overlays').layout.shapes[0].x0 === 40")
    assert page.evaluate("document.getElementById('travel').layout.shapes[3].x0") == 40
    state = None
    for _ in range(50):
        state = page.evaluate("fetch('api/viewer/state', {credentials: 'same-origin'}).then((r) => r.json())")
        if abs(state["t"] - 40) < 0.05:
            break
        page.wait_for_timeout(100)
    assert abs(state["t"] - 40) < 0.05, state
    # play: the server's clock runs, the slider and the cursor follow; pause stops it
    page.click("#play")
    page.wait_for_function("Number(document.getElementById('time-slider').value) > 40.5", timeout=15_000)
    page.wait_for_function("document.getElementById('overlays').layout.shapes[0].x0 > 40.5")
    page.click("#play")
    page.wait_for_function("document.getElementById('play').getAttribute('aria-label') === 'Play'")
    page.wait_for_timeout(1500)  # let the viewer draw a few frames for the screenshot
    page.locator(".viewer-card").screenshot(path=str(Path(shot(page, "viewer")).with_name("viewer-card.png")))
    assert page.mt_log.problems() == []


def test_exports(page, mt_server, tmp_path, browser) -> None:  # type: ignore[no-untyped-def]
    open_dashboard(page, mt_server)
    with page.expect_download() as dl:
        page.click("#export-json")
    p = tmp_path / "a.json"
    dl.value.save_as(p)
    d = json.loads(p.read_text())
    assert set(d) == {"name", "axes", "notes"}
    assert set(d["axes"]) == {"surge", "sway", "heave", "roll", "pitch", "yaw"}
    assert d["axes"]["surge"] == page.evaluate("window.__mt.state.a.axes.surge")

    with page.expect_download(timeout=T(60_000)) as dl:
        page.click("#export-report")
    rp = tmp_path / "report.html"
    dl.value.save_as(rp)
    html = rp.read_text(encoding="utf-8")
    assert "<svg" in html and "data:image/png;base64," in html
    assert "motiontune-data" in html and "shuttle" in html.lower()
    assert not re.search(r"""<(script|link|img)[^>]+(src|href)=["']https?:""", html), "report must be self-contained"
    # it opens with every network request refused
    ctx = browser.new_context(offline=True)
    requests: list[str] = []
    ctx.on("request", lambda r: requests.append(r.url))
    rpage = ctx.new_page()
    rpage.goto(rp.as_uri())
    assert rpage.locator("h1").inner_text().startswith("Motion-cueing comparison report")
    assert rpage.locator("img").count() >= 3
    widths = rpage.evaluate("[...document.images].map((i) => i.naturalWidth)")
    assert all(w > 100 for w in widths), widths
    rpage.screenshot(path=str(Path(shot(page, "exports")).with_name("report.png")), full_page=True)
    assert [u for u in requests if not u.startswith(("file:", "data:"))] == []
    ctx.close()


def test_token_protected_server(page, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """With an access token the page opened as /?token=T works: API calls, SSE and all, via the cookie."""
    srv = Server(tmp_path / "data", ARTIFACTS / "browser-server-token.log", token="s3cret-token").start()
    try:
        resp = page.goto(srv.url)
        assert resp is not None and resp.status == 401
        page.goto(srv.url + "?token=s3cret-token")
        page.wait_for_function("window.__mt && window.__mt.ready === true", timeout=60_000)
        assert "token" not in page.url
        assert overlay_series(page, "surge", "set A")
        problems = [p for p in page.mt_log.problems() if "status of 401" not in p]
        assert problems == [], problems
    finally:
        srv.stop()


def test_no_request_left_the_machine(page, mt_server) -> None:  # type: ignore[no-untyped-def]
    """Runs last: across every test, nothing was fetched from anywhere but 127.0.0.1."""
    open_dashboard(page, mt_server)
    page.frame_locator("#viewer-frame").locator("canvas").first.wait_for(state="visible", timeout=T(60_000))
    page.wait_for_timeout(1000)
    assert BLOCKED == [], BLOCKED
