"""OMCT criteria: bands per test and frequency, read from JSON files (docs/omct.md)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ._tests import FREQUENCIES_RAD_S, _test_number

FloatArray = npt.NDArray[np.float64]


# ----------------------------------------------------------------------------- criteria (data)
@dataclass(frozen=True)
class CriterionPoint:
    """A band at one OMCT frequency: gain within [gain_lower, gain_upper], phase (deg) within
    [phase_lower, phase_upper] (modulo 360); a missing band (None) does not constrain."""

    frequency_rad_s: float
    gain: tuple[float, float] | None
    phase_deg: tuple[float, float] | None


@dataclass(frozen=True)
class Criteria:
    """Criterion bands per test, loaded from the JSON format of docs/omct.md."""

    name: str
    notes: str
    tests: Mapping[int, tuple[CriterionPoint, ...]]
    illustrative: bool = False

    def point(self, test: int, k: int) -> CriterionPoint | None:
        for p in self.tests.get(test, ()):
            if abs(p.frequency_rad_s / FREQUENCIES_RAD_S[k] - 1.0) < 0.01:
                return p
        return None

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "notes": self.notes, "illustrative": self.illustrative,
                "tests": {str(n): [{"frequency_rad_s": p.frequency_rad_s,
                                    "gain": _band_dict(p.gain), "phase_deg": _band_dict(p.phase_deg)} for p in pts]
                          for n, pts in sorted(self.tests.items())}}

    @classmethod
    def from_dict(cls, d: Any, default_name: str = "criteria") -> Criteria:
        if not isinstance(d, Mapping):
            raise ValueError("criteria must be a JSON object")
        allowed = {"name", "notes", "illustrative", "tests", "schema_version"}
        extra = sorted(set(d) - allowed)
        if extra:
            raise ValueError(f"criteria: unknown field(s) {extra}; allowed: {sorted(allowed)}")
        if d.get("schema_version", 1) != 1:
            raise ValueError(f"criteria.schema_version must be 1, got {d.get('schema_version')!r}")
        name = d.get("name", default_name)
        notes = d.get("notes", "")
        if not isinstance(name, str) or not isinstance(notes, str):
            raise ValueError("criteria.name and criteria.notes must be strings")
        illus = d.get("illustrative", False)
        if not isinstance(illus, bool):
            raise ValueError(f"criteria.illustrative must be true or false, got {illus!r}")
        tests = d.get("tests")
        if not isinstance(tests, Mapping) or not tests:
            raise ValueError("criteria.tests must be a non-empty object {\"<test number 1..10>\": [bands...]}")
        out: dict[int, tuple[CriterionPoint, ...]] = {}
        for key, pts in tests.items():
            where = f"criteria.tests.{key}"
            num = _test_number(key, where)
            if not isinstance(pts, list) or not pts:
                raise ValueError(f"{where} must be a non-empty list of bands")
            seen: set[int] = set()
            parsed = []
            for i, p in enumerate(pts):
                pw = f"{where}[{i}]"
                cp = _parse_point(p, pw)
                k = min(range(len(FREQUENCIES_RAD_S)), key=lambda j: abs(FREQUENCIES_RAD_S[j] - cp.frequency_rad_s))
                if abs(cp.frequency_rad_s / FREQUENCIES_RAD_S[k] - 1.0) >= 0.01:
                    raise ValueError(f"{pw}.frequency_rad_s = {cp.frequency_rad_s:g} is not an OMCT frequency "
                                     f"(0.1 * 10^(0.2 k) rad/s, k = 0..11, within 1 %)")
                if k in seen:
                    raise ValueError(f"{pw}.frequency_rad_s = {cp.frequency_rad_s:g} appears twice in test {num}")
                seen.add(k)
                parsed.append(cp)
            out[num] = tuple(sorted(parsed, key=lambda c: c.frequency_rad_s))
        return cls(name, notes, out, illus)


def _band_dict(b: tuple[float, float] | None) -> dict[str, float] | None:
    return None if b is None else {"lower": b[0], "upper": b[1]}


def _band(v: Any, where: str) -> tuple[float, float] | None:
    if v is None:
        return None
    if not isinstance(v, Mapping):
        raise ValueError(f"{where} must be {{\"lower\": x, \"upper\": y}} or null")
    extra = sorted(set(v) - {"lower", "upper"})
    if extra:
        raise ValueError(f"{where}: unknown field(s) {extra}; allowed: ['lower', 'upper']")
    vals = []
    for key in ("lower", "upper"):
        if key not in v:
            raise ValueError(f"{where}: missing field {key!r}")
        x = v[key]
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(float(x)):
            raise ValueError(f"{where}.{key} must be a finite number, got {x!r}")
        vals.append(float(x))
    if vals[0] > vals[1]:
        raise ValueError(f"{where}: lower {vals[0]:g} > upper {vals[1]:g}")
    return vals[0], vals[1]


def _parse_point(p: Any, where: str) -> CriterionPoint:
    if not isinstance(p, Mapping):
        raise ValueError(f"{where} must be an object with frequency_rad_s, gain and/or phase_deg")
    extra = sorted(set(p) - {"frequency_rad_s", "gain", "phase_deg"})
    if extra:
        raise ValueError(f"{where}: unknown field(s) {extra}; allowed: ['frequency_rad_s', 'gain', 'phase_deg']")
    f = p.get("frequency_rad_s")
    if isinstance(f, bool) or not isinstance(f, int | float) or not (math.isfinite(float(f)) and f > 0):
        raise ValueError(f"{where}.frequency_rad_s must be a positive number, got {f!r}")
    gain = _band(p.get("gain"), f"{where}.gain")
    if gain is not None and gain[0] < 0:
        raise ValueError(f"{where}.gain.lower = {gain[0]:g} is negative (a gain is a magnitude)")
    phase = _band(p.get("phase_deg"), f"{where}.phase_deg")
    if gain is None and phase is None:
        raise ValueError(f"{where}: give a gain band, a phase_deg band or both")
    return CriterionPoint(float(f), gain, phase)


def _criteria_dir() -> Any:
    return resources.files("motioncore").joinpath("data", "omct_criteria")


def shipped_criteria() -> list[str]:
    """Names of the shipped criterion files (only illustrations: no official boundaries ship)."""
    return sorted(p.name[:-5] for p in _criteria_dir().iterdir() if p.name.endswith(".json"))


def load_criteria(src: str | os.PathLike[str] | Mapping[str, Any]) -> Criteria:
    """Criteria from a shipped name (``"example-illustrative"``), a JSON file path or a dict."""
    if isinstance(src, Mapping):
        return Criteria.from_dict(src)
    s = str(src)
    if s in shipped_criteria():
        text = _criteria_dir().joinpath(s + ".json").read_text(encoding="utf-8")
        name = s
    else:
        p = Path(s)
        if not p.is_file():
            raise ValueError(f"criteria {s!r}: no such file and not a shipped name ({', '.join(shipped_criteria())})")
        text = p.read_text(encoding="utf-8")
        name = p.stem
    try:
        d = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"criteria {s!r}: invalid JSON ({e.msg} at line {e.lineno} column {e.colno})") from None
    return Criteria.from_dict(d, default_name=name)


def _in_band(pt: CriterionPoint | None, gain: float, phase: float) -> bool | None:
    if pt is None:
        return None
    ok = True
    if pt.gain is not None:
        ok = ok and pt.gain[0] <= gain <= pt.gain[1]
    if pt.phase_deg is not None:
        lo, hi = pt.phase_deg
        # the smallest phase + 360 n that is >= lo
        p = phase + 360.0 * math.ceil((lo - phase) / 360.0)
        ok = ok and p <= hi
    return bool(ok)
