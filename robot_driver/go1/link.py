"""The Go1 link as the service sees it: a `LinkClient` (robot_driver/link/client.py) that
sends HighCmds and reads full HighStates.

The 500 Hz sender, the state receiver, the watchdog and the last clamp run in the Go1's link
process (`link_server.py`, on the shared `LinkServer`); this keeps the interface the in-process
link had: what to send, the newest full HighState (decoded from the bytes the link forwards),
`health()`, `wait_state()`.
"""

from __future__ import annotations

from typing import Any

from robot_driver.errors import NotConnectedError
from robot_driver.go1.codec import HighCmd, HighState, decoded_state
from robot_driver.go1.frames import cmd_values
from robot_driver.go1.link_health import LinkHealth, WatchdogTrip
from robot_driver.go1.link_process import MODULE
from robot_driver.go1.settings import Go1Settings
from robot_driver.link.client import LinkClient

__all__ = ["Go1Link", "LinkHealth", "WatchdogTrip"]

EMPTY_HEALTH = LinkHealth(0, 0, 0.0, 0.0, 0, 0, 0, 0, 0, 0, 0, None, 0, None)


class Go1Link(LinkClient[HighState, LinkHealth]):
    """A controller's connection to the link process of one Go1."""

    label = "Go1"
    module = MODULE
    hint = "vlmpc go1 link"
    _settings: Go1Settings

    @property
    def local_address(self) -> tuple[str, int]:
        """The link process's UDP address (what the robot answers to)."""
        udp = self.info.get("udp")
        if udp is None:
            raise NotConnectedError("link is not open")
        return str(udp[0]), int(udp[1])

    def set_idle(self, cmd: HighCmd) -> None:
        """The command streamed when nothing else is active (stand still: zero velocity)."""
        self.set_idle_values(cmd_values(cmd))

    def set_motion(self, cmd: HighCmd, until: float, fed: bool = False) -> None:
        """Stream `cmd` until clock() reaches `until` (then idle); `fed` requires feed() calls."""
        self.set_motion_values(cmd_values(cmd), until, fed)

    def set_damping(self, cmd: HighCmd | None) -> None:
        """Stream damping over everything else until called with None."""
        self.damp(cmd is not None)

    def _decode(self, packet: bytes) -> HighState:
        return decoded_state(packet)

    def _health_of(self, data: dict[str, Any]) -> LinkHealth:
        return LinkHealth.from_dict({**EMPTY_HEALTH.as_dict(), **data})

    def _no_state(self) -> str:
        host, port = self._settings.robot_address()
        return f"no valid HighState from {host}:{port}"
