"""The ``live`` and ``base-emulator`` commands (product.md section 8).  ``register(sub)`` adds them."""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
from typing import Any


def register(sub: Any) -> None:
    lv = sub.add_parser("live", help="drive a motion base live from a running simulator's telemetry")
    lv.add_argument("--input", required=True, metavar="URL",
                    help="fgnetfdm://HOST:PORT | xplane://HOST:PORT (where live listens) | "
                         "xplane-rref://XPHOST:49000 (X-Plane's receive port: live subscribes) | replay://FILE.csv")
    lv.add_argument("--output", required=True, metavar="URL",
                    help="mbe://HOST:PORT | 6dof2000e://HOST:PORT (the base) | template://udp/HOST:PORT | "
                         "template://serial/DEVICE@BAUD (with --template)")
    lv.add_argument("--params", required=True, help="parameter set JSON (product section 4)")
    lv.add_argument("--simulator", required=True, help="shipped simulator name or a simulator JSON: its limits "
                                                       "are the envelope the guard checks")
    lv.add_argument("--rate", type=float, required=True, metavar="HZ",
                    help="output (and drive) rate, Hz: 10..2000 for an MB-E; 60 for a 6DOF2000E")
    lv.add_argument("--duration", type=float, default=None, metavar="S",
                    help="park after S seconds (default: run until the input stops, Ctrl-C or SIGTERM)")
    lv.add_argument("--loss-timeout-ms", type=float, default=200.0, metavar="MS",
                    help="no accepted input packet for MS ms: return to neutral and park (default 200)")
    lv.add_argument("--record", default=None, metavar="OUT.csv",
                    help="write the drive's input, one row per command sent while engaged (canonical CSV, SI), "
                         "and OUT.sim.json, the simulator at --rate: `motiontune drive OUT.csv --params SET.json "
                         "--simulator OUT.sim.json` reproduces the poses sent")
    lv.add_argument("--axis-map", default=None, metavar="MAP",
                    help="our axes -> the base's channels, e.g. 'roll,pitch,yaw,x,y,z' (MB-E identity, default "
                         "for mbe and 6dof2000e) or 'roll,-pitch,-yaw,x,-y,-z'; template outputs: the "
                         "placeholders name our axes (default x,y,z,roll,pitch,yaw)")
    lv.add_argument("--template", default=None, help="template string for template:// outputs (docs/live.md)")
    lv.add_argument("--ramp-speed", default="20,1", metavar="MM_S,DEG_S",
                    help="engage/park ramp speeds: translation mm/s, rotation deg/s (default 20,1)")
    lv.add_argument("--spin-us", type=float, default=None, metavar="US",
                    help="sleep until US microseconds before each deadline, then spin on the clock "
                         "(default min(300, a quarter period); 0: sleep only)")
    lv.add_argument("--no-realtime", action="store_true",
                    help="do not ask for SCHED_FIFO for the loop's thread (default: ask, fall back quietly; "
                         "the summary's realtime.policy says which was used)")
    lv.add_argument("--cpu", type=int, default=None, metavar="N", help="pin the loop's thread to CPU N")
    lv.set_defaults(func=cmd_live)

    be = sub.add_parser("base-emulator", help="a Moog MB-E emulator (state machine, message 200 replies)")
    be.add_argument("--port", type=int, required=True, help="UDP port to listen on")
    be.add_argument("--host", default="127.0.0.1", help="interface (default 127.0.0.1)")
    be.add_argument("--kind", choices=("mbe", "6dof2000e"), default="mbe", help="protocol (default mbe)")
    be.add_argument("--simulator", default="vms", help="envelope: a shipped simulator or a JSON (default vms)")
    be.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S seconds")
    be.add_argument("--log", default=None, metavar="FILE.csv", help="one CSV row per command received")
    be.add_argument("--silence-packets", type=int, default=50,
                    help="fault when engaged and this many declared periods pass with no command (default 50)")
    be.add_argument("--park-s", type=float, default=0.5, help="seconds from parking to ready (default 0.5)")
    be.set_defaults(func=cmd_emulator)


def _usage(msg: str) -> Exception:
    from ..cli._common import UsageError

    return UsageError(msg)


def cmd_emulator(args: argparse.Namespace) -> int:
    from ..cli._common import load_simulator as _load_simulator
    from .emulator import run_emulator

    if not 0 <= args.port < 65536:
        raise _usage(f"--port {args.port}: must be 0..65535")
    sim = _load_simulator(args.simulator)
    try:
        return run_emulator(args.host, args.port, args.kind, sim, args.duration, args.log, args.silence_packets,
                            args.park_s)
    except OSError as e:
        raise _usage(f"--port {args.port}: cannot listen: {e.strerror}") from None


def cmd_live(args: argparse.Namespace) -> int:
    import numpy as np

    from motioncore.live import AxisMap
    from motioncore.live.axismap import MBE_IDENTITY

    from ..cli._common import load_params as _load_params
    from ..cli._common import load_simulator as _load_simulator
    from .io import MoogOutput, ReplayInput, RrefInput, TemplateOutput, UdpInput, parse_url
    from .session import LiveSession, SessionConfig

    try:
        ie = parse_url(args.input, ("fgnetfdm", "xplane", "xplane-rref", "replay"), "--input")
        oe = parse_url(args.output, ("mbe", "6dof2000e", "template"), "--output")
    except ValueError as e:
        raise _usage(str(e)) from None
    if not (math.isfinite(args.rate) and 10.0 <= args.rate <= 2000.0):
        raise _usage(f"--rate {args.rate:g}: must be 10..2000 Hz")
    if oe.scheme == "6dof2000e" and abs(args.rate - 60.0) > 1e-9:
        raise _usage("--rate: a 6DOF2000E runs at 60 Hz; give --rate 60")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise _usage("--duration: must be a positive number of seconds")
    if not (math.isfinite(args.loss_timeout_ms) and 10.0 <= args.loss_timeout_ms <= 10_000.0):
        raise _usage("--loss-timeout-ms: must be 10..10000")
    try:
        mm, deg = (float(v) for v in args.ramp_speed.split(","))
        if not (0 < mm <= 200 and 0 < deg <= 20):
            raise ValueError
    except ValueError:
        raise _usage("--ramp-speed: write MM_S,DEG_S with 0 < mm/s <= 200 and 0 < deg/s <= 20, e.g. 20,1") from None
    period_us = 1e6 / args.rate
    if args.spin_us is not None and not (math.isfinite(args.spin_us) and 0.0 <= args.spin_us < period_us):
        raise _usage(f"--spin-us {args.spin_us:g}: must be 0 <= US < the period ({period_us:g} us at {args.rate:g} Hz)")
    if args.cpu is not None and args.cpu < 0:
        raise _usage(f"--cpu {args.cpu}: must be a CPU number >= 0")
    if oe.scheme == "template" and not args.template:
        raise _usage("--template: a template:// output needs a template string, e.g. '<x:f4>,<y:f4>\\n'")
    params = _load_params(args.params, "params")
    sim = _load_simulator(args.simulator)
    default_map = MBE_IDENTITY if oe.scheme != "template" else "x,y,z,roll,pitch,yaw"
    try:
        amap = AxisMap(args.axis_map or default_map)
    except ValueError as e:
        raise _usage(f"--axis-map: {e}") from None
    speeds = np.array([mm / 1000.0] * 3 + [math.radians(deg)] * 3)
    log = _stderr_log
    try:
        if ie.scheme == "replay":
            inp: Any = ReplayInput(ie.path)
        elif ie.scheme == "xplane-rref":
            inp = RrefInput(ie.host, ie.port)
        else:
            inp = UdpInput(ie.scheme, ie.host, ie.port)
    except OSError as e:
        raise _usage(f"--input {args.input}: cannot listen: {e.strerror}") from None
    except ValueError as e:
        raise _usage(f"--input {args.input}: {str(e).splitlines()[0]}") from None
    try:
        if oe.scheme == "template":
            limits = np.array([a.position for a in sim.limits])
            out: Any = TemplateOutput(oe, args.template, limits, amap)
        else:
            out = MoogOutput(oe.scheme, oe.host, oe.port, args.rate, amap)
    except (ValueError, OSError) as e:
        raise _usage(f"--output {args.output}: {e}") from None
    cfg = SessionConfig(rate_hz=args.rate, loss_timeout_s=args.loss_timeout_ms / 1000.0, duration_s=args.duration,
                        record=args.record, speeds=speeds,
                        spin_s=None if args.spin_us is None else args.spin_us * 1e-6,
                        realtime=not args.no_realtime, cpu=args.cpu,
                        max_ticks=int(min(4_000_000, (args.duration or 3600.0) * args.rate + 100_000)))
    try:
        session = LiveSession(params, sim, inp, out, cfg, log=log)
    except ValueError as e:
        raise _usage(f"live: {e}") from None
    log(f"live: {ie.scheme} in on {args.input}, {oe.scheme} out to {args.output} at {args.rate:g} Hz; "
        "waiting for the base and the first packet")

    def _park(signum: int, _frame: Any) -> None:
        log(f"live: {signal.Signals(signum).name}: parking")
        session.park()

    old = {s: signal.signal(s, _park) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        session.start()
        # block without waking: a main thread that woke every 0.2 s would take the GIL, and, preempted
        # while holding it on a busy machine, stall the loop for milliseconds (SIGINT/SIGTERM still run
        # their handler here: a lock wait is interrupted by a signal on POSIX)
        session.join()
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        inp.close()
        out.close()
    summary = session.summary()
    try:
        summary["recorded"] = session.write_record()
    except OSError as e:
        summary["recorded"] = {"path": args.record, "written": False, "why": e.strerror}
    sys.stdout.write(json.dumps(summary) + "\n")
    sys.stdout.flush()
    return 1 if session.safety.state == "fault" or session.error else 0


def _stderr_log(msg: str) -> None:
    sys.stderr.write(msg + "\n")
    sys.stderr.flush()
