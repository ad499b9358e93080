"""The Go2 link process's entry point (the shared start, paths and lock: robot_driver/link/).

python -m robot_driver.go2.link_process --socket PATH --settings-json '{...}'
"""

from __future__ import annotations

import sys
from pathlib import Path

from robot_driver.go2.settings import Go2Settings
from robot_driver.link.process import link_main

#: What `LinkStarter` runs for a Go2.
MODULE = "robot_driver.go2.link_process"


async def _run(
    settings: Go2Settings, socket: Path, exit_after: float | None, linger: float | None
) -> None:
    from robot_driver.go2.link_server import run_link

    await run_link(settings, socket, exit_after=exit_after, linger=linger)


def main(argv: list[str] | None = None) -> int:
    return link_main(argv, "The Go2 link process (robot_driver/link/server.py).", Go2Settings, _run)


if __name__ == "__main__":
    sys.exit(main())
