"""The Go1's end of its link process: the UDP link (`UdpLink`, 500 Hz) as a `RobotEnd`.

    service (Go1Link) ──frames──► LinkServer (robot_driver/link/server.py) ──Go1End──► Go1

What is the Go1's own: the frames carry HighCmds (IDLE, MOTION, ...), a lost controller's robot
is lowered with mode 5 (stand down) and a new controller's stood up with mode 6 then mode 0,
and a controller is told the link's UDP address and the limits it clamps to.
"""

from __future__ import annotations

import asyncio
import collections
from collections.abc import Callable
from pathlib import Path
from typing import Any

from robot_driver.go1.codec import HighCmd, Mode
from robot_driver.go1.frames import parse_cmd, parse_motion
from robot_driver.go1.settings import Go1Settings
from robot_driver.go1.udp_link import UdpLink
from robot_driver.link.end import StateCallback, WatchdogTrip
from robot_driver.link.frames import Frame, FrameError, Kind, floats_frame, parse_flag
from robot_driver.link.server import STATE_FORWARD_HZ, LinkServer

__all__ = ["STATE_FORWARD_HZ", "Go1End", "run_link"]

#: Standing up a lowered robot (mode 6) before a new controller gets it.
STAND_UP_SECONDS = 1.5


class Go1End:
    """`UdpLink` as the link server's robot end."""

    def __init__(self, settings: Go1Settings) -> None:
        self.settings = settings
        self.udp = UdpLink(settings)
        self.period_errors: collections.deque[float] = self.udp.period_errors

    @property
    def heartbeat_at(self) -> float:
        return self.udp.heartbeat_at

    @heartbeat_at.setter
    def heartbeat_at(self, value: float) -> None:
        self.udp.heartbeat_at = value

    async def open(self, on_trip: Callable[[WatchdogTrip], None], on_state: StateCallback) -> None:
        await self.udp.open(on_trip=on_trip, on_state=on_state)

    async def close(self) -> None:
        await self.udp.close()

    @property
    def damping(self) -> bool:
        return self.udp.damping

    def count_stale(self) -> int:
        self.udp.counters.stale_commands += 1
        return self.udp.counters.stale_commands

    def trip(self, trip: WatchdogTrip) -> None:
        self.udp.trip(trip)

    def send_now(self) -> None:
        self.udp.send_now()

    def clear_motion(self) -> None:
        self.udp.clear_motion()

    def lower(self) -> None:
        if not self.udp.damping:
            self.udp.set_idle(HighCmd(mode=Mode.STAND_DOWN))
            self.udp.send_now()

    async def stand_up(self) -> None:
        self.udp.set_idle(HighCmd(mode=Mode.STAND_UP))
        await asyncio.sleep(STAND_UP_SECONDS)  # the robot's own stand-up takes this long
        self.udp.set_idle(HighCmd())

    def welcome_info(self) -> dict[str, Any]:
        host, port = self.udp.local_address
        return {
            "udp": [host, port],
            "robot": list(self.udp.robot),
            "limits": self.settings.limits.model_dump(mode="json"),
        }

    def health(self) -> dict[str, Any]:
        return self.udp.health().as_dict()

    def apply(self, f: Frame, reply: Callable[[bytes], None]) -> None:
        udp = self.udp
        match f.kind:
            case Kind.IDLE:
                udp.set_idle(parse_cmd(f))
            case Kind.MOTION:
                cmd, until, fed = parse_motion(f)
                udp.set_motion(cmd, until, fed)
            case Kind.CLEAR:
                udp.clear_motion()
            case Kind.DAMPING:
                udp.set_damping(parse_flag(f))
            case Kind.FEED:
                udp.feed()
            case Kind.SEND_NOW:
                udp.send_now()
            case Kind.PERIODS:
                values = list(udp.period_errors)
                if parse_flag(f):
                    udp.period_errors.clear()
                reply(floats_frame(Kind.PERIODS_REPLY, values))
            case _:
                raise FrameError(f"{f.kind.name} is not a Go1 controller frame")


async def run_link(
    settings: Go1Settings,
    socket_path: Path,
    *,
    exit_after: float | None,
    linger: float | None,
) -> None:
    """Serve the Go1 link until a signal or an exit time (LinkLockError, robot_driver/link/
    lock.py, if one already runs)."""
    server = LinkServer(
        Go1End(settings), settings, socket_path, exit_after=exit_after, linger=linger
    )
    await server.run()
