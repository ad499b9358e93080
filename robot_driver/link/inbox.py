"""What a robot's link process forwards to its controller: the newest state and the health.

The state arrives as the bytes the robot's end forwarded; they are decoded (`decode`) only when
read, and at most once per state (the link forwards far more states than a controller reads).
"""

from __future__ import annotations

import asyncio
import functools
from collections.abc import Callable
from typing import Any, Generic, TypeVar

from robot_driver.link.frames import Frame, parse_state

T = TypeVar("T")
H = TypeVar("H")


class LinkInbox(Generic[T, H]):
    """The newest state (with when the link received it) and the newest health."""

    def __init__(
        self,
        clock: Callable[[], float],
        decode: Callable[[bytes], T],
        health_of: Callable[[dict[str, Any]], H],
    ) -> None:
        """`decode`: state bytes -> the robot's state; `health_of`: a HEALTH frame's dict (maybe
        empty: none has come yet) -> the robot's health figures."""
        self._clock = clock
        self._decode = functools.lru_cache(maxsize=1)(decode)
        self._health_of = health_of
        self._packet: bytes | None = None
        self._state_at: float | None = None
        self._health_data: dict[str, Any] = {}
        #: set on every state, and when the connection is dropped (waiters then look why)
        self.changed = asyncio.Event()

    def on_state(self, f: Frame) -> None:
        self._state_at, self._packet = parse_state(f)
        self.changed.set()

    def on_health(self, f: Frame) -> None:
        self._health_data = f.json()

    @property
    def state(self) -> T | None:
        """The newest state the link forwarded, decoded."""
        return None if self._packet is None else self._decode(self._packet)

    def state_age(self) -> float | None:
        """Seconds since the link received the newest state (one clock for both processes)."""
        return None if self._state_at is None else self._clock() - self._state_at

    def health(self) -> H:
        """The link process's counters and rates (<= 0.1 s old), with the state age as of now."""
        return self._health_of({**self._health_data, "state_age": self.state_age()})

    def health_data(self) -> dict[str, Any]:
        """The newest HEALTH frame as sent (heartbeat age, lowered, damping, ...)."""
        return dict(self._health_data)
