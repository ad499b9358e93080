"""The lock file beside a link socket: one link process per robot.

The lock is an advisory `flock` held for the process's life; the kernel drops it when the
process dies, so a dead link's socket can be taken over by the next one.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
from typing import TextIO


class LinkLockError(RuntimeError):
    """Another link process holds this robot's lock."""


class LinkLock:
    """`<socket>.lock`, holding the owner's pid while it is taken."""

    def __init__(self, socket_path: Path) -> None:
        self.socket_path = socket_path
        self._file: TextIO | None = None

    def take(self) -> None:
        """Take the lock or raise LinkLockError (never waits)."""
        self.socket_path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        lock = (self.socket_path.parent / (self.socket_path.name + ".lock")).open("a+")
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError as exc:
            lock.close()
            raise LinkLockError(f"another link process serves {self.socket_path}") from exc
        lock.truncate(0)
        lock.write(f"{os.getpid()}\n")
        lock.flush()
        self._file = lock

    def release(self) -> None:
        if self._file is not None:
            fcntl.flock(self._file, fcntl.LOCK_UN)
            self._file.close()
            self._file = None
