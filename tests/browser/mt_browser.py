"""Helpers for the browser tests: the server subprocess, the offline guard, page utilities.

Every request the page makes to anything but 127.0.0.1 is aborted and recorded in
``BLOCKED``; ``test_no_request_left_the_machine`` asserts that list stays empty, which proves
that the dashboard needs no CDN.  Screenshots go to ``test-artifacts/`` (git-ignored).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from urllib.parse import urlsplit

from mt_server import ServerProcess, free_port  # noqa: F401 - free_port: re-exported for the browser tests
from mt_testutil import timeout_factor

REPO = Path(__file__).resolve().parents[2]
ARTIFACTS = REPO / "test-artifacts"
CHROMIUM = os.environ.get("MOTIONTUNE_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--disable-background-networking",
    "--no-first-run", "--no-default-browser-check", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]
VIEWPORT = {"width": 1680, "height": 1050}



def T(ms: float) -> float:  # noqa: N802 - short on purpose: timeout=T(60_000)
    """A timeout ceiling (ms) written for a quiet machine, scaled by :func:`timeout_factor`."""
    return ms * timeout_factor()


#: every URL the page tried to fetch from somewhere other than 127.0.0.1 (session-wide)
BLOCKED: list[str] = []


def _local(url: str) -> bool:
    parts = urlsplit(url)
    if parts.scheme in ("data", "blob", "about"):
        return True
    return parts.hostname == "127.0.0.1"


class Server(ServerProcess):
    """The browser tests' server: :class:`mt_server.ServerProcess` (the one harness) with its log at
    ``log_path`` and ``url`` ending in ``/`` (the page's address); no test-only job kinds, no job
    worker warm-up (the pool starts on the first job, from the numba cache)."""

    def __init__(self, data_dir: Path, log_path: Path, token: str | None = None, args: tuple[str, ...] = (), *,
                 warm: bool = False) -> None:
        # args: more ``serve`` options (e.g. --live-input, --live-output)
        super().__init__(data_dir, token=token, args=args, warm=warm, test_jobs=False, log_path=log_path)
        self.url = f"http://127.0.0.1:{self.port}/"

    def start(self, timeout: float = 120.0) -> Server:
        super().start(timeout)
        return self



class PageLog:
    def __init__(self) -> None:
        self.console_errors: list[str] = []
        self.page_errors: list[str] = []
        self.failed: list[str] = []

    def problems(self) -> list[str]:
        return self.console_errors + self.page_errors



def wait_js(page, expression: str, arg: object = None, timeout: float = 30_000,  # type: ignore[no-untyped-def]
            polling: float = 50) -> object:
    """``page.wait_for_function`` that works under the dashboard's Content-Security-Policy.

    Playwright's own ``wait_for_function`` builds its predicate with ``new Function`` inside the
    page, which ``script-src 'self'`` (no 'unsafe-eval') forbids; ``page.evaluate`` runs through
    the DevTools protocol and is not subject to the page's CSP.  ``expression`` is a JS expression
    or a function of ``arg``; returns the first truthy value (or raises ``TimeoutError``).
    ``timeout`` (ms) is a ceiling for a quiet machine, scaled by :func:`timeout_factor`.
    """
    timeout = T(timeout)
    js = f"(arg) => {{ const f = ({expression}); return typeof f === 'function' ? f(arg) : f; }}"
    deadline = time.monotonic() + timeout / 1000
    last_err: Exception | None = None
    while True:
        try:
            v = page.evaluate(js, arg)
            if v:
                return v
            last_err = None
        except Exception as e:  # noqa: BLE001 - e.g. a navigation in progress, or a TypeError not yet resolved
            if "Target page, context or browser has been closed" in str(e):
                raise
            last_err = e
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout:.0f} ms waiting for {expression!r}"
                               + (f" (last error: {last_err})" if last_err else ""))
        time.sleep(polling / 1000)


def open_dashboard(page, server: Server, timeout_ms: int = 60_000) -> None:  # type: ignore[no-untyped-def]
    """Load the page and wait until the first drive has been drawn (``timeout_ms`` scaled as in wait_js)."""
    page.goto(server.url, timeout=T(30_000))
    wait_js(page, "window.__mt && window.__mt.ready === true", timeout=timeout_ms)


def point_position(page, chart_id: str, axis: str) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """Screen position (CSS px) of set A's point for ``axis`` on a fidelity chart."""
    return page.evaluate(
        """([id, axis]) => {
             const el = document.getElementById(id), fl = el._fullLayout, r = el.getBoundingClientRect();
             const p = window.__mt.state.a.axes[axis], xr = fl.xaxis.range, yr = fl.yaxis.range;
             return {x: r.left + fl._size.l + (p.washout - xr[0]) / (xr[1] - xr[0]) * fl._size.w,
                     y: r.top + fl._size.t + (1 - (p.gain - yr[0]) / (yr[1] - yr[0])) * fl._size.h};
           }""", [chart_id, axis])


def press_and_move(page, chart_id: str, axis: str, steps: int, dx: float, dy: float,  # type: ignore[no-untyped-def]
                   wait_ms: int) -> dict[str, float]:
    """Press on set A's ``axis`` point and move by (dx, dy) px per step, ``wait_ms`` apart; the
    button stays down.  Returns where the press was."""
    p = point_position(page, chart_id, axis)
    page.mouse.move(p["x"], p["y"])
    page.mouse.down()
    for k in range(1, steps + 1):
        page.mouse.move(p["x"] + dx * k, p["y"] + dy * k)
        page.wait_for_timeout(wait_ms)
    return p


def overlay_series(page, axis: str, name: str = "set A") -> list[float]:  # type: ignore[no-untyped-def]
    """The y data currently plotted for one overlay trace (display units)."""
    return page.evaluate(
        """([axis, name]) => {
             const order = ["surge", "roll", "sway", "pitch", "heave", "yaw"];
             const i = order.indexOf(axis) + 1, ya = i === 1 ? "y" : "y" + i;
             const tr = document.getElementById("overlays").data.find((t) => t.yaxis === ya && t.name === name);
             return tr ? Array.from(tr.y) : null;
           }""", [axis, name])


def shot(page, name: str) -> Path:  # type: ignore[no-untyped-def]
    ARTIFACTS.mkdir(exist_ok=True)
    path = ARTIFACTS / f"{name}.png"
    page.screenshot(path=str(path), full_page=True)
    return path


# every fidelity label (plotly annotation named label-*) and marker, with each chart's plot area
GEOMETRY_JS = """() => {
  const out = {};
  for (const id of ["fid-translation", "fid-rotation"]) {
    const el = document.getElementById(id), fl = el._fullLayout, r = el.getBoundingClientRect();
    const area = {x0: r.left + fl._size.l, y0: r.top + fl._size.t, x1: r.left + fl._size.l + fl._size.w,
                  y1: r.top + fl._size.t + fl._size.h};
    const anns = fl.annotations;
    const labels = [...el.querySelectorAll(".infolayer g.annotation")].map((g) => {
      const i = Number(g.getAttribute("data-index")), a = anns[i];
      const b = g.querySelector(".annotation-text-g").getBoundingClientRect();
      return {name: a.name || "", text: a.text, x0: b.left, y0: b.top, x1: b.right, y1: b.bottom};
    }).filter((l) => l.name.startsWith("label-"));
    const markers = [...el.querySelectorAll(".scatterlayer .trace")].flatMap((t) =>
      [...t.querySelectorAll(".points path")].map((p) => {
        const b = p.getBoundingClientRect(); return {x: (b.left + b.right) / 2, y: (b.top + b.bottom) / 2};
      }));
    out[id] = {area, labels, markers};
  }
  return out;
}"""


def _overlap(a: dict[str, float], b: dict[str, float]) -> bool:
    return a["x0"] < b["x1"] - 0.5 and b["x0"] < a["x1"] - 0.5 and a["y0"] < b["y1"] - 0.5 and b["y0"] < a["y1"] - 0.5


def assert_fidelity_geometry(page) -> None:  # type: ignore[no-untyped-def]
    geo = page.evaluate(GEOMETRY_JS)
    for chart, g in geo.items():
        a = g["area"]
        n_sets = 2 if page.evaluate("!!window.__mt.state.b") else 1
        assert len(g["labels"]) == 3 * n_sets, (chart, g["labels"])
        assert len(g["markers"]) == 3 * n_sets, (chart, g["markers"])
        for m in g["markers"]:
            assert a["x0"] - 0.5 <= m["x"] <= a["x1"] + 0.5 and a["y0"] - 0.5 <= m["y"] <= a["y1"] + 0.5, (chart, m, a)
        for lb in g["labels"]:
            assert (a["x0"] - 1 <= lb["x0"] and lb["x1"] <= a["x1"] + 1 and a["y0"] - 1 <= lb["y0"]
                    and lb["y1"] <= a["y1"] + 1), (chart, lb, a)
        ls = g["labels"]
        for i in range(len(ls)):
            for j in range(i + 1, len(ls)):
                assert not _overlap(ls[i], ls[j]), (chart, ls[i], ls[j])
