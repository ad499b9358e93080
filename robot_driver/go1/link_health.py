"""What the Go1 link counts, and the health figures it reports from the counts.

The sender thread and the state receiver keep a `LinkCounters` of their link; `health()` turns
it into a `LinkHealth` for dashboards and health checks (sent over the link socket as a dict).
"""

from __future__ import annotations

import collections
from dataclasses import asdict, dataclass, fields
from typing import Any

from robot_driver.go1.codec import PacketFault
from robot_driver.go1.crc import CrcVariant
from robot_driver.link.end import WatchdogTrip

__all__ = ["LinkCounters", "LinkHealth", "WatchdogTrip"]

#: Window for the packets-per-second figures.
RATE_WINDOW = 1.0


@dataclass(frozen=True, slots=True)
class LinkHealth:
    """Counters and rates of the link, for dashboards and health checks."""

    sent: int
    received: int
    send_rate_hz: float
    receive_rate_hz: float
    crc_errors: int
    short_packets: int
    foreign_packets: int
    oversized_packets: int
    scrambled_crc: int
    plain_crc: int
    send_errors: int
    state_age: float | None
    watchdog_trips: int
    last_trip: str | None
    #: Commands the link refused because their heartbeat stamp was stale.
    stale_commands: int = 0

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> LinkHealth:
        """From `as_dict()` output (unknown keys ignored: a newer link may send more)."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})


class LinkCounters:
    """Packets sent and received, faults by kind (`PacketFault` and `CrcVariant` values,
    `foreign_sender`, `oversized`), send errors, watchdog trips and refused stale commands."""

    def __init__(self) -> None:
        self.sent = 0
        self.received = 0
        self.faults: collections.Counter[str] = collections.Counter()
        self.send_errors = 0
        self.trips = 0
        self.last_trip: str | None = None
        self.stale_commands = 0
        self.send_times: collections.deque[float] = collections.deque(maxlen=4000)
        self.recv_times: collections.deque[float] = collections.deque(maxlen=4000)

    def health(self, now: float, state_at: float | None) -> LinkHealth:
        faults = self.faults
        return LinkHealth(
            sent=self.sent,
            received=self.received,
            send_rate_hz=_rate(self.send_times, now),
            receive_rate_hz=_rate(self.recv_times, now),
            crc_errors=faults[PacketFault.BAD_CRC.value],
            short_packets=faults[PacketFault.SHORT.value],
            foreign_packets=faults[PacketFault.BAD_HEAD.value] + faults["foreign_sender"],
            oversized_packets=faults["oversized"],
            scrambled_crc=faults[CrcVariant.SCRAMBLED.value],
            plain_crc=faults[CrcVariant.PLAIN.value],
            send_errors=self.send_errors,
            state_age=None if state_at is None else now - state_at,
            watchdog_trips=self.trips,
            last_trip=self.last_trip,
            stale_commands=self.stale_commands,
        )


def _rate(times: collections.deque[float], now: float) -> float:
    count = 0
    # tuple() copies in C under the GIL, so the sender thread's appends cannot interleave.
    for t in reversed(tuple(times)):
        if now - t > RATE_WINDOW:
            break
        count += 1
    return count / RATE_WINDOW
