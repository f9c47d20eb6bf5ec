"""The live session a server may run: its input and output are named when the server starts, never by a page.

``motiontune serve --live-input URL --live-output URL [--live-rate HZ] [--live-simulator NAME]`` or
``--live-config FILE.json`` (the same keys: ``input``, ``output``, ``rate_hz``, ``simulator``,
``loss_timeout_ms``, ``axis_map``, ``template``, ``ramp_speed``).  :func:`add_serve_arguments` adds the
options to the serve parser; :func:`config_from_args` checks them (ValueError naming the option) and
returns a :class:`LiveConfig`, or None when live is not configured.  The page can start, park, switch
and record the session (``/api/live/...``) but has no field for an address: a page never aims UDP at an
address the operator did not name.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from typing import Any

from .io import parse_url

__all__ = ["LiveConfig", "add_serve_arguments", "config_from_args"]

INPUT_SCHEMES = ("fgnetfdm", "xplane", "replay")
OUTPUT_SCHEMES = ("mbe", "6dof2000e", "template")


@dataclass(frozen=True)
class LiveConfig:
    input: str
    output: str
    rate_hz: float = 100.0
    simulator: str = "vms"
    loss_timeout_ms: float = 200.0
    axis_map: str | None = None
    template: str | None = None
    ramp_speed: str = "20,1"

    def check(self) -> LiveConfig:
        """Self if every field is usable; else ValueError naming the option."""
        parse_url(self.input, INPUT_SCHEMES, "--live-input")
        oe = parse_url(self.output, OUTPUT_SCHEMES, "--live-output")
        if not (isinstance(self.rate_hz, int | float) and math.isfinite(self.rate_hz) and 10 <= self.rate_hz <= 2000):
            raise ValueError(f"--live-rate {self.rate_hz}: must be 10..2000 Hz")
        if oe.scheme == "6dof2000e" and abs(self.rate_hz - 60.0) > 1e-9:
            raise ValueError("--live-rate: a 6DOF2000E runs at 60 Hz; give --live-rate 60")
        if oe.scheme == "template" and not self.template:
            raise ValueError("--live-config: a template:// output needs a 'template' string")
        if not (math.isfinite(self.loss_timeout_ms) and 10.0 <= self.loss_timeout_ms <= 10_000.0):
            raise ValueError("loss_timeout_ms: must be 10..10000")
        try:
            mm, deg = (float(v) for v in self.ramp_speed.split(","))
            if not (0 < mm <= 200 and 0 < deg <= 20):
                raise ValueError
        except ValueError:
            raise ValueError("ramp_speed: write MM_S,DEG_S with 0 < mm/s <= 200 and 0 < deg/s <= 20") from None
        return self

    def public(self) -> dict[str, Any]:
        return asdict(self)


def add_serve_arguments(p: Any) -> None:
    g = p.add_argument_group("live session (the dashboard's Live tab; docs/live.md)")
    g.add_argument("--live-input", default=None, metavar="URL",
                   help="where the simulator's telemetry arrives: fgnetfdm://HOST:PORT | xplane://HOST:PORT | "
                        "replay://FILE.csv (the page cannot change it)")
    g.add_argument("--live-output", default=None, metavar="URL",
                   help="the base: mbe://HOST:PORT | 6dof2000e://HOST:PORT | template://udp/HOST:PORT "
                        "(the page cannot change it)")
    g.add_argument("--live-rate", type=float, default=None, metavar="HZ", help="output and drive rate (default 100)")
    g.add_argument("--live-simulator", default=None, metavar="NAME",
                   help="the simulator whose limits the envelope guard checks (default vms)")
    g.add_argument("--live-config", default=None, metavar="FILE.json",
                   help="the live settings as JSON: input, output, rate_hz, simulator, loss_timeout_ms, axis_map, "
                        "template, ramp_speed (the options above override it)")


def config_from_args(args: Any) -> LiveConfig | None:
    """The live settings of ``serve``'s arguments (None: no live session); ValueError names the option."""
    data: dict[str, Any] = {}
    path = getattr(args, "live_config", None)
    if path:
        try:
            with open(path, encoding="utf-8") as f:
                data = json.load(f)
        except (OSError, ValueError) as e:
            raise ValueError(f"--live-config {path}: cannot read it ({e})") from None
        if not isinstance(data, dict):
            raise ValueError(f"--live-config {path}: must be a JSON object")
        unknown = set(data) - set(LiveConfig.__dataclass_fields__)
        if unknown:
            raise ValueError(f"--live-config {path}: unknown keys {sorted(unknown)}")
    for opt, key in (("live_input", "input"), ("live_output", "output"), ("live_rate", "rate_hz"),
                     ("live_simulator", "simulator")):
        v = getattr(args, opt, None)
        if v is not None:
            data[key] = v
    if not data:
        return None
    if "input" not in data or "output" not in data:
        raise ValueError("--live-input and --live-output: a live session needs both")
    try:
        cfg = LiveConfig(**data)
    except TypeError as e:
        raise ValueError(f"--live-config: {e}") from None
    return cfg.check()
