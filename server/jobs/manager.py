"""The job runner: an interface shaped like ``concurrent.futures.Executor``, its process-pool
implementation, and the manager that ties jobs to the store and to SSE listeners.

::

    JobRunner (interface)           submit(fn, *args) -> Future, shutdown(),
      |                             channel() -> queue-like (put/get), event() -> Event-like
      +-- ProcessJobRunner          ProcessPoolExecutor(spawn) + multiprocessing Manager
    JobManager                      bounds (429), store records, cancel, progress fan-out

Workers are spawned, never forked (the server has threads).  Progress travels from workers on
one ``Manager().Queue()``; each job has a ``Manager().Event()`` for cancel.  Another engine
(Dask distributed: ``Client.submit``, ``distributed.Queue``, ``distributed.Event``) can implement
:class:`JobRunner` without any route changing.

Bounds: at most ``max_running`` jobs execute at once (the pool size) and at most
``max_queued`` more wait; past that :meth:`JobManager.submit` raises ``ApiBusy`` (429).
Progress is persisted at most every :data:`PERSIST_INTERVAL_S` per job (and always at the
end); every progress message is fanned out to the job's SSE listeners.

Warm workers: :meth:`JobManager.start` starts the pool processes in the background and runs
:func:`server.jobs.worker.warm_up` once in each (imports, numba caches, scipy), so an optimisation
from the dashboard costs what the optimiser costs — not a process spawn plus a cache load.
"""

from __future__ import annotations

import asyncio
import functools
import logging
import os
import queue as queue_mod
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from multiprocessing import get_context
from multiprocessing.managers import SyncManager
from typing import Any, Protocol

from ..apierror import ApiBusy, ApiConflict, ApiInvalid
from ..store import TERMINAL_STATUSES, Store
from . import worker

__all__ = ["JobRunner", "ProcessJobRunner", "JobManager", "PERSIST_INTERVAL_S"]

log = logging.getLogger("motiontune.jobs")

PERSIST_INTERVAL_S = 0.5
FINAL_WRITE_TRIES = 3
FINAL_WRITE_RETRY_S = 0.2


class Channel(Protocol):
    def put(self, item: Any) -> None: ...
    def get(self, block: bool = True, timeout: float | None = None) -> Any: ...


class EventLike(Protocol):
    def set(self) -> None: ...
    def is_set(self) -> bool: ...


class JobRunner(Protocol):
    """What the manager needs from an execution engine (``concurrent.futures.Executor`` plus
    cross-process primitives)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]: ...
    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None: ...
    def channel(self) -> Channel: ...
    def event(self) -> EventLike: ...


class ProcessJobRunner:
    """``ProcessPoolExecutor`` with the spawn context, plus a ``SyncManager`` for the progress
    queue and the cancel events.  Processes start on the first submit, or ahead of it with
    :meth:`warm` (the server does that in a background thread, so its startup stays fast).
    Workers and the manager exit by themselves if the server process dies."""

    def __init__(self, max_workers: int = 2) -> None:
        self._ctx = get_context("spawn")
        self._max_workers = max_workers
        self._lock = threading.Lock()
        self._pool: ProcessPoolExecutor | None = None
        self._manager: SyncManager | None = None
        self._channel: Channel | None = None

    def _ensure_manager(self) -> SyncManager:
        with self._lock:
            if self._manager is None:
                m = SyncManager(ctx=self._ctx)
                m.start(initializer=worker.watch_parent, initargs=(os.getpid(),))
                self._manager = m
            return self._manager

    def _ensure_pool(self) -> ProcessPoolExecutor:
        with self._lock:
            if self._pool is None:
                self._pool = ProcessPoolExecutor(max_workers=self._max_workers, mp_context=self._ctx,
                                                 initializer=worker.watch_parent, initargs=(os.getpid(),))
            return self._pool

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        try:
            return self._ensure_pool().submit(fn, *args, **kwargs)
        except BrokenProcessPool:
            log.warning("the worker pool broke (a worker died); starting a new one")
            with self._lock:
                self._pool = None
            return self._ensure_pool().submit(fn, *args, **kwargs)

    def channel(self) -> Channel:
        m = self._ensure_manager()
        with self._lock:
            if self._channel is None:
                self._channel = m.Queue()
            return self._channel

    def event(self) -> EventLike:
        ev: EventLike = self._ensure_manager().Event()
        return ev

    def started(self) -> bool:
        return self._manager is not None

    def warm(self, timeout_s: float = 120.0, *, patience_s: float = 900.0) -> list[dict[str, Any]]:
        """Start the manager and every pool process now, and load the optimiser into each
        (:func:`server.jobs.worker.warm_up`: imports, numba caches, scipy), so that a user's first job
        pays none of it.  Blocking; returns one ``{pid, warm_s}`` per process.

        A warm-up still running after ``timeout_s`` is said in the log (on a first start with an
        empty numba cache every worker compiles the kernels, minutes on a busy machine) and waited
        for up to ``patience_s`` in all (then ``TimeoutError``)."""
        m = self._ensure_manager()
        barrier = m.Barrier(self._max_workers)
        futs = [self.submit(worker.warm_up, barrier, 30.0) for _ in range(self._max_workers)]
        done, pending = wait(futs, timeout=timeout_s)
        if pending:
            log.info("the job workers are still warming after %.0f s: a first start compiles the numba kernels "
                     "into the cache (once); jobs are accepted meanwhile and the first one waits for it", timeout_s)
            done, pending = wait(futs, timeout=max(0.0, patience_s - timeout_s))
            if pending:
                raise TimeoutError(f"the job workers were not warm after {patience_s:.0f} s")
        return [f.result() for f in futs]

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False, timeout: float = 5.0) -> None:
        pool, self._pool = self._pool, None
        if pool is not None:
            procs = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=cancel_futures)
            deadline = time.monotonic() + (timeout if wait else 0.0)
            for p in procs:
                p.join(max(0.0, deadline - time.monotonic()))
            for p in procs:
                if p.is_alive():
                    p.terminate()
        m, self._manager = self._manager, None
        if m is not None:
            try:
                m.shutdown()
            except Exception:  # noqa: BLE001
                pass


def describe_error(e: BaseException) -> str:
    """An exception in one line for the log: its message, or its type's name when it has none
    (``TimeoutError()``, ``EOFError()``); the type is named beside a message too."""
    msg = " ".join(str(e).split())
    return f"{type(e).__name__}: {msg}" if msg else f"{type(e).__name__} (no message)"


@dataclass
class _Active:
    job_id: str
    kind: str
    cancel: EventLike
    future: Future[Any] | None = None
    last_persist: float = 0.0
    progress: dict[str, Any] = field(default_factory=dict)


class JobManager:
    """Jobs over a :class:`JobRunner`: records in the store, bounds, cancel and progress streams."""

    def __init__(self, store: Store, runner: JobRunner | None = None, *, max_running: int = 2,
                 max_queued: int = 16, test_jobs: bool = False,
                 on_result: Callable[[str, str, dict[str, Any], dict[str, Any]], dict[str, Any]] | None = None,
                 dask_scheduler: str | None = None, dask_connect_timeout: float = 10.0) -> None:
        self.store = store
        self.dask_scheduler = dask_scheduler or None
        """The server's ``--dask-scheduler``: group optimise jobs evaluate their members on that cluster."""
        self.dask_connect_timeout = float(dask_connect_timeout)
        self.max_running = max_running
        self.max_queued = max_queued
        self.kinds = worker.JOB_KINDS + (worker.TEST_JOB_KINDS if test_jobs else ())
        self.runner: JobRunner = runner if runner is not None else ProcessJobRunner(max_running)
        self.on_result = on_result
        self._lock = threading.RLock()
        self._active: dict[str, _Active] = {}
        self._listeners: dict[str, set[tuple[asyncio.AbstractEventLoop, asyncio.Queue[tuple[str, Any]]]]] = {}
        self._pump: threading.Thread | None = None
        self._stopping = threading.Event()
        self._ready = threading.Event()
        self._warm_thread: threading.Thread | None = None
        self._pending_final: dict[str, str] = {}
        """Jobs whose final write failed even as a short 'failed' record: job id -> error to record."""
        self._retry_thread: threading.Thread | None = None
        store.on_write(self._flush_pending)

    # lifecycle -------------------------------------------------------------------------
    @property
    def ready(self) -> bool:
        """True once the workers are warm (or when the runner has no warm-up: they start on demand)."""
        return self._ready.is_set()

    def start(self, warm: bool = True) -> None:
        """Return at once; with ``warm`` (and a runner that can) start the worker processes in a
        background thread and load the optimiser into each, so the first job starts hot."""
        warm_fn = getattr(self.runner, "warm", None)
        if not warm or warm_fn is None:
            self._ready.set()
            return

        def run() -> None:
            t0 = time.monotonic()
            try:
                info = warm_fn()
                log.info("job workers warm in %.1f s: %s", time.monotonic() - t0,
                         ", ".join(f"pid {i['pid']} {i['warm_s']:.1f} s" for i in info))
            except Exception as e:  # noqa: BLE001 - jobs still run, only the first one is slower
                if not self._stopping.is_set():
                    log.warning("warming the job workers failed: %s", describe_error(e))
            finally:
                self._ready.set()

        self._warm_thread = threading.Thread(target=run, name="motiontune-jobs-warm", daemon=True)
        self._warm_thread.start()

    def shutdown(self) -> None:
        """Stop: running and queued jobs end as 'interrupted' (they can be re-run)."""
        self._stopping.set()
        with self._lock:
            active = list(self._active.values())
        for a in active:
            try:
                a.cancel.set()
            except Exception:  # noqa: BLE001 - the manager may be gone already
                pass
        self.runner.shutdown(wait=True, cancel_futures=True)
        for a in active:
            self._finish(a.job_id, "interrupted", None, "the server stopped while this job was queued or running")
        if self._pump is not None:
            self._pump.join(timeout=2.0)

    # submit / cancel ---------------------------------------------------------------------
    def active_count(self) -> int:
        with self._lock:
            return len(self._active)

    def submit(self, kind: str, request: dict[str, Any], payload: dict[str, Any]) -> str:
        """Create the job record and hand it to the runner; returns the job id. Blocking (call from
        a thread): the first call starts the runner's processes."""
        if kind not in self.kinds:
            raise ApiInvalid(f"kind must be one of {', '.join(self.kinds)}, got {kind!r}")
        if self.dask_scheduler and kind == "optimize" and payload.get("group") is not None:
            payload = {**payload, "dask": {"scheduler": self.dask_scheduler, "timeout": self.dask_connect_timeout}}
        limit = self.max_running + self.max_queued
        with self._lock:
            if self._stopping.is_set():
                raise ApiBusy("the server is shutting down", status=503)
            if len(self._active) >= limit:
                raise ApiBusy(f"too many jobs: {self.max_running} may run and {self.max_queued} wait; "
                               "try again when one finishes or cancel one")
            job_id = self.store.add_job(kind, request)
            self._active[job_id] = _Active(job_id, kind, cancel=_LocalEvent())
        try:
            channel = self.runner.channel()
            ev = self.runner.event()
            self._ensure_pump(channel)
            with self._lock:
                a = self._active[job_id]
                was_cancelled = a.cancel.is_set()
                a.cancel = ev
                if was_cancelled:
                    ev.set()
            fut = self.runner.submit(worker.run_job, job_id, kind, payload, channel, ev)
        except Exception as e:
            self._finish(job_id, "failed", None, f"could not start the job: {e}")
            raise ApiBusy(f"could not start the job: {e}", status=503) from e
        with self._lock:
            act = self._active.get(job_id)
            if act is not None:
                act.future = fut
        fut.add_done_callback(functools.partial(self._done, job_id))
        return job_id

    def cancel(self, job_id: str) -> dict[str, Any]:
        job = self.store.get_job(job_id)  # raises NotFound
        with self._lock:
            a = self._active.get(job_id)
        if a is None:
            if job["status"] in TERMINAL_STATUSES:
                raise ApiConflict(f"job {job_id} is already {job['status']}")
            self._finish(job_id, "cancelled", None, None)
            return self.store.get_job(job_id)
        a.cancel.set()
        if a.future is not None and a.future.cancel():
            pass  # the done callback records 'cancelled'
        return self.store.get_job(job_id)

    # listeners -----------------------------------------------------------------------------
    def subscribe(self, job_id: str) -> asyncio.Queue[tuple[str, Any]]:
        q: asyncio.Queue[tuple[str, Any]] = asyncio.Queue(maxsize=1000)
        with self._lock:
            self._listeners.setdefault(job_id, set()).add((asyncio.get_running_loop(), q))
        return q

    def unsubscribe(self, job_id: str, q: asyncio.Queue[tuple[str, Any]]) -> None:
        with self._lock:
            subs = self._listeners.get(job_id)
            if subs is None:
                return
            for item in list(subs):
                if item[1] is q:
                    subs.discard(item)
            if not subs:
                self._listeners.pop(job_id, None)

    def _notify(self, job_id: str, typ: str, data: Any) -> None:
        with self._lock:
            subs = list(self._listeners.get(job_id, ()))
        for loop, q in subs:
            try:
                loop.call_soon_threadsafe(_offer, q, (typ, data))
            except RuntimeError:  # loop closed
                pass

    # internals -----------------------------------------------------------------------------
    def _ensure_pump(self, channel: Channel) -> None:
        with self._lock:
            if self._pump is None:
                self._pump = threading.Thread(target=self._pump_loop, args=(channel,), name="motiontune-jobs-pump",
                                              daemon=True)
                self._pump.start()

    def _pump_loop(self, channel: Channel) -> None:
        while not self._stopping.is_set():
            try:
                job_id, typ, data = channel.get(timeout=0.25)
            except queue_mod.Empty:
                continue
            except (EOFError, OSError, BrokenPipeError, ConnectionError):
                return
            except Exception:  # noqa: BLE001
                log.exception("job progress channel failed")
                return
            try:
                self._on_message(str(job_id), str(typ), data)
            except Exception:  # noqa: BLE001
                log.exception("handling a job message failed")

    def _on_message(self, job_id: str, typ: str, data: dict[str, Any]) -> None:
        with self._lock:
            a = self._active.get(job_id)
        if a is None:
            return
        if typ == "started":
            if self.store.update_job(job_id, status="running", only_if=("queued",)):
                self._notify(job_id, "status", self.store.get_job(job_id))
            return
        if typ == "progress":
            a.progress = data
            now = time.monotonic()
            if now - a.last_persist >= PERSIST_INTERVAL_S or data.get("final"):
                a.last_persist = now
                self.store.update_job(job_id, progress=data, only_if=("queued", "running"))
            self._notify(job_id, "progress", data)

    def _done(self, job_id: str, fut: Future[Any]) -> None:
        if fut.cancelled():
            self._finish(job_id, "interrupted" if self._stopping.is_set() else "cancelled", None, None)
            return
        exc = fut.exception()
        if exc is not None:
            if self._stopping.is_set():
                self._finish(job_id, "interrupted", None, "the server stopped while this job was running")
            else:
                msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                self._finish(job_id, "failed", None, msg)
            return
        out = fut.result() or {}
        status = str(out.get("status", "done"))
        result = out.get("result")
        error = None
        if status == "cancelled" and self._stopping.is_set():
            status = "interrupted"
        if status == "done" and result is not None and self.on_result is not None:
            with self._lock:
                a = self._active.get(job_id)
            try:
                job = self.store.get_job(job_id)
                result = self.on_result(job_id, a.kind if a else job["kind"], job["request"], result)
            except Exception as e:  # noqa: BLE001
                log.exception("saving the result of job %s failed", job_id)
                status, error = "failed", f"the job finished but its result could not be saved: {e}"
        final = out.get("progress")
        self._finish(job_id, status, result, error, final if isinstance(final, dict) else None)

    def _finish(self, job_id: str, status: str, result: dict[str, Any] | None, error: str | None,
                final_progress: dict[str, Any] | None = None) -> None:
        """Record the job's end. ``final_progress`` is the job's last progress item as the worker returned
        it with the result: its copy on the progress channel may arrive after this (and is then dropped),
        so without it the stored progress could be the one before the last."""
        if status == "interrupted" and error is None:
            error = "the server stopped while this job was queued or running"
        with self._lock:
            a = self._active.pop(job_id, None)
        progress = dict(a.progress) if a is not None and a.progress else None
        if final_progress is not None:
            progress = dict(final_progress)
        if progress is not None and status == "done":
            progress["fraction"] = 1.0
            progress["final"] = True
        updated = self._write_final(job_id, status, result, error, progress)
        if updated is None:
            return  # not recorded yet: it ends 'failed' at the next successful write (or at startup)
        if updated or a is not None:
            self._notify(job_id, "status", self.store.get_job(job_id))


    # a final write that fails (full disk) ----------------------------------------------------
    def _write_final(self, job_id: str, status: str, result: dict[str, Any] | None, error: str | None,
                     progress: dict[str, Any] | None) -> bool | None:
        """Record the job's end; retried, then recorded as a short 'failed'. None if nothing could be
        written: the job is then kept in ``_pending_final`` and retried."""
        from ..errors import storage_message

        last: BaseException | None = None
        for attempt in range(FINAL_WRITE_TRIES):
            try:
                return self.store.update_job(job_id, status=status, result=result, error=error, progress=progress,
                                             only_if=("queued", "running"))
            except Exception as e:  # noqa: BLE001 - storage faults of any kind
                last = e
                if attempt + 1 < FINAL_WRITE_TRIES and not self._stopping.is_set():
                    time.sleep(FINAL_WRITE_RETRY_S * (attempt + 1))
        assert last is not None
        msg = f"the job ended ({status}) but its result could not be saved: {storage_message(last)}"
        log.error("job %s: %s", job_id, msg)
        try:
            return self.store.update_job(job_id, status="failed", error=msg, only_if=("queued", "running"))
        except Exception:  # noqa: BLE001
            with self._lock:
                self._pending_final[job_id] = msg
                start = self._retry_thread is None or not self._retry_thread.is_alive()
                if start:
                    self._retry_thread = threading.Thread(target=self._retry_loop, name="motiontune-final-retry",
                                                          daemon=True)
                    self._retry_thread.start()
            return None

    def _flush_pending(self) -> None:
        with self._lock:
            items = list(self._pending_final.items())
        for jid, msg in items:
            try:
                self.store.update_job(jid, status="failed", error=msg, only_if=("queued", "running"))
                job = self.store.get_job(jid)
            except Exception:  # noqa: BLE001 - still failing: try again later
                return
            with self._lock:
                if self._pending_final.pop(jid, None) is None:
                    continue  # flushed by another thread meanwhile
            log.warning("job %s is now recorded as failed", jid)
            self._notify(jid, "status", job)

    def _retry_loop(self) -> None:
        while not self._stopping.wait(FINAL_WRITE_RETRY_S * 10):
            self._flush_pending()
            with self._lock:
                if not self._pending_final:
                    return

    @property
    def pending_final(self) -> list[str]:
        with self._lock:
            return sorted(self._pending_final)


class _LocalEvent:
    """Stand-in cancel flag until the runner's real event exists."""

    def __init__(self) -> None:
        self._ev = threading.Event()

    def set(self) -> None:
        self._ev.set()

    def is_set(self) -> bool:
        return self._ev.is_set()


def _offer(q: asyncio.Queue[tuple[str, Any]], item: tuple[str, Any]) -> None:
    try:
        q.put_nowait(item)
    except asyncio.QueueFull:
        if item[0] == "status":  # never drop the final status: make room
            try:
                q.get_nowait()
            except asyncio.QueueEmpty:
                pass
            q.put_nowait(item)
