"""One server per data directory: an OS lock (``flock``) on the directory itself.

The lock belongs to the open file description, so the kernel drops it when the process dies in
any way (a ``kill -9`` never blocks the restart), and the job workers (spawned, never forked; the
descriptor is not inheritable) do not hold it.  Who holds it is written, best effort, to
``<data-dir>/motiontune.lock`` (pid, host, port) so a second server can name the first; the lock
itself works on a full or read-only disk too.
"""

from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path
from typing import Any

__all__ = ["DataDirLock", "DataDirBusy", "LOCK_INFO"]

LOCK_INFO = "motiontune.lock"


class DataDirBusy(RuntimeError):
    """Another live server holds the data directory."""


class DataDirLock:
    def __init__(self, data_dir: str | os.PathLike[str]) -> None:
        self.data_dir = Path(data_dir)
        self._fd: int | None = None
        self.info: dict[str, Any] = {}

    def acquire(self, host: str = "", port: int | None = None) -> DataDirLock:
        """Take the lock or raise :class:`DataDirBusy` naming the holder (pid, address)."""
        try:
            self.data_dir.mkdir(parents=True, exist_ok=True)
        except OSError:
            pass  # a read-only disk: the directory must exist already, checked below
        fd = os.open(self.data_dir, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise DataDirBusy(self._busy_message()) from None
        except BaseException:
            os.close(fd)
            raise
        self._fd = fd
        self.update(host=host, port=port)
        return self

    def update(self, **fields: Any) -> None:
        """Record (best effort) who holds the lock; call again once the port is known."""
        self.info = {**self.info, "pid": os.getpid(), **{k: v for k, v in fields.items() if v is not None}}
        path = self.data_dir / LOCK_INFO
        tmp = path.with_name(f".{LOCK_INFO}.{os.getpid()}")
        try:
            tmp.write_text(json.dumps(self.info) + "\n", encoding="utf-8")
            os.replace(tmp, path)
        except OSError:
            try:
                tmp.unlink(missing_ok=True)
            except OSError:
                pass

    def _busy_message(self) -> str:
        try:
            info = json.loads((self.data_dir / LOCK_INFO).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            info = {}
        pid = info.get("pid", "unknown")
        port = info.get("port")
        where = f"http://{info.get('host') or '127.0.0.1'}:{port}" if port else "an unknown port"
        return (f"another motiontune server (PID {pid}, port {port if port else 'unknown'}, {where}) is already "
                f"using the data directory {self.data_dir}; stop it first or choose another --data-dir")

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            (self.data_dir / LOCK_INFO).unlink(missing_ok=True)
        except OSError:
            pass
        try:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
        finally:
            os.close(self._fd)
            self._fd = None
