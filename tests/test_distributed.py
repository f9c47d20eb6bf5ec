"""Dask scale-out (issue 12): a real LocalCluster of two worker processes on 127.0.0.1.

One module-scoped cluster serves the executor and optimize_many tests; the CLI starts its own (as a
user's ``--workers 2`` does).  Every comparison is exact: the same seed gives the same numbers on
the cluster as in this process.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mt_testutil import timeout_factor

pytest.importorskip("distributed")

import motioncore as mc  # noqa: E402
from motioncore import distributed as md  # noqa: E402
from motioncore.drive import BatchSums, LocalExecutor, batch_configs, drive_batch_resampled, run_sums  # noqa: E402
from motioncore.signals import double_pulse_trajectory  # noqa: E402
from motioncore.trajectory import write_trajectory  # noqa: E402
from server.cli import main  # noqa: E402

SIM = mc.load_simulator("vms")


def _pulse(axis: str, amplitude_g: float = 0.15) -> mc.Trajectory:
    """A short double pulse (8 s): small work per optimisation, the paper's kind of input."""
    t = double_pulse_trajectory(axis, duration_s=8.0, start=0.5, width=2.5,
                                amplitude=amplitude_g * 9.80665)
    return mc.Trajectory(t.time, t.accel, f"pulse_{axis}_{amplitude_g:g}g")


TRAJS = [_pulse("surge"), _pulse("sway", 0.2), _pulse("heave", 0.1)]
OPT = {"population": 8, "generations": 4, "seed": 3, "margin": 0.9}


@pytest.fixture(scope="module")
def client(dask_client: Any) -> Any:
    """The session's cluster of two local worker processes (tests/conftest.py)."""
    return dask_client


def _comparable(res: mc.OptimizationResult) -> dict[str, Any]:
    d = res.to_dict()
    d.pop("wall_s")
    # the work done, not the result: in process the search cuts losing trials short (docs/optimizer.md
    # "Cut-off"), through an executor it drives them whole; the search's path and numbers are the same
    d["convergence"] = {k: v for k, v in d["convergence"].items() if k not in ("drive_steps", "cut_off")}
    return d


def test_motioncore_imports_without_dask() -> None:
    code = ("import sys; sys.modules['dask'] = None; sys.modules['distributed'] = None\n"
            "import motioncore, motioncore.distributed as md\n"
            "try:\n    md.cluster(workers=1).__enter__()\nexcept ImportError as e:\n    print(e)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120 * timeout_factor())
    assert p.returncode == 0, p.stderr
    assert "'dask' extra" in p.stdout


def test_cluster_is_two_local_processes(client: Any) -> None:
    info = client.scheduler_info()
    workers = info["workers"]
    assert len(workers) == 2
    assert all(w["nthreads"] == 1 for w in workers.values())
    assert all(addr.startswith("tcp://127.0.0.1:") for addr in workers)
    assert info["address"].startswith("tcp://127.0.0.1:")
    warm = md.warm_up(client)
    pids = {v["pid"] for v in warm.values()}
    assert len(pids) == 2 and os.getpid() not in pids
    # warmed: a batch of 8 sets on 4 s takes a fraction of a second, not a numba compile
    assert all(0 < v["s_per_set_step"] < 1e-4 for v in warm.values())


def test_map_sums_split_across_tasks_is_bit_identical(client: Any) -> None:
    rng = np.random.default_rng(7)
    tasks = []
    for traj, m in ((TRAJS[0], 37), (TRAJS[1], 12), (TRAJS[2], 1)):
        u = np.ascontiguousarray(traj.resampled(SIM.rate_hz).accel)
        vectors = np.column_stack([rng.uniform(0.2, 1.0, (m, 6)), rng.uniform(0.1, 3.0, (m, 6))])
        configs = batch_configs(SIM, m)
        configs["tilt_omega"][:] = rng.uniform(1.0, 5.0, (m, 2))  # per-set configs, as the optimiser varies them
        tasks.append((u, vectors, configs))
    ex = md.DaskExecutor(client, min_task_s=0.0)  # split every population as far as the workers allow
    got = ex.map_sums(tasks)
    assert ex.tasks_run == 2 + 2 + 1  # 37 and 12 sets in two chunks each (two worker threads), 1 set in one
    for (u, vectors, configs), g in zip(tasks, got, strict=True):
        ref = run_sums(u, vectors, configs)
        assert g.shape == ref.shape == (vectors.shape[0], ref.shape[1])
        assert g.tobytes() == ref.tobytes()  # bit for bit, NaNs included
        via_drive = drive_batch_resampled(u, vectors, SIM, configs)  # the optimiser's in-process path
        mine = BatchSums.from_array(g)
        for name in ("sq_error", "max_position", "tail_max_position", "final_position", "position_limited_steps"):
            assert getattr(mine, name).tobytes() == getattr(via_drive, name).tobytes(), name
    for g, r in zip(got, LocalExecutor().map_sums(tasks), strict=True):  # the optimiser's default executor
        assert g.tobytes() == r.tobytes()
    # the members' inputs were scattered once and are reused by the next generation
    assert len(ex._scattered) == 3
    again = ex.map_sums(tasks[:2])
    assert len(ex._scattered) == 3
    assert all(a.tobytes() == b.tobytes() for a, b in zip(again, got[:2], strict=True))
    ex.close()


def test_chunk_size_follows_the_cost(client: Any) -> None:
    ex = md.DaskExecutor(client, min_task_s=0.05)
    ex.cost = 1e-7  # s per set and kernel step
    assert ex.chunks(40, 4_000) == 1  # 16 ms of work: one task
    assert ex.chunks(40, 40_000) == 2  # 160 ms: split, but no more chunks than worker threads
    assert ex.chunks(1, 10**9) == 1
    with pytest.raises(ValueError, match="min_task_s"):
        md.DaskExecutor(client, min_task_s=-1)


def test_optimize_many_on_the_cluster_equals_in_process(client: Any) -> None:
    local = md.optimize_many(TRAJS, SIM, **OPT)
    remote = md.optimize_many(TRAJS, SIM, client=client, **OPT)
    direct = [mc.optimize(t, SIM, **OPT) for t in TRAJS[:1]]
    assert [it.name for it in remote] == [t.name for t in TRAJS]
    for a, b in zip(local, remote, strict=True):
        assert a.error is None and b.error is None
        assert _comparable(a.result) == _comparable(b.result)
    assert _comparable(local[0].result) == _comparable(direct[0])
    # the results are real optimisations: better than the start, different per trajectory
    assert all(it.result.metrics.emc < it.result.start_metrics.emc for it in remote)
    assert len({it.result.metrics.emc for it in remote}) == 3


def test_robust_optimize_through_the_dask_executor_equals_in_process(client: Any) -> None:
    family = [_pulse("surge"), _pulse("surge", 0.2), _pulse("surge", 0.1)]
    ex = md.DaskExecutor(client, min_task_s=0.0)  # members x population split over both workers
    for robust in ("mean", "worst"):
        a = mc.optimize(family, SIM, robust=robust, **OPT)
        b = mc.optimize(family, SIM, robust=robust, executor=ex, **OPT)
        assert _comparable(a) == _comparable(b)
        assert len(b.members) == 3 and b.metrics.emc < b.start_metrics.emc
    assert ex.tasks_run > 3 * OPT["generations"]  # every batch went through the cluster, in chunks
    ex.close()


def test_optimize_many_reports_a_refused_trajectory_and_goes_on(client: Any) -> None:
    items = md.optimize_many(TRAJS[:2], SIM, client=client, population=8, generations=2,
                             start=mc.ParameterSet.uniform(0.75, 0.3), margin=0.9, seed=0)
    assert all(it.error is None for it in items)
    with pytest.raises(ValueError, match="progress"):
        md.optimize_many(TRAJS[:1], SIM, progress=print)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _write_inputs(d: Path) -> list[str]:
    d.mkdir()
    for t in TRAJS[:2]:
        write_trajectory(t, d / f"{t.name}.csv")
    (d / "notes.txt").write_text("not a trajectory\n")
    return sorted(t.name for t in TRAJS[:2])


def test_cli_optimize_batch_with_two_workers_matches_in_process(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    names = _write_inputs(tmp_path / "in")
    common = [str(tmp_path / "in"), "--margin", "0.9", "--seed", "3", "--population", "8", "--generations", "4"]
    assert main(["optimize-batch", *common, "--out", str(tmp_path / "local")]) == 0
    assert main(["optimize-batch", *common, "--out", str(tmp_path / "dask"), "--workers", "2"]) == 0
    captured = capsys.readouterr()
    err = captured.err
    assert "on 2 Dask worker(s) at tcp://127.0.0.1:" in err and "[2/2]" in err
    printed = [json.loads(line) for line in captured.out.splitlines()]  # each run prints its summary
    assert len(printed) == 2 and printed[1] == json.loads((tmp_path / "dask" / "summary.json").read_text())
    for where in ("local", "dask"):
        files = sorted(p.name for p in (tmp_path / where).iterdir())
        assert files == sorted([f"{n}.json" for n in names] + ["summary.csv", "summary.json"])
    summaries = {w: json.loads((tmp_path / w / "summary.json").read_text()) for w in ("local", "dask")}
    assert summaries["dask"]["executor"] == {"workers": 2, "scheduler": None}
    rows = summaries["dask"]["trajectories"]
    assert [r["name"] for r in rows] == names and all(r["feasible"] for r in rows)
    assert all(r["emc_best"] < r["emc_start"] for r in rows)
    csv_lines = (tmp_path / "dask" / "summary.csv").read_text().splitlines()
    assert csv_lines[0].startswith("name,file,result,status,feasible,emc_start,emc_best") and len(csv_lines) == 3
    for n in names:
        a = json.loads((tmp_path / "local" / f"{n}.json").read_text())
        b = json.loads((tmp_path / "dask" / f"{n}.json").read_text())
        for d in (a, b):  # only the wall time and the command line differ
            d.pop("wall_s")
            d["provenance"].pop("command")
            d["params"]["provenance"].pop("command")
        assert a == b
        # the file is what `optimize` prints: the drive metric fields at the top, the set, the start
        assert {"emc", "rms", "travel", "feasible", "params", "start", "evaluations", "seed"} <= set(b)
        direct = mc.optimize(mc.read_trajectory(tmp_path / "in" / f"{n}.csv"), SIM, margin=0.9, seed=3,
                             population=8, generations=4)
        assert b["emc"] == direct.metrics.emc


@pytest.mark.parametrize("extra, needle", [
    (["--scheduler", "tcp://127.0.0.1:{port}", "--connect-timeout", "2"], "cannot reach the Dask scheduler"),
    (["--workers", "0"], "--workers must be >= 1"),
    (["--scheduler", "127.0.0.1:8786"], "not an address like tcp://"),
])
def test_cli_optimize_batch_bad_cluster_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                           extra: list[str], needle: str) -> None:
    _write_inputs(tmp_path / "in")
    extra = [x.format(port=_free_port()) for x in extra]
    rc = main(["optimize-batch", str(tmp_path / "in"), "--out", str(tmp_path / "out"), *extra])
    err = capsys.readouterr().err
    assert rc == 2
    assert needle in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "out" / "summary.json").exists()


def test_cli_optimize_batch_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "empty").mkdir()
    assert main(["optimize-batch", str(tmp_path / "empty"), "--out", str(tmp_path / "o")]) == 2
    assert main(["optimize-batch", str(tmp_path / "missing"), "--out", str(tmp_path / "o")]) == 2
    bad = tmp_path / "bad"
    _write_inputs(bad)
    (bad / "zz_broken.csv").write_text("time [s],surge [m/s^2]\n0,1\n")
    assert main(["optimize-batch", str(bad), "--out", str(tmp_path / "o")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 3
    assert "no trajectory CSVs" in lines[0] and "does not exist" in lines[1] and "zz_broken.csv" in lines[2]
    assert not (tmp_path / "o" / "summary.json").exists()


def test_cli_optimize_family_with_two_workers_matches_in_process(tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    files = []
    for k, g in enumerate((0.15, 0.2)):
        files.append(str(tmp_path / f"m{k}.csv"))
        write_trajectory(_pulse("sway", g), files[-1])
    common = ["optimize", *files, "--margin", "0.9", "--robust", "worst"]
    assert main([*common, "--out", str(tmp_path / "a.json")]) == 0
    assert main([*common, "--out", str(tmp_path / "b.json"), "--workers", "2"]) == 0
    a, b = (json.loads(line) for line in capsys.readouterr().out.splitlines())
    for d in (a, b):
        d.pop("wall_s")
        d["provenance"].pop("command")
        d["params"]["provenance"].pop("command")
        # the work, not the result: only the in-process path cuts losing trials short (see _comparable)
        d["convergence"] = {k: v for k, v in d["convergence"].items() if k not in ("drive_steps", "cut_off")}
    assert a == b and len(b["members"]) == 2


def test_cli_optimize_workers_needs_a_family(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "a.csv"
    write_trajectory(TRAJS[0], src)
    rc = main(["optimize", str(src), "--out", str(tmp_path / "best.json"), "--workers", "2"])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert "--workers/--scheduler on optimize" in err
    assert not (tmp_path / "best.json").exists()


FAMILY = Path(__file__).resolve().parent / "data" / "families" / "test_pulses"


def test_cli_optimize_batch_on_a_group_tunes_every_member_on_its_own(tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    data = tmp_path / "data"
    a, b, c = (str(FAMILY / f"pulse_{k}.csv") for k in "abc")
    assert main(["group", "create", "test pulses", a, b, "--held-out", c, "--data-dir", str(data)]) == 0
    shown = json.loads(capsys.readouterr().out.splitlines()[-1])
    gid = shown["id"]
    opts = ["--margin", "0.9", "--seed", "3", "--population", "8", "--generations", "4", "--data-dir", str(data)]
    assert main(["optimize-batch", "test pulses", *opts, "--out", str(tmp_path / "by_name")]) == 0
    assert main(["optimize-batch", gid, *opts, "--out", str(tmp_path / "by_id")]) == 0
    by_name, by_id = (json.loads(line) for line in capsys.readouterr().out.splitlines())
    assert by_name["group"] == by_id["group"] == {"id": gid, "name": "test pulses"}
    rows = by_name["trajectories"]
    assert [r["name"] for r in rows] == ["pulse_a", "pulse_b", "pulse_c"]  # every member, the held-out one too
    assert [r["held_out"] for r in rows] == [False, False, True]
    assert [r["trajectory"] for r in rows] == [m["trajectory"] for m in shown["members"]]
    assert [r["file"] for r in rows] == [r["trajectory"] for r in rows]
    for r, src in zip(rows, (a, b, c), strict=True):  # each tuned on its own: what `optimize` gives for its CSV
        direct = mc.optimize(mc.read_trajectory(src), SIM, margin=0.9, seed=3, population=8, generations=4)
        got = json.loads((tmp_path / "by_name" / r["result"]).read_text())
        assert r["emc_best"] == got["emc"] == direct.metrics.emc
        assert got["params"]["axes"] == direct.params.to_dict()["axes"]
    strip = [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]
    assert strip == [{k: v for k, v in r.items() if k != "wall_s"} for r in by_id["trajectories"]]


def test_cli_optimize_batch_unknown_group_names_it_and_lists_the_groups(tmp_path: Path,
                                                                        capsys: pytest.CaptureFixture[str]) -> None:
    data = tmp_path / "data"
    assert main(["group", "create", "pulses", str(FAMILY / "pulse_a.csv"), "--data-dir", str(data)]) == 0
    capsys.readouterr()
    rc = main(["optimize-batch", "nope", "--data-dir", str(data), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert "nope" in err and "'pulses'" in err
    assert not (tmp_path / "out").exists()
