"""Browser benchmark: drag-to-redraw latency and page load time of the dashboard.

Starts a real motiontune server (subprocess, temporary data dir) and a real Chromium, opens
the dashboard on the Shuttle sample (the default trajectory, sets A = shuttle-standard and
B = shuttle-optimised), then:

- page load: navigation start -> ``mt-ready`` (first drive drawn: fidelity charts, overlays,
  metrics, travel), over fresh browser contexts;
- drag-to-redraw: a fidelity point is dragged with the mouse; the page marks ``mt-edit`` on
  pointer-up and ``mt-redraw`` once the six overlays have been redrawn from the drive answer
  for the released position (``performance.measure("mt-drag-to-redraw")``);
- release while moving: the same, with the last move straight into the release (the answer for
  the released position is not in yet);
- table edit: the same measure from a committed table cell (always a new drive).

Also recorded per drag: the same latency from the pointer-up event's own timestamp (includes any
main-thread backlog before the handler ran), how many times the overlays were redrawn while the
point was still held, whether the overlays were patched or fully redrawn, and whether they
already showed the released state (nothing left to draw).

Target: drag-to-redraw median <= 80 ms and p90 <= 150 ms.  Prints a summary and writes
bench/results/browser.json (or --out).  ``--repo DIR`` benchmarks another checkout with this same
procedure (e.g. a base commit unpacked with ``git archive``), for before/after runs back to back.

    .venv/bin/python bench/bench_browser.py [--drags 20] [--loads 3] [--repo DIR --out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from urllib.parse import urlsplit

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "bench" / "results" / "browser.json"
CHROMIUM = os.environ.get("MOTIONTUNE_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--disable-background-networking",
        "--no-first-run", "--no-default-browser-check", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
TARGET_MEDIAN_MS = 80.0
TARGET_P90_MS = 150.0

POINT_JS = """([id, axis]) => {
  const el = document.getElementById(id), fl = el._fullLayout, r = el.getBoundingClientRect();
  const p = window.__mt.state.a.axes[axis], xr = fl.xaxis.range, yr = fl.yaxis.range;
  return {x: r.left + fl._size.l + (p.washout - xr[0]) / (xr[1] - xr[0]) * fl._size.w,
          y: r.top + fl._size.t + (1 - (p.gain - yr[0]) / (yr[1] - yr[0])) * fl._size.h};
}"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_server(data_dir: Path, log: Path, repo: Path = REPO) -> tuple[subprocess.Popen[bytes], str]:
    port = free_port()
    env = dict(os.environ)
    env.setdefault("NUMBA_CACHE_DIR", str(repo / ".numba_cache"))
    env.pop("MOTIONTUNE_TOKEN", None)
    fh = open(log, "wb")  # noqa: SIM115 - lives as long as the server
    proc = subprocess.Popen([sys.executable, "-m", "server.cli", "serve", "--port", str(port),
                             "--data-dir", str(data_dir)], cwd=repo, env=env, stdout=fh, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}/"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"server exited: {log.read_text()[-2000:]}")
        try:
            with urllib.request.urlopen(url + "api/health", timeout=2):
                return proc, url
        except OSError:
            time.sleep(0.25)
    proc.kill()
    raise SystemExit("server did not start")


def git_commit(repo: Path) -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=repo, capture_output=True, text=True, timeout=10)
    except OSError:
        return None
    return out.stdout.strip() or None


def summary(xs: list[float]) -> dict[str, float]:
    if not xs:
        return {}
    s = sorted(xs)
    return {"n": len(s), "median": round(statistics.median(s), 1), "mean": round(statistics.fmean(s), 1),
            "p90": round(s[min(len(s) - 1, int(0.9 * len(s)))], 1), "min": round(s[0], 1), "max": round(s[-1], 1)}


def guard(blocked: list[str]):  # type: ignore[no-untyped-def]
    def handler(route, request) -> None:  # type: ignore[no-untyped-def]
        parts = urlsplit(request.url)
        if parts.scheme in ("data", "blob") or parts.hostname == "127.0.0.1":
            route.continue_()
        else:
            blocked.append(request.url)
            route.abort()
    return handler


def wait_js(page, expression: str, arg: object = None, timeout: float = 30_000) -> object:  # type: ignore[no-untyped-def]
    """Poll a JS expression (or function of ``arg``) until truthy.  Playwright's wait_for_function
    needs eval in the page, which the dashboard's Content-Security-Policy forbids."""
    js = f"(arg) => {{ const f = ({expression}); return typeof f === 'function' ? f(arg) : f; }}"
    deadline = time.monotonic() + timeout / 1000
    while True:
        try:
            v = page.evaluate(js, arg)
            if v:
                return v
        except Exception:  # noqa: BLE001 - not ready yet (navigation, state not built)
            pass
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out waiting for {expression!r}")
        time.sleep(0.005)


def wait_latency(page, n: int) -> dict[str, float]:  # type: ignore[no-untyped-def]
    wait_js(page, "(n) => window.__mt.latencies.length > n", n, timeout=30_000)
    page.wait_for_timeout(250)  # let the trailing metrics/travel redraw finish before the next edit
    return page.evaluate("window.__mt.latencies.at(-1)")


def one_drag(page, plan: list[tuple[str, str]], k: int, moves: int,  # type: ignore[no-untyped-def]
             last: tuple[int, int] | None = None) -> dict[str, object]:
    """Press on a set-A point, ``moves`` moves of (6, 3) px 16 ms apart, optionally one more move
    by ``last`` px straight into the release; the latency record of that release."""
    cid, axis = plan[k % len(plan)]
    n = page.evaluate("window.__mt.latencies.length")
    pt = page.evaluate(POINT_JS, [cid, axis])
    sign = 1 if (k // len(plan)) % 2 == 0 else -1
    page.mouse.move(pt["x"], pt["y"])
    page.mouse.down()
    before = page.evaluate("window.__mt.overlayDraws ?? null")
    for i in range(1, moves + 1):
        page.mouse.move(pt["x"] - sign * 6 * i, pt["y"] + sign * 3 * i)
        page.wait_for_timeout(16)
    held = page.evaluate("window.__mt.overlayDraws ?? null")
    if last is not None:
        page.mouse.move(pt["x"] - sign * last[0], pt["y"] + sign * last[1])
    page.mouse.up()
    lat = wait_latency(page, n)
    lat["redraws_while_held"] = None if before is None else held - before
    return lat


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--drags", type=int, default=20)
    ap.add_argument("--edits", type=int, default=10)
    ap.add_argument("--flicks", type=int, default=20)
    ap.add_argument("--loads", type=int, default=3)
    ap.add_argument("--repo", type=Path, default=REPO, help="checkout whose server and web/ are measured")
    ap.add_argument("--out", type=Path, default=OUT, help="result JSON (default bench/results/browser.json)")
    args = ap.parse_args()
    repo = args.repo.resolve()

    from playwright.sync_api import sync_playwright

    blocked: list[str] = []
    load_start = round(os.getloadavg()[0], 2)
    with tempfile.TemporaryDirectory(prefix="mt-bench-browser-") as tmp:
        proc, url = start_server(Path(tmp) / "data", Path(tmp) / "server.log", repo)
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
                version = browser.version
                loads = []
                for _ in range(args.loads + 1):       # the first load warms the server's caches
                    ctx = browser.new_context(viewport={"width": 1680, "height": 1050})
                    ctx.route("**/*", guard(blocked))
                    page = ctx.new_page()
                    page.goto(url)
                    wait_js(page, "window.__mt && window.__mt.ready", timeout=120_000)
                    loads.append(page.evaluate(
                        """(() => { const n = performance.getEntriesByType('navigation')[0];
                                    return {ready: performance.getEntriesByName('mt-ready')[0].startTime,
                                            dom_content_loaded: n.domContentLoadedEventEnd, load: n.loadEventEnd}; })()"""))
                    ctx.close()
                cold, warm = loads[0], loads[1:]

                ctx = browser.new_context(viewport={"width": 1680, "height": 1050})
                ctx.route("**/*", guard(blocked))
                page = ctx.new_page()
                page.goto(url)
                wait_js(page, "window.__mt && window.__mt.ready", timeout=120_000)
                page.wait_for_timeout(1500)
                traj = page.evaluate("window.__mt.state.traj.name")
                plan = [("fid-translation", "surge"), ("fid-translation", "heave"), ("fid-rotation", "pitch"),
                        ("fid-rotation", "roll")]
                drags = [one_drag(page, plan, k, moves=5) for k in range(args.drags)]
                # release while moving: a last move straight into the release, so the answer for the
                # released position is not in yet (the case the overlays have not caught up with)
                flicks = [one_drag(page, plan, k, moves=3, last=(30, 15)) for k in range(args.flicks)]
                edits = []
                for k in range(args.edits):
                    n = page.evaluate("window.__mt.latencies.length")
                    cell = page.locator("#ptable input[data-axis=yaw][data-field=gain]")
                    cell.fill(f"{0.4 + 0.03 * k:.2f}")
                    cell.press("Enter")
                    edits.append(wait_latency(page, n))
                drive_points = page.evaluate("window.__mt.state.drive.time.length")
                ctx.close()
                browser.close()
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()

    dmed = statistics.median([d["total"] for d in drags]) if drags else None
    dsum = summary([d["total"] for d in drags])
    from_event = [d["from_event"] for d in drags if d.get("from_event") is not None]
    res = {
        "repo": str(repo),
        "commit": git_commit(repo),
        "trajectory": traj,
        "points_per_series": drive_points,
        "target_ms": {"median": TARGET_MEDIAN_MS, "p90": TARGET_P90_MS},
        "drag_to_redraw_ms": dsum,
        "drag_request_ms": summary([d["request"] for d in drags]),
        "drag_overlay_render_ms": summary([d["render"] for d in drags]),
        "drag_from_pointerup_event_ms": summary(from_event),
        "drag_overlay_paths": {k: sum(1 for d in drags if d.get("path") == k) for k in ("patch", "full")},
        "drags_already_shown_at_release": sum(1 for d in drags if d.get("shown")),
        "overlay_redraws_while_held": summary([float(d["redraws_while_held"]) for d in drags
                                               if d.get("redraws_while_held") is not None]),
        "release_while_moving_ms": summary([d["total"] for d in flicks]),
        "release_while_moving_already_shown": sum(1 for d in flicks if d.get("shown")),
        "table_edit_to_redraw_ms": summary([d["total"] for d in edits]),
        "table_edit_request_ms": summary([d["request"] for d in edits]),
        "table_edit_overlay_render_ms": summary([d["render"] for d in edits]),
        "page_load_ready_ms": {"cold": round(cold["ready"], 1), **summary([x["ready"] for x in warm])},
        "page_load_event_ms": summary([x["load"] for x in warm]),
        "meets_target": bool(drags) and dmed is not None and dmed <= TARGET_MEDIAN_MS and dsum["p90"] <= TARGET_P90_MS,
        "samples": {"drag": drags, "release_while_moving": flicks, "table_edit": edits},
        "blocked_requests": blocked,
        "environment": {"chromium": version, "cpus": os.cpu_count(), "loadavg_1m_start": load_start,
                        "loadavg_1m": round(os.getloadavg()[0], 2),
                        "python": platform.python_version(), "rendering": "headless, SwiftShader (software)"},
        "when": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    d = res["drag_to_redraw_ms"]
    print(f"{repo} @ {res['commit']}: trajectory {traj}, {drive_points} points per series")
    print(f"drag-to-redraw   min {d['min']} ms  median {d['median']} ms  p90 {d['p90']} ms  max {d['max']} ms  "
          f"(target median <= {TARGET_MEDIAN_MS:.0f}, p90 <= {TARGET_P90_MS:.0f} ms: {'met' if res['meets_target'] else 'NOT met'})")
    print(f"  of which drive request median {res['drag_request_ms']['median']} ms, overlay redraw median "
          f"{res['drag_overlay_render_ms']['median']} ms; overlays {res['drag_overlay_paths']}, "
          f"already shown at release {res['drags_already_shown_at_release']}")
    fe = res["drag_from_pointerup_event_ms"]
    if fe:
        print(f"  from the pointer-up event's timestamp: median {fe['median']} ms  p90 {fe['p90']} ms")
    rw = res["overlay_redraws_while_held"]
    if rw:
        print(f"  overlay redraws while the point was held (5 moves in ~0.1 s): median {rw['median']}  max {rw['max']}")
    f = res["release_while_moving_ms"]
    print(f"release while moving: min {f['min']} ms  median {f['median']} ms  p90 {f['p90']} ms  "
          f"(already shown {res['release_while_moving_already_shown']} of {f['n']})")
    e = res["table_edit_to_redraw_ms"]
    print(f"table-edit-to-redraw min {e['min']} ms  median {e['median']} ms  p90 {e['p90']} ms  (request median "
          f"{res['table_edit_request_ms']['median']} ms, overlays {res['table_edit_overlay_render_ms']['median']} ms)")
    pl = res["page_load_ready_ms"]
    print(f"page load to first full draw: cold {pl['cold']} ms, warm median {pl.get('median')} ms; "
          f"load event median {res['page_load_event_ms'].get('median')} ms")
    print(f"external requests attempted: {len(blocked)}; load average {res['environment']['loadavg_1m']} "
          f"on {res['environment']['cpus']} CPUs")
    print(f"saved {args.out}")


if __name__ == "__main__":
    main()
