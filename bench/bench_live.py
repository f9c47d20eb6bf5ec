"""Live in real time: a real JSBSim flight streaming FGNetFDM at 60 Hz into `motiontune live` and the MB-E
emulator, at 100, 500 and 1000 Hz output (issue 23 item 6).

    python bench/bench_live.py [--duration 60] [--rates 100,500,1000] [--variants default,sleep] [--tag T]

For each rate (and each variant of the loop's real-time settings, run one after the other so that
they see the same load): the live summary's deadline misses, compute_ms and latency_ms percentiles,
the output period jitter, the loop's longest pause, what the loop got from the scheduler
(``realtime``: SCHED_FIFO or not, CPU, spin margin), the CPU time of the live process, the loop
thread, the sender (JSBSim) and the emulator (user + system, % of one CPU over the run), the
machine's busy and steal share from /proc/stat, and the load average at the start and end.
Targets: misses <= 0.1 %, compute p99 <= 0.5 ms, latency p99 <= one period + 1 ms (2 ms at
1000 Hz), jitter p99 <= 1 ms at 1000 Hz.  Writes bench/results/live_<T>.json (T default: the
duration, e.g. live_60s.json).

Variants: ``default`` (the CLI's defaults: SCHED_FIFO if permitted, spin 0.3 ms or a quarter
period), ``sleep`` (--no-realtime --spin-us 0: the plain sleeping loop), ``spin`` (--no-realtime,
spin only), ``fifo`` (SCHED_FIFO, --spin-us 0), ``pinned`` (default + --cpu LAST).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
from runinfo import loadavg, run_info  # noqa: E402

PARAMS = {"axes": {a: {"gain": 0.4, "washout": 1.0} for a in ("surge", "sway", "heave", "roll", "pitch", "yaw")}}


def _port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


VARIANTS = {"default": [], "sleep": ["--no-realtime", "--spin-us", "0"], "spin": ["--no-realtime"],
            "fifo": ["--spin-us", "0"], "pinned": ["--cpu", str((os.cpu_count() or 1) - 1)]}


def _cpu_stat() -> list[int]:
    with open("/proc/stat") as f:
        return [int(v) for v in f.readline().split()[1:]]


def _machine(a: list[int], b: list[int]) -> dict[str, float]:
    d = [y - x for x, y in zip(a, b, strict=False)]
    total = sum(d[:8]) or 1
    idle = d[3] + d[4]
    return {"busy_pct": round(100.0 * (total - idle) / total, 1), "steal_pct": round(100.0 * d[7] / total, 2)}


def _reap(proc: subprocess.Popen[bytes]) -> float:
    """Wait for ``proc``; its CPU seconds (user + system) from wait4."""
    _pid, status, ru = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return ru.ru_utime + ru.ru_stime


def one(rate: int, duration: float, tmp: Path, variant: str = "default") -> dict[str, object]:
    py = sys.executable
    pin, pout = _port(), _port()
    (tmp / "set.json").write_text(json.dumps(PARAMS))
    emu = subprocess.Popen([py, "-m", "server.cli", "base-emulator", "--port", str(pout), "--duration",
                            str(duration + 120)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    err = (tmp / f"live{rate}.err").open("wb")
    live = subprocess.Popen([py, "-m", "server.cli", "live", "--input", f"fgnetfdm://127.0.0.1:{pin}", "--output",
                             f"mbe://127.0.0.1:{pout}", "--params", str(tmp / "set.json"), "--simulator", "vms",
                             "--rate", str(rate), "--duration", str(duration + 60), *VARIANTS[variant]], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=err)
    end = time.monotonic() + 60
    while b"waiting for the base" not in (tmp / f"live{rate}.err").read_bytes() and time.monotonic() < end:
        time.sleep(0.1)
    load0 = loadavg()
    stat0 = _cpu_stat()
    t0 = time.monotonic()
    sender = subprocess.Popen([py, "-m", "server.live.jsbsim_sender", "--port", str(pin), "--duration",
                               str(duration)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    cpu_sender = _reap(sender)
    assert live.stdout is not None
    out = live.stdout.read()        # the summary, written when live has parked
    cpu_live = _reap(live)
    wall = time.monotonic() - t0
    machine = _machine(stat0, _cpu_stat())
    emu.send_signal(signal.SIGTERM)
    cpu_emu = _reap(emu)
    s = json.loads(out)
    ticks = s["packets_out"]
    period_ms = 1000.0 / rate
    res = {
        "rate_hz": rate, "flight_s": duration, "packets_in": s["packets_in"], "packets_out": ticks,
        "deadline_misses": s["deadline_misses"], "slots": ticks + s["deadline_misses"],
        "miss_pct": round(100.0 * s["deadline_misses"] / max(ticks + s["deadline_misses"], 1), 4),
        "compute_ms": s["compute_ms"], "latency_ms": s["latency_ms"], "period_jitter_ms": s["period_jitter_ms"],
        "max_pause_ms": s["max_pause_ms"], "max_pause_at_s": s.get("max_pause_at_s"),
        "states": [t["to"] for t in s["states"]], "state_times_s": [t["t"] for t in s["states"]], "guard_events": s["guard_event_count"],
        "variant": variant, "realtime": s.get("realtime"),
        "live_cpu_pct": s.get("cpu_pct"), "loop_thread_cpu_pct": s.get("loop_cpu_pct"),
        "cpu_pct_of_one_cpu": {"live_process_incl_start": round(100 * cpu_live / wall, 1),
                               "jsbsim_sender": round(100 * cpu_sender / wall, 1),
                               "emulator_incl_start": round(100 * cpu_emu / wall, 1)},
        "machine": machine, "wall_s": round(wall, 2),
        "loadavg_at_start": load0, "loadavg_at_end": loadavg(),
        "targets": {"miss_pct<=0.1": 100.0 * s["deadline_misses"] / max(ticks + s["deadline_misses"], 1) <= 0.1,
                    "compute_p99<=0.5ms": (s["compute_ms"]["p99"] or 9e9) <= 0.5,
                    "latency_p99<=period+1ms": (s["latency_ms"]["p99"] or 9e9) <= period_ms + (2.0 if rate >= 1000
                                                                                                   else 1.0),
                    "jitter_p99<=1ms": (s["period_jitter_ms"]["p99"] or 9e9) <= 1.0},
    }
    print(json.dumps(res), flush=True)
    return res


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--duration", type=float, default=60.0, help="seconds of flight per rate (default 60)")
    p.add_argument("--rates", default="100,500,1000")
    p.add_argument("--variants", default="default", help=f"comma-separated, of {', '.join(VARIANTS)}")
    p.add_argument("--tag", default=None, help="writes bench/results/live_TAG.json (default: the duration, 60s)")
    p.add_argument("--out", default=None, help="or this path")
    a = p.parse_args()
    variants = a.variants.split(",")
    bad = [v for v in variants if v not in VARIANTS]
    if bad:
        p.error(f"--variants: unknown {', '.join(bad)}; use {', '.join(VARIANTS)}")
    out = Path(a.out) if a.out else ROOT / "bench" / "results" / f"live_{a.tag or f'{a.duration:g}s'}.json"
    load = loadavg()
    with tempfile.TemporaryDirectory() as d:
        runs = [one(int(r), a.duration, Path(d), v) for r in a.rates.split(",") for v in variants]
    doc = {"bench": "live", "duration_s": a.duration, "runs": runs, **run_info(ROOT, load)}
    out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
