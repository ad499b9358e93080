"""Course listings and lookups in a small thread pool, with a time limit, one run per question.

Reading a course folder parses every new or changed file (up to 256 KiB of TOML and a
200-obstacle validation each) and places courses; on the event loop a folder of large
courses stalled every other request for a quarter of a second. Here the work runs in
THREADS threads. A caller that has waited `timeout_s` gets a 503 (Retry-After) saying so; the
work itself is bounded (folder files over `server.courses.MAX_FILE_BYTES` are skipped unread),
finishes in its thread, and the same question asked meanwhile joins it instead of queueing a
second copy (`key`).
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Hashable
from concurrent.futures import ThreadPoolExecutor
from typing import Any, TypeVar

from server.errors import BusyError

T = TypeVar("T")
THREADS = 2


class CourseLookups:
    """Runs course-folder work off the event loop (one per app; `close()` at shutdown)."""

    def __init__(self, timeout_s: float) -> None:
        self.timeout_s = timeout_s
        self._pool = ThreadPoolExecutor(max_workers=THREADS, thread_name_prefix="vlmpc-courses")
        self._running: dict[Hashable, asyncio.Future[Any]] = {}

    async def run(self, key: Hashable, what: str, fn: Callable[[], T]) -> T:
        """`fn()` in the pool (or the run of the same `key` already going); BusyError when it
        takes over `timeout_s` (`what` says what it was, in the reason)."""
        future = self._running.get(key)
        if future is None:
            future = asyncio.get_running_loop().run_in_executor(self._pool, fn)
            self._running[key] = future
            future.add_done_callback(lambda done: self._forget(key, done))
        try:
            result: T = await asyncio.wait_for(asyncio.shield(future), self.timeout_s)
        except TimeoutError:
            raise BusyError(
                f"{what} took over {self.timeout_s:g} s (a large course folder?); it goes on "
                "in the background: try again in a few seconds"
            ) from None
        return result

    def _forget(self, key: Hashable, future: asyncio.Future[Any]) -> None:
        if self._running.get(key) is future:
            del self._running[key]
        if not future.cancelled():
            future.exception()  # retrieved: whoever waited has it

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
