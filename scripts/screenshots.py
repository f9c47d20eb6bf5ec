"""Regenerate the README's dashboard screenshots (docs/img/first_screen.png, optimised_comparison.png,
cab_3d.png) from a real server and real Chromium, as a user reaches those states.

    .venv/bin/python scripts/screenshots.py            # after scripts/setup.sh --test (Playwright)

A server on a free 127.0.0.1 port with a fresh data dir (the samples seeded as by scripts/run.sh):
1. the first screen: the Shuttle, standard set A against the shipped optimised set B;
2. after an optimisation run from the page (seed 0, result as B), the comparison panels;
3. the 3D view expanded, playing at t = 62 s (viser's software-WebGL notice closed first).

    .venv/bin/python scripts/screenshots.py --live     # the Live tab's (docs/img/live_*.png)

``--live``: a server with ``--live-input``/``--live-output``, a real JSBSim flight streaming FGNetFDM into
it and ``motiontune base-emulator`` as the base: the Live tab during the flight (live_flight.png), after
a one-click A -> B switch (live_switch.png), and a 20 s recording opened in the tuning view
(live_recording.png).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))          # mt_testutil
sys.path.insert(0, str(REPO / "tests" / "browser"))

from mt_browser import CHROMIUM, CHROMIUM_ARGS, VIEWPORT, Server, open_dashboard, wait_js  # noqa: E402

OUT = REPO / "docs" / "img"


def _close_webgl_notice(page) -> None:  # type: ignore[no-untyped-def]
    """viser shows a notice when WebGL runs in software (headless Chromium): close it if present."""
    frame = page.frame_locator("#viewer-frame")
    note = frame.get_by_text("Software WebGL rendering detected")
    if note.count():
        frame.locator(".mantine-Notification-closeButton, button[aria-label='Close'], .mantine-CloseButton-root"
                      ).first.click(timeout=5_000)
        note.wait_for(state="hidden", timeout=5_000)


def main() -> int:
    from playwright.sync_api import sync_playwright

    OUT.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="mt-shots-") as tmp:
        server = Server(Path(tmp) / "data", Path(tmp) / "server.log").start(timeout=300)
        try:
            with sync_playwright() as pw:
                browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                page = browser.new_page(viewport=VIEWPORT)
                open_dashboard(page, server, timeout_ms=180_000)
                wait_js(page, "window.__mt.viewer.scenes > 0 && !window.__mt.viewer.loading", timeout=120_000)
                page.frame_locator("#viewer-frame").locator("canvas").first.wait_for(timeout=60_000)
                time.sleep(2)
                _close_webgl_notice(page)
                page.evaluate("window.scrollTo(0, 0)")
                page.wait_for_timeout(500)
                page.screenshot(path=str(OUT / "first_screen.png"))
                # an optimisation from the page: its result becomes set B
                b_before = page.evaluate("window.__mt.state.b && window.__mt.state.b.id")
                page.fill("#seed", "0")
                page.click("#opt-start")
                wait_js(page, "document.getElementById('opt-status').textContent.startsWith('done')", timeout=600_000)
                wait_js(page, "(id) => window.__mt.state.b && window.__mt.state.b.id !== id && "
                              "window.__mt.state.drive.compare", b_before, timeout=60_000)
                page.evaluate("window.scrollTo(0, 0)")
                page.set_viewport_size({"width": VIEWPORT["width"], "height": 1400})  # charts, cards and the result
                page.wait_for_timeout(1500)
                page.screenshot(path=str(OUT / "optimised_comparison.png"))
                page.set_viewport_size(VIEWPORT)
                # the 3D view, expanded, at 62 s
                page.click("#viewer-expand")
                page.evaluate("() => { const s = document.getElementById('time-slider'); s.value = '62'; "
                              "s.dispatchEvent(new Event('input', {bubbles: true})); }")
                page.wait_for_timeout(2500)
                _close_webgl_notice(page)
                page.screenshot(path=str(OUT / "cab_3d.png"))
                browser.close()
        finally:
            server.stop()
    for name in ("first_screen", "optimised_comparison", "cab_3d"):
        print(OUT / f"{name}.png")
    return 0


GENTLE_A = {"name": "gentle A", "axes": {a: {"gain": 0.3, "washout": 1.0}
                                         for a in ("surge", "sway", "heave", "roll", "pitch", "yaw")}}
GENTLE_B = {"name": "gentle B", "axes": {a: {"gain": 0.2, "washout": 1.0}
                                         for a in ("surge", "sway", "heave", "roll", "pitch", "yaw")}}


def _js_click(page, sel: str) -> None:  # type: ignore[no-untyped-def]
    """A click through the DOM (a renderer busy drawing under load can hold Playwright's click for long)."""
    page.wait_for_selector(sel, timeout=60_000)
    page.evaluate("(s) => document.querySelector(s).click()", sel)


def _try_close_notice(page) -> None:  # type: ignore[no-untyped-def]
    try:
        _close_webgl_notice(page)
    except Exception as e:  # noqa: BLE001 - cosmetic: the notice stays in the corner
        print(f"viser notice not closed: {e.__class__.__name__}")


def live_main() -> int:
    import json
    import signal
    import socket
    import subprocess
    import urllib.request

    from playwright.sync_api import sync_playwright

    def udp_port() -> int:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sk:
            sk.bind(("127.0.0.1", 0))
            return int(sk.getsockname()[1])

    OUT.mkdir(parents=True, exist_ok=True)
    pin, pout = udp_port(), udp_port()
    with tempfile.TemporaryDirectory(prefix="mt-shots-live-") as tmp:
        emu = subprocess.Popen([sys.executable, "-m", "server.cli", "base-emulator", "--port", str(pout),
                                "--duration", "900"], cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        sender = None
        server = Server(Path(tmp) / "data", Path(tmp) / "server.log",
                        args=("--live-input", f"fgnetfdm://127.0.0.1:{pin}", "--live-output",
                              f"mbe://127.0.0.1:{pout}", "--live-rate", "100"))
        try:
            server.start(timeout=300)
            ids = []
            for body in (GENTLE_A, GENTLE_B):
                req = urllib.request.Request(server.url + "api/parameter-sets", data=json.dumps(body).encode(),
                                             headers={"Content-Type": "application/json"}, method="POST")
                with urllib.request.urlopen(req, timeout=60) as r:
                    ids.append(json.loads(r.read())["id"])
            with sync_playwright() as pw:
                browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                page = browser.new_page(viewport={"width": VIEWPORT["width"], "height": 1250})
                open_dashboard(page, server, timeout_ms=180_000)
                # the flight starts now: the sender's c172p is not meant for minutes of doublets
                sender = subprocess.Popen([sys.executable, "-m", "server.live.jsbsim_sender", "--port", str(pin),
                                           "--duration", "300"], cwd=REPO, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL)
                page.select_option("#set-a", ids[0])
                page.select_option("#set-b", ids[1])
                _js_click(page, "#tab-live")
                wait_js(page, "window.__mt.live.state && window.__mt.live.state.input.packets_per_s > 20",
                        timeout=60_000)
                _js_click(page, "#live-engage")
                wait_js(page, "window.__mt.live.state.state === 'running'", timeout=120_000)
                time.sleep(14)
                _try_close_notice(page)
                page.screenshot(path=str(OUT / "live_flight.png"))
                _js_click(page, "#live-switch")
                wait_js(page, "window.__mt.live.switches.length === 1", timeout=30_000)
                time.sleep(8)
                page.screenshot(path=str(OUT / "live_switch.png"))
                page.fill("#live-rec-name", "c172p gentle banks")
                _js_click(page, "#live-record")
                wait_js(page, "window.__mt.live.state.recording && window.__mt.live.state.recording.since_s >= 20",
                        timeout=90_000)
                page.keyboard.press("Escape")
                wait_js(page, "document.getElementById('live-open-rec')", timeout=60_000)
                _js_click(page, "#live-open-rec")
                wait_js(page, "window.__mt.state.traj && window.__mt.state.traj.name === 'c172p gentle banks' && "
                              "window.__mt.settled()", timeout=120_000)
                time.sleep(2)
                page.evaluate("window.scrollTo(0, 0)")
                page.screenshot(path=str(OUT / "live_recording.png"))
                browser.close()
        finally:
            if sender is not None:
                sender.kill()
            server.stop()
            emu.send_signal(signal.SIGTERM)
            emu.wait(30)
    for name in ("live_flight", "live_switch", "live_recording"):
        print(OUT / f"{name}.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(live_main() if "--live" in sys.argv[1:] else main())
