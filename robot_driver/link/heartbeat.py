"""The controller's half of the link's liveness rule: beat, and notice a silent link process.

A heartbeat goes out every `HEARTBEAT_PERIOD` from the controller's event loop (the link
process stops the robot when the beats stop, see link_server.py). The link process sends
health at 10 Hz, so a link that sends nothing for `LINK_SILENT_TIMEOUT` is stuck.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
from collections.abc import Callable

#: Heartbeat period: 50 Hz, twice the issue's 20 Hz floor, 5 beats per default timeout.
HEARTBEAT_PERIOD = 0.02
#: The link process sends health at 10 Hz; this long without any frame means it is stuck.
LINK_SILENT_TIMEOUT = 0.5


class Heartbeat:
    """One connection's beat task, and when the link was last heard from."""

    def __init__(self, clock: Callable[[], float]) -> None:
        self._clock = clock
        self._task: asyncio.Task[None] | None = None
        self.last_heard = 0.0
        #: Seconds between consecutive heartbeats (how late this event loop ran), for benches.
        self.gaps: collections.deque[float] = collections.deque(maxlen=100_000)

    def heard(self) -> None:
        """The link sent something (any frame counts)."""
        self.last_heard = self._clock()

    def start(
        self,
        alive: Callable[[], bool],
        beat: Callable[[float], None],
        silent: Callable[[float], None],
    ) -> None:
        """Beat (`beat(now)`) while `alive()`; after LINK_SILENT_TIMEOUT without a frame,
        call `silent(seconds)` once and stop."""
        self._task = asyncio.create_task(self._run(alive, beat, silent), name="link-heartbeat")

    async def stop(self) -> None:
        task, self._task = self._task, None
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task

    async def _still_silent(self) -> bool:
        """After a stall of this loop this task can run before the socket is read: let the
        loop poll it (two iterations) before calling the link silent."""
        for _ in range(2):
            await asyncio.sleep(0)
        return self._clock() - self.last_heard > LINK_SILENT_TIMEOUT

    async def _run(
        self,
        alive: Callable[[], bool],
        beat: Callable[[float], None],
        silent: Callable[[float], None],
    ) -> None:
        last = self._clock()
        while alive():
            now = self._clock()
            self.gaps.append(now - last)
            last = now
            if now - self.last_heard > LINK_SILENT_TIMEOUT and await self._still_silent():
                silent(self._clock() - self.last_heard)
                return
            beat(now)
            await asyncio.sleep(HEARTBEAT_PERIOD)
