"""An exclusive lock on an output path, so two runs never write the same results.

``<path>.lock`` is created with ``O_CREAT | O_EXCL`` (atomic on local file systems) and
holds the owner's pid, host and start time as JSON. A second run is refused with one line
naming the holder. A lock whose owner is gone (same host, pid no longer alive; or an empty
lock file older than :data:`EMPTY_LOCK_GRACE_S`) is stale and taken over. A lock from
another host is never taken over automatically: the message says which file to remove.
"""

from __future__ import annotations

import json
import os
import socket
import time
from pathlib import Path

__all__ = ["OutputLock", "LockedError", "lock_path"]

EMPTY_LOCK_GRACE_S = 10.0
"""An empty or unreadable lock file younger than this is taken as being written."""


class LockedError(RuntimeError):
    """Another live run holds the lock; the message names it."""


def lock_path(path: str | Path) -> Path:
    """The lock file of output ``path``."""
    p = Path(path)
    return p.with_name(p.name + ".lock")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class OutputLock:
    """Context manager holding ``<path>.lock`` for this process (see module docstring)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.file = lock_path(self.path)
        self.held = False

    def _holder(self) -> dict | None:
        try:
            data = json.loads(self.file.read_text())
            return data if isinstance(data, dict) else None
        except (OSError, ValueError):
            return None

    def _stale(self, holder: dict | None) -> bool:
        if holder is None:
            try:
                age = time.time() - self.file.stat().st_mtime
            except FileNotFoundError:
                return True
            return age > EMPTY_LOCK_GRACE_S
        if holder.get("host") != socket.gethostname():
            return False
        pid = holder.get("pid")
        return not (isinstance(pid, int) and _alive(pid))

    def acquire(self) -> None:
        """Take the lock or raise :class:`LockedError` naming the holder."""
        me = {"pid": os.getpid(), "host": socket.gethostname(),
              "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        for _ in range(3):
            try:
                fd = os.open(self.file, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                holder = self._holder()
                if self._stale(holder):
                    try:
                        self.file.unlink()
                    except FileNotFoundError:
                        pass
                    continue
                who = (f"pid {holder.get('pid')} on {holder.get('host')} since "
                       f"{holder.get('started')}" if holder else "a run that is starting")
                raise LockedError(f"{str(self.path)!r} is in use by another run ({who}); wait "
                                  f"for it to finish, or if it is gone delete "
                                  f"{str(self.file)!r}") from None
            with os.fdopen(fd, "w") as fh:
                fh.write(json.dumps(me))
                fh.flush()
                os.fsync(fh.fileno())
            self.held = True
            return
        raise LockedError(f"could not take the lock {str(self.file)!r}")  # pragma: no cover

    def release(self) -> None:
        if self.held:
            holder = self._holder()
            if holder is None or holder.get("pid") == os.getpid():
                try:
                    self.file.unlink()
                except FileNotFoundError:
                    pass
            self.held = False

    def __enter__(self) -> OutputLock:
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()
