"""Regenerate the README's dashboard screenshots (docs/img/first_screen.png, optimised_comparison.png,
cab_3d.png) from a real server and real Chromium, as a user reaches those states.

    .venv/bin/python scripts/screenshots.py            # after scripts/setup.sh --test (Playwright)

A server on a free 127.0.0.1 port with a fresh data dir (the samples seeded as by scripts/run.sh):
1. the first screen: the Shuttle, standard set A against the shipped optimised set B;
2. after an optimisation run from the page (seed 0, result as B), the comparison panels;
3. the 3D view expanded, playing at t = 62 s (viser's software-WebGL notice closed first).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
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


if __name__ == "__main__":
    raise SystemExit(main())
