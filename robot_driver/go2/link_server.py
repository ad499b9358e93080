"""The Go2's link process: the shared `LinkServer` (robot_driver/link/server.py) with the DDS
end (`DdsLink`): Move at 20 Hz, StopMove then zero Move when the service dies or stalls, one
controller, watch-only observers, StandDown after a lost controller and StandUp + BalanceStand
for the next one."""

from __future__ import annotations

from pathlib import Path

from robot_driver.go2.dds_link import DdsLink
from robot_driver.go2.settings import Go2Settings
from robot_driver.link.server import LinkServer


async def run_link(
    settings: Go2Settings,
    socket_path: Path,
    *,
    exit_after: float | None,
    linger: float | None,
) -> None:
    """Serve the Go2 link until a signal or an exit time (LinkLockError if one already runs)."""
    server = LinkServer(
        DdsLink(settings), settings, socket_path, exit_after=exit_after, linger=linger
    )
    await server.run()
