"""The Go1 link process's entry point (the shared start, paths and lock: robot_driver/link/).

python -m robot_driver.go1.link_process --socket PATH --settings-json '{...}'
"""

from __future__ import annotations

import sys
from pathlib import Path

from robot_driver.go1.settings import Go1Settings
from robot_driver.link.process import (
    EXIT_BUSY,
    link_dir,
    link_main,
    link_pid,
    socket_path_for,
    spawn_link,
)

__all__ = ["EXIT_BUSY", "MODULE", "link_dir", "link_pid", "main", "socket_path_for", "spawn_link"]

#: What `LinkStarter` runs for a Go1.
MODULE = "robot_driver.go1.link_process"


async def _run(
    settings: Go1Settings, socket: Path, exit_after: float | None, linger: float | None
) -> None:
    from robot_driver.go1.link_server import run_link

    await run_link(settings, socket, exit_after=exit_after, linger=linger)


def main(argv: list[str] | None = None) -> int:
    return link_main(
        argv, "The Go1 link process (see robot_driver/link/server.py).", Go1Settings, _run
    )


if __name__ == "__main__":
    sys.exit(main())
