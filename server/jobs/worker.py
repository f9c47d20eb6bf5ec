"""What runs inside a job-runner worker process.

Kept import-light (no FastAPI, no viser): a spawned worker imports this module (its package's
``__init__`` imports nothing) and :mod:`motioncore` only; ``tests/test_layers.py`` checks it.  Every job function takes ``(job_id, kind, payload, channel, cancel)``:
``channel.put((job_id, type, data))`` reports (``type`` is ``"started"`` or ``"progress"``) and
``cancel.is_set()`` asks whether to stop.  It returns ``{"status": "done"|"cancelled", "result":
{...}}``; an exception marks the job failed with the exception's one-line message.

An optimisation's ``result`` is ``OptimizationResult.to_dict()`` as the core made it, with the
user-facing ``labels`` and ``summary`` of :func:`motioncore.labels.labelled` (its progress items carry
``worst_constraint_text``); the job's status comes from the result's typed ``status``
(:data:`JOB_STATUS_OF_RESULT`).
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any, Protocol

__all__ = ["run_job", "watch_parent", "jsonable", "warm_up", "job_status_of", "JOB_KINDS", "TEST_JOB_KINDS"]

JOB_KINDS = ("optimize", "tradeoff")
TEST_JOB_KINDS = ("sleep",)
PROGRESS_INTERVAL_S = 0.2
CANCEL_POLL_S = 0.05


class Channel(Protocol):
    def put(self, item: Any) -> None: ...


class Flag(Protocol):
    def is_set(self) -> bool: ...


def watch_parent(parent_pid: int) -> None:
    """Exit this process when its parent goes away (a kill -9 of the server must not leave
    orphan workers burning CPU).  Used as the pool's and the manager's initializer."""

    def loop() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != parent_pid:
                os._exit(3)

    threading.Thread(target=loop, name="motiontune-parent-watch", daemon=True).start()


def jsonable(x: Any) -> Any:
    """Plain JSON types (numpy scalars and arrays included); non-finite floats become None."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if x is None or isinstance(x, bool | str | int):
        return x
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if hasattr(x, "tolist"):
        return jsonable(x.tolist())
    return str(x)


class _Reporter:
    def __init__(self, job_id: str, channel: Channel, cancel: Flag) -> None:
        self.job_id = job_id
        self.channel = channel
        self.cancel_flag = cancel
        self._last = 0.0
        self._last_poll = 0.0
        self._cancelled = False
        self.final_progress: dict[str, Any] | None = None
        """The last progress item marked final (also returned with the job's result: the channel's copy
        may reach the manager after the job's end, and is then dropped)."""

    def put(self, typ: str, data: dict[str, Any]) -> None:
        self.channel.put((self.job_id, typ, jsonable(data)))

    def progress(self, p: dict[str, Any]) -> None:
        now = time.monotonic()
        if p.get("final") or now - self._last >= PROGRESS_INTERVAL_S:
            self._last = now
            self.put("progress", dict(p))
            if p.get("final"):
                self.final_progress = jsonable(dict(p))

    def cancelled(self) -> bool:
        if self._cancelled:
            return True
        now = time.monotonic()
        if now - self._last_poll >= CANCEL_POLL_S:
            self._last_poll = now
            self._cancelled = bool(self.cancel_flag.is_set())
        return self._cancelled


def _worded(progress: Callable[[dict[str, Any]], None]) -> Callable[[dict[str, Any]], None]:
    """The optimiser's progress items with the worst constraint also said in words."""
    from motioncore.labels import worst_constraint_text  # import-light module: core on first use

    def report(item: dict[str, Any]) -> None:
        progress({**item, "worst_constraint_text": worst_constraint_text(item.get("worst_constraint"))})

    return report


def run_job(job_id: str, kind: str, payload: dict[str, Any], channel: Channel, cancel: Flag) -> dict[str, Any]:
    rep = _Reporter(job_id, channel, cancel)
    if cancel.is_set():
        return {"status": "cancelled", "result": None, "message": "cancelled before it started"}
    rep.put("started", {"pid": os.getpid()})
    if kind == "optimize":
        out = _optimize(job_id, payload, rep)
    elif kind == "tradeoff":
        out = _tradeoff(job_id, payload, rep)
    elif kind == "sleep":
        out = _sleep(payload, rep)
    else:
        raise ValueError(f"unknown job kind {kind!r}")
    if rep.final_progress is not None:
        out["progress"] = rep.final_progress
    return out


def _sleep(payload: dict[str, Any], rep: _Reporter) -> dict[str, Any]:
    """Test job: sleeps ``duration_s`` in 50 ms steps, reporting progress and honouring cancel."""
    total = float(payload.get("duration_s") or 1.0)
    t0 = time.monotonic()
    i = 0
    while True:
        el = time.monotonic() - t0
        frac = min(1.0, el / total) if total > 0 else 1.0
        done = frac >= 1.0
        rep.progress({"iteration": i, "evaluations": i, "best_emc": None, "worst_constraint": None,
                      "fraction": frac, "final": done})
        if done:
            return {"status": "done", "result": {"slept_s": el, "iterations": i}}
        if rep.cancelled():
            return {"status": "cancelled", "result": {"slept_s": el, "iterations": i}, "message": "cancelled"}
        time.sleep(0.05)
        i += 1


JOB_STATUS_OF_RESULT: dict[str, str] = {
    "converged": "done",
    "max_iterations": "done",
    "infeasible": "done",   # finished; flagged by result.status / result.feasible, no parameter set saved
    "cancelled": "cancelled",
}
"""Job status from the optimiser's typed ``OptimizationResult.status`` (never from its message)."""


def job_status_of(result_status: str) -> str:
    try:
        return JOB_STATUS_OF_RESULT[result_status]
    except KeyError:
        raise RuntimeError(f"the optimiser returned an unknown status {result_status!r}") from None


def _trajectory(d: dict[str, Any]) -> Any:
    """The motioncore Trajectory a job payload carries as {time, accel, name} (one per group member)."""
    import numpy as np

    import motioncore as mc

    return mc.Trajectory(np.asarray(d["time"]), np.asarray(d["accel"]), d["name"])


def _optimize(job_id: str, payload: dict[str, Any], rep: _Reporter) -> dict[str, Any]:

    import motioncore as mc
    from motioncore import optimize
    from motioncore.options import OptimizeOptions

    options = OptimizeOptions.from_dict(payload["options"])
    group = payload.get("group")
    robust_kw: dict[str, Any] = {}
    target: Any
    if group is None:
        target = _trajectory(payload)
    else:  # a group: one set for all tuning members (issue 12's robust optimisation)
        target = [_trajectory(m) for m in payload["members"]]
        robust_kw = {"member_names": [m["name"] for m in payload["members"]],
                     "member_weights": [float(m["weight"]) for m in payload["members"]]}
    sim = mc.Simulator.from_dict(payload["simulator"])
    start = mc.ParameterSet.from_dict(payload["start"]) if payload.get("start") else None
    with _executor(payload.get("dask")) as (executor, where):
        if executor is not None:
            robust_kw["executor"] = executor
        res = optimize(target, sim, start=start, weights=mc.parse_weights(payload.get("weights")), options=options,
                       progress=_worded(rep.progress), cancel=rep.cancelled,
                       command=f"POST /api/jobs (job {job_id}) {payload.get('command', '')}".strip(), **robust_kw)
    from motioncore.labels import labelled

    result = labelled(res.to_dict())  # user-facing labels for the internal names (motioncore.labels)
    if group is not None:
        result["executor"] = where  # where the members' evaluations ran (the server's Dask setting)
        tuning = payload["members"]
        if len(result.get("members") or []) == len(tuning):  # the core's per-member report, with the store's ids
            result["members"] = [{**r, "trajectory": m["trajectory"]} for r, m in zip(result["members"], tuning, strict=True)]
        result.update(_held_out(payload, res.params, sim))
    return {"status": job_status_of(res.status), "result": jsonable(result), "message": res.message}


@contextlib.contextmanager
def _executor(dask: dict[str, Any] | None) -> Iterator[tuple[Any, dict[str, Any]]]:
    """The executor of a group job: ``(None, {"kind": "in-process"})`` without the server's Dask setting,
    else a :class:`motioncore.distributed.DaskExecutor` on a client connected here, in this worker
    process, for this job only (closed afterwards).  An unreachable scheduler raises a one-line
    ``RuntimeError`` naming the address and the setting: the job fails with it, the server goes on."""
    if not dask:
        yield None, {"kind": "in-process"}
        return
    address = str(dask["scheduler"])
    timeout = float(dask.get("timeout", 10.0))
    try:
        from motioncore.distributed import DaskExecutor, cluster
    except ImportError as e:
        raise RuntimeError(f"the server's --dask-scheduler {address}: {e}") from None
    with contextlib.ExitStack() as stack:
        try:
            client = stack.enter_context(cluster(scheduler=address, timeout=timeout, warm=False))
        except ConnectionError as e:  # DaskExecutor below warms the workers
            raise RuntimeError(f"the server's Dask scheduler (--dask-scheduler) is unreachable: {e}") from None
        except (OSError, TimeoutError) as e:
            raise RuntimeError(f"the server's Dask scheduler (--dask-scheduler) {address}: no worker answered "
                               f"within {timeout:g} s ({type(e).__name__})") from None
        ex = DaskExecutor(client)
        stack.callback(ex.close)
        yield ex, {"kind": "dask", "scheduler": address, "workers": len(client.scheduler_info().get("workers", {}))}


def _held_out(payload: dict[str, Any], params: Any, sim: Any) -> dict[str, Any]:
    """A group job's held-out members driven with the result (motioncore.reports.member_report; rms SI)."""

    import motioncore as mc
    from motioncore.reports import member_report

    weights = mc.parse_weights(payload.get("weights"))
    rows = []
    for m in payload.get("held_out") or []:
        traj = _trajectory(m)
        rows.append({"name": m["name"], "trajectory": m["trajectory"], "held_out": True, "weight": m["weight"],
                     **member_report(traj, params, sim, weights, float(payload["options"]["margin"]))})
    return {"group": payload["group"], "held_out": rows,
            "held_out_feasible": all(r["feasible"] for r in rows) if rows else None}


def _tradeoff(job_id: str, payload: dict[str, Any], rep: _Reporter) -> dict[str, Any]:
    """The fidelity-margin curve (:func:`motioncore.tradeoff.tradeoff`); the result is the CLI's JSON
    (``points`` ...).  Progress: margin k of n, that margin's best E_MC so far, and the best E_MC of
    the finished margins.  Cancelled: the margins finished so far (and the interrupted one's best)."""

    import motioncore as mc
    from motioncore.options import OptimizeOptions
    from motioncore.tradeoff import tradeoff

    traj = _trajectory(payload)
    sim = mc.Simulator.from_dict(payload["simulator"])
    start = (mc.ParameterSet.from_dict(payload["start"]) if payload.get("start")
             else mc.ParameterSet.uniform(0.75, 0.3, name="paper-illustrative"))
    res = tradeoff(traj, sim, start, payload["margins"], weights=mc.parse_weights(payload.get("weights")),
                   options=OptimizeOptions.from_dict(payload["options"]), progress=rep.progress,
                   cancel=rep.cancelled, per_axis=str(payload.get("per_axis", "optimizer")),
                   command=f"POST /api/jobs (job {job_id}) {payload.get('command', '')}".strip())
    cancelled = rep.cancelled() or any(p.status == "cancelled" for p in res.points)
    n = len(res.points)
    message = (f"cancelled after {n} of {len(payload['margins'])} margins" if cancelled
               else f"{n} margins, {sum(p.feasible for p in res.points)} feasible")
    return {"status": "cancelled" if cancelled else "done", "result": jsonable(res.to_dict()), "message": message}


def warm_up(barrier: Any = None, timeout_s: float = 30.0) -> dict[str, Any]:
    """Load what an optimisation needs into this worker process before a user's job arrives:
    the core's imports, the numba caches of the drive and the batch kernels, scipy's optimisers
    (a tiny drive and two tiny optimisations on a 1 s trajectory).  Then wait on ``barrier``, so
    that each pool process takes exactly one warm-up task (a process waiting there cannot take a
    second one); the wait ends after ``timeout_s`` whatever happens, and a warm-up that fails
    still reaches it (the error is re-raised afterwards), so no worker is held up for long."""
    t0 = time.perf_counter()
    try:
        import numpy as np

        import motioncore as mc
        from motioncore import optimize

        t = np.arange(0.0, 1.0, 0.01)
        a = np.zeros((t.size, 6))
        a[:, 2] = -mc.G0
        a[20:40, 0] = 1.0
        traj = mc.Trajectory(t, a, "warm-up")
        sim = mc.load_simulator("vms")
        mc.evaluate(mc.drive(traj, mc.ParameterSet.uniform(0.75, 0.3), sim))
        optimize(traj, sim, population=8, generations=2, polish=True, seed=0)
        optimize(traj, sim, population=8, generations=1, polish=False, seed=0, tune_tilt=False)
        import scipy.optimize  # noqa: F401 - the local method's trust-constr
    finally:
        warm_s = time.perf_counter() - t0
        if barrier is not None:
            try:
                barrier.wait(timeout_s)
            except Exception:  # noqa: BLE001 - a broken barrier only means another worker was slow
                pass
    return {"pid": os.getpid(), "warm_s": warm_s}
