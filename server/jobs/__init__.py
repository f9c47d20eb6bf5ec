"""Jobs, in one place: optimisations (and the tests' ``sleep`` jobs) run in spawned worker processes.

::

    manager.py   JobRunner (Executor-shaped interface), ProcessJobRunner (spawned process pool),
                 JobManager (bounds -> 429, store records, cancel, progress fan-out to SSE listeners)
    worker.py    what runs in a worker process: run_job, warm_up, the pool's initializer watch_parent
    service.py   job request -> worker payload, submit / re-run, the finished result saved as a
                 parameter set, the app's manager started

The HTTP routes are :mod:`server.api.jobs`.

The public names are re-exported here but imported on first use: a spawned pool worker and the
multiprocessing manager's process import ``server.jobs.worker`` (the pool's initializer and job
function are pickled by that name), which runs this file first, and they must stay light — no
FastAPI, no numpy until a job needs it (``tests/test_layers.py`` checks it).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .manager import PERSIST_INTERVAL_S, JobManager, JobRunner, ProcessJobRunner
    from .service import job_payload, save_job_result, start_manager, submit_request

__all__ = ["JobRunner", "ProcessJobRunner", "JobManager", "PERSIST_INTERVAL_S", "job_payload", "submit_request",
           "save_job_result", "start_manager"]

_HOME = {"JobRunner": "manager", "ProcessJobRunner": "manager", "JobManager": "manager",
         "PERSIST_INTERVAL_S": "manager", "job_payload": "service", "submit_request": "service",
         "save_job_result": "service", "start_manager": "service"}


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{home}"), name)
