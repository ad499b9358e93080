"""The Go2 link as the service sees it: a `LinkClient` (robot_driver/link/client.py) that sends
Move motions and operator calls and reads `Go2State`s.

The Move stream, the StopMove at a motion's end, the state readers and the watchdog run in the
Go2's link process (link_server.py). Calls (StandUp, BalanceStand, RecoveryStand, ...) go
through it and come back with the robot's reply code (`call()`).
"""

from __future__ import annotations

import asyncio
import itertools
from dataclasses import asdict, dataclass, fields
from typing import Any

from robot_driver.errors import LinkLostError, NotConnectedError
from robot_driver.go2.link_process import MODULE
from robot_driver.go2.link_state import Go2State, decode_state
from robot_driver.go2.settings import Go2Settings
from robot_driver.link.client import LinkClient
from robot_driver.link.frames import Frame, Kind, call_frame

#: A call's reply comes within the robot's call timeout; this much more for the link's hops.
CALL_SLACK = 1.0


@dataclass(frozen=True, slots=True)
class Go2LinkHealth:
    """The Go2 link's counters and rates (dds_link.py `health()`)."""

    moves_sent: int = 0
    stop_moves_sent: int = 0
    received: int = 0
    low_received: int = 0
    send_rate_hz: float = 0.0
    receive_rate_hz: float = 0.0
    state_age: float | None = None
    low_age: float | None = None
    watchdog_trips: int = 0
    last_trip: str | None = None
    stale_commands: int = 0
    calls: int = 0
    call_errors: int = 0
    send_errors: int = 0
    reply_errors: int = 0
    sport_service: bool = False
    quiet: bool = False

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Go2LinkHealth:
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})


class Go2Link(LinkClient[Go2State, Go2LinkHealth]):
    """A controller's connection to the link process of one Go2."""

    label = "Go2"
    module = MODULE
    hint = "python -m robot_driver.go2.link_process --socket PATH --settings-json JSON"
    _settings: Go2Settings

    def __init__(self, settings: Go2Settings, *args: Any, **kwargs: Any) -> None:
        super().__init__(settings, *args, **kwargs)
        self._seq = itertools.count(1)
        self._calls: dict[int, asyncio.Future[dict[str, Any]]] = {}

    def set_motion(
        self, vx: float, vy: float, vyaw: float, until: float, fed: bool = False
    ) -> None:
        """Stream Move(vx, vy, vyaw) until clock() reaches `until`, then StopMove and zeros."""
        self.set_motion_values((0, 0, 0.0, vx, vy, vyaw), until, fed)

    async def call(self, name: str) -> int:
        """An operator call through the link (StandUp, BalanceStand, RecoveryStand, StandDown,
        StopMove, Damp); the robot's reply code (0: done; 3102 / 3104 when none came)."""
        if self.observing:
            raise NotConnectedError("an observing link cannot command the robot")
        if not self.is_open:
            raise self.lost or NotConnectedError("Go2 link is not open")
        seq = next(self._seq)
        future: asyncio.Future[dict[str, Any]] = asyncio.get_running_loop().create_future()
        self._calls[seq] = future
        try:
            self._write(call_frame(self._clock(), seq, name))
            within = self._settings.call_timeout + CALL_SLACK
            reply = await asyncio.wait_for(future, within)
        except TimeoutError as exc:
            raise LinkLostError(f"the Go2 link did not answer {name} in {within:g} s") from exc
        finally:
            self._calls.pop(seq, None)
        if "error" in reply:
            raise ValueError(str(reply["error"]))
        return int(reply["code"])

    def _on_other(self, f: Frame) -> None:
        if f.kind is not Kind.CALL_REPLY:
            super()._on_other(f)
            return
        reply = f.json()
        future = self._calls.get(int(reply.get("seq", -1)))
        if future is not None and not future.done():
            future.set_result(reply)

    def _lose(self, reason: str) -> None:
        super()._lose(reason)
        for future in self._calls.values():
            if not future.done() and self.lost is not None:
                future.set_exception(self.lost)

    def _decode(self, packet: bytes) -> Go2State:
        return decode_state(packet)

    def _health_of(self, data: dict[str, Any]) -> Go2LinkHealth:
        return Go2LinkHealth.from_dict(data)

    def _no_state(self) -> str:
        return (
            f"no rt/sportmodestate from the Go2 in DDS domain {self._settings.domain} "
            f"on {self._settings.interface}"
        )
