"""Giving freed heap back to the operating system (glibc), so the service's memory is flat.

A sim episode builds a MuJoCo world and renderer on its own thread and frees them when it
ends, but glibc's malloc keeps freed memory in the arena of the thread that used it: after a
few episodes the service held 250 MB instead of 180, for good (not a leak: the next episodes
reuse it, but it never goes back). `malloc_trim(0)` returns it. `HeapTrimmer` reads the
resident size every PERIOD_S and trims (in a thread; ctypes lets go of the GIL) once it has
grown GROWTH_MB since the last trim. Elsewhere than glibc on Linux it does nothing.
"""

from __future__ import annotations

import asyncio
import contextlib
import ctypes
import ctypes.util
import logging
import os
from collections.abc import Callable

log = logging.getLogger(__name__)
PERIOD_S = 5.0
GROWTH_MB = 32.0
PAGE_MB = os.sysconf("SC_PAGE_SIZE") / 2**20 if hasattr(os, "sysconf") else 4096 / 2**20


def resident_mb() -> float | None:
    """This process's resident set size in MiB (None where /proc is not there)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as statm:
            return int(statm.read().split()[1]) * PAGE_MB
    except (OSError, ValueError, IndexError):
        return None


def _malloc_trim() -> Callable[[], None] | None:
    name = ctypes.util.find_library("c")
    if name is None:
        return None
    try:
        trim = ctypes.CDLL(name).malloc_trim
    except (OSError, AttributeError):  # not glibc (musl has no malloc_trim)
        return None
    trim.argtypes, trim.restype = [ctypes.c_size_t], ctypes.c_int
    return lambda: trim(0)


class HeapTrimmer:
    """Runs while the app does (`start()` in the lifespan, `close()` at its end)."""

    def __init__(self, period_s: float = PERIOD_S, growth_mb: float = GROWTH_MB) -> None:
        self.period_s, self.growth_mb = period_s, growth_mb
        self.trims = 0
        self.level = resident_mb() or 0.0  # the resident size after the last trim (or lowest)
        self._trim = _malloc_trim()
        self._task: asyncio.Task[None] | None = None

    def start(self) -> None:
        if self._trim is not None and resident_mb() is not None:
            self._task = asyncio.get_running_loop().create_task(self._run(), name="heap-trim")

    async def _run(self) -> None:
        while True:
            await asyncio.sleep(self.period_s)  # a periodic job, not a synchronisation
            await self.check()

    async def check(self) -> bool:
        """Trim if the resident size grew `growth_mb` since the last trim; whether it did."""
        now = resident_mb()
        if self._trim is None or now is None:
            return False
        if now - self.level < self.growth_mb:
            self.level = min(self.level, now)
            return False
        await asyncio.to_thread(self._trim)
        self.trims += 1
        self.level = resident_mb() or now
        log.debug("heap trimmed: %.0f -> %.0f MiB", now, self.level)
        return True

    async def close(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None
