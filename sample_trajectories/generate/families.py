"""Write the committed trajectory families: one task flown by different "pilots" (issue 12).

Run from the repository root::

    python sample_trajectories/generate/families.py     # writes sample_trajectories/families/*/

``shuttle_approach``: the Shuttle approach and landing of ``shuttle.py`` (domain.md section 6), the
same task (10,000 ft on the -20 deg outer glide slope, preflare, 1.5 deg inner glide, main gear at
75 s, nose gear at 90 s, end at 95 s) flown with different inputs: the preflare altitude, the
length and sharpness of the pull-up, the final-flare timing and the touchdown sink rate (the gear
transients scale with it), the derotation rate, and the turbulence (seed and a factor on the
light-turbulence levels).  Every value stays inside what domain.md section 6 gives as plausible
(preflare "about 2,000 ft", touchdown sink 2-3 ft/s with a firm one at 4.5 ft/s, derotation about
1 deg/s, light to moderate turbulence).  Member ``m01_nominal`` is the committed sample
``shuttle_approach_landing.csv`` itself (the generator checks that it is byte-identical).

The manifest ``family.json``: name, description, members [{file, name, held_out, seed, varies,
pilot, solved}] (``varies``: one readable line; ``pilot``: every input of ``shuttle.Pilot``;
``solved``: what the profile solver made of them — preflare time, flight-path angle at the end of the
pull-up, pitch attitude at touchdown).  The server
seeds each family as a group on first start.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import shuttle  # noqa: E402

from motioncore.trajectory import trajectory_to_csv  # noqa: E402

N = shuttle.NOMINAL
# (name, held out, what varies, pilot)
SHUTTLE_MEMBERS: list[tuple[str, bool, str, shuttle.Pilot]] = [
    ("m01_nominal", False, "the committed sample (autoland-like nominal)", N),
    ("m02_early_gentle_preflare", False, "preflare at 2,200 ft, a gentle 15 s pull-up (quick share 0.45)",
     replace(N, preflare_alt_ft=2200.0, pull_s=15.0, pull_quick=0.45, seed=101)),
    ("m03_late_sharp_preflare", False, "preflare at 1,700 ft, a sharp 11 s pull-up (quick share 0.75)",
     replace(N, preflare_alt_ft=1700.0, pull_s=11.0, pull_quick=0.75, pull_tighten_s=5.0, seed=102)),
    ("m04_firm_touchdown", False, "late final flare (70.5 s), firm touchdown at 4.5 ft/s",
     replace(N, flare_start_s=70.5, td_sink_ft_s=4.5, seed=103)),
    ("m05_soft_touchdown", False, "early final flare (68 s), soft touchdown at 1.5 ft/s, slow derotation",
     replace(N, flare_start_s=68.0, td_sink_ft_s=1.5, derotation_deg_s=0.8, seed=104)),
    ("m06_moderate_turbulence", False, "turbulence x1.8 (light to moderate), another seed",
     replace(N, turbulence=1.8, seed=105)),
    ("m07_calm_quick_derotation", False, "turbulence x0.5, derotation at 1.4 deg/s",
     replace(N, turbulence=0.5, derotation_deg_s=1.4, seed=106)),
    ("m08_late_sharp_firm_gusty", False, "preflare at 1,800 ft, 11.5 s pull-up, 3.5 ft/s touchdown, turbulence x1.3",
     replace(N, preflare_alt_ft=1800.0, pull_s=11.5, pull_quick=0.7, td_sink_ft_s=3.5, turbulence=1.3, seed=107)),
    ("h01_held_out_firm_gusty", True, "preflare at 2,050 ft, 12.5 s pull-up, 3.8 ft/s touchdown, turbulence x1.5",
     replace(N, preflare_alt_ft=2050.0, pull_s=12.5, pull_quick=0.65, td_sink_ft_s=3.8, turbulence=1.5, seed=201)),
    ("h02_held_out_late_gentle", True, "preflare at 1,850 ft, 14.5 s pull-up, 2 ft/s touchdown, turbulence x0.8",
     replace(N, preflare_alt_ft=1850.0, pull_s=14.5, pull_quick=0.5, td_sink_ft_s=2.0, derotation_deg_s=0.8,
             turbulence=0.8, seed=202)),
]

SHUTTLE_DESCRIPTION = ("The Space Shuttle approach and landing (generate/shuttle.py) flown by ten different pilots: "
                       "preflare altitude and pull-up, final flare and touchdown sink rate, derotation rate, "
                       "turbulence seed and intensity. Eight members to tune on, two held out to check on.")


def write_shuttle_family(out_dir: Path) -> dict[str, object]:
    out_dir.mkdir(parents=True, exist_ok=True)
    members = []
    for name, held_out, varies, pilot in SHUTTLE_MEMBERS:
        traj, info = shuttle.synthesise(pilot=pilot, name=name)
        text = trajectory_to_csv(traj)
        if pilot == N:
            nominal = (ROOT / "sample_trajectories" / "shuttle_approach_landing.csv").read_text(encoding="utf-8")
            if text != nominal:
                raise SystemExit("the nominal member differs from shuttle_approach_landing.csv: regenerate that first")
        (out_dir / f"{name}.csv").write_text(text, encoding="utf-8")
        members.append({"file": f"{name}.csv", "name": name, "held_out": held_out, "seed": pilot.seed,
                        "varies": varies, "pilot": asdict(pilot),
                        "solved": {"t_preflare_s": round(info["t_preflare_s"], 3),
                                   "gamma_end_pullup_deg": round(info["gamma_end_pullup_deg"], 3),
                                   "theta_td_deg": round(info["theta_td_deg"], 3)}})
        print(f"  {name}: preflare {info['t_preflare_s']:.2f} s, end of pull-up {info['gamma_end_pullup_deg']:.2f} deg,"
              f" theta at touchdown {info['theta_td_deg']:.2f} deg")
    manifest: dict[str, object] = {"name": "shuttle_approach", "description": SHUTTLE_DESCRIPTION,
                                   "generator": "sample_trajectories/generate/families.py", "members": members}
    (out_dir / "family.json").write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    return manifest


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "sample_trajectories" / "families"))
    args = ap.parse_args()
    d = Path(args.out) / "shuttle_approach"
    m = write_shuttle_family(d)
    print(f"wrote {d}: {len(m['members'])} members")  # type: ignore[arg-type]


if __name__ == "__main__":
    main()
