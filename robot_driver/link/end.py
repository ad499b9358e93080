"""The robot's end of a link process: what a protocol (Go1 UDP, Go2 DDS) gives `LinkServer`.

The server keeps the controller, the observers, the heartbeat rule, the stance and the exit;
the end keeps the stream to the robot and its dead-man's switch (it stops the robot by itself
when `heartbeat_at` is older than the heartbeat timeout, with no event loop's help).
"""

from __future__ import annotations

import collections
import enum
from collections.abc import Callable
from typing import Any, Protocol

from robot_driver.link.frames import Frame

#: Called with a state (the bytes the controller decodes) and when the link received it.
StateCallback = Callable[[bytes, float], None]


class WatchdogTrip(enum.StrEnum):
    """Why the link cut a motion command short."""

    HEARTBEAT_LOST = "service heartbeat lost"
    STATE_SILENT = "state stream silent"
    NOT_FED = "command not fed"


class RobotEnd(Protocol):
    """One robot's protocol inside its link process."""

    #: the newest heartbeat's own stamp (when the service sent it, not when it arrived)
    heartbeat_at: float
    #: the command stream's period errors (seconds late against its schedule), for benches
    period_errors: collections.deque[float]

    async def open(
        self, on_trip: Callable[[WatchdogTrip], None], on_state: StateCallback
    ) -> None: ...

    async def close(self) -> None: ...

    @property
    def damping(self) -> bool:
        """An e-stop is being held."""
        ...

    def count_stale(self) -> int:
        """Count a refused stale command; the count so far."""
        ...

    def trip(self, trip: WatchdogTrip) -> None:
        """Cut the motion short now (zero velocity); reported if one was active."""
        ...

    def send_now(self) -> None:
        """Send what is selected at once (stop must not wait for a tick)."""
        ...

    def clear_motion(self) -> None: ...

    def lower(self) -> None:
        """Stand the robot down after a lost controller (an e-stopped robot stays damped)."""
        ...

    async def stand_up(self) -> None:
        """Stand a lowered robot up before a new controller gets it."""
        ...

    def welcome_info(self) -> dict[str, Any]:
        """What a new controller or observer is told of the robot (address, limits, ...)."""
        ...

    def health(self) -> dict[str, Any]:
        """Counters and rates, as a dict for the HEALTH frame."""
        ...

    def apply(self, f: Frame, reply: Callable[[bytes], None]) -> None:
        """A fresh command frame from the controller (IDLE, MOTION, CLEAR, DAMPING, FEED,
        SEND_NOW, PERIODS, CALL, as the robot takes them); `reply` sends a frame back.
        FrameError for a frame this robot does not take."""
        ...
