"""Where a robot's link process listens, how the service starts one, and its entry point.

    python -m robot_driver.go1.link_process --socket PATH --settings-json '{...}'
    python -m robot_driver.go2.link_process --socket PATH --settings-json '{...}'

(each robot's `link_process` module calls `link_main` with its settings type and its server;
`vlmpc go1 link` runs the same server by hand.) A started process gets its own session and
process group, so a signal to the service's group (Ctrl-C, a supervisor's kill) or the death
of the service does not take it along; its output goes to a log file next to its socket, not
to the service's pipes (which die with the service).
"""

from __future__ import annotations

import argparse
import asyncio
import hashlib
import logging
import os
import subprocess
import sys
import tempfile
import threading
from collections.abc import Callable, Coroutine
from pathlib import Path
from typing import Any, TypeVar

from robot_driver.link.settings import LinkSettings

log = logging.getLogger(__name__)

#: Exit code when another link process already serves this robot.
EXIT_BUSY = 3


def link_dir() -> Path:
    """A folder only this user can enter (sockets, lock files, logs)."""
    return Path(tempfile.gettempdir()) / f"vlmpc-{os.getuid()}"


def socket_path_for(settings: LinkSettings) -> Path:
    """The link socket of this robot: `link_socket`, else one per robot (`link_name()`)."""
    if settings.link_socket:
        return Path(settings.link_socket)
    name = settings.link_name()
    if len(name) > 64:  # AF_UNIX paths are short (108 bytes)
        kind = name.split("-", 1)[0]
        name = f"{kind}-{hashlib.sha1(name.encode()).hexdigest()[:16]}"
    return link_dir() / f"{name}.sock"


def lock_path(socket_path: Path) -> Path:
    return socket_path.parent / (socket_path.name + ".lock")


def log_path(socket_path: Path) -> Path:
    return socket_path.parent / (socket_path.name + ".log")


def link_pid(socket_path: Path) -> int | None:
    """The pid the running link process wrote into its lock file (None: none written)."""
    try:
        text = lock_path(socket_path).read_text().strip()
    except FileNotFoundError:
        return None
    return int(text) if text.isdigit() else None


def spawn_link(module: str, settings: LinkSettings, socket_path: Path) -> subprocess.Popen[bytes]:
    """Start `python -m module` (a robot's link process) for `settings`' robot on
    `socket_path` (returns at once)."""
    socket_path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    log_file = log_path(socket_path).open("ab")
    try:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                module,
                "--socket",
                str(socket_path),
                "--settings-json",
                settings.model_dump_json(),
                "--exit-after",
                str(settings.link_exit_after),
                "--linger",
                str(settings.link_linger),
            ],
            stdin=subprocess.DEVNULL,
            stdout=log_file,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            close_fds=True,
        )
    finally:
        log_file.close()
    # It outlives controllers but is our child while we live: reap it when it exits.
    threading.Thread(target=proc.wait, name=f"link-reaper-{proc.pid}", daemon=True).start()
    return proc


S = TypeVar("S", bound=LinkSettings)


def link_main(
    argv: list[str] | None,
    description: str,
    settings_type: type[S],
    run: Callable[[S, Path, float | None, float | None], Coroutine[Any, Any, None]],
) -> int:
    """A link process's entry point: parse the arguments `spawn_link` gives, serve with `run`
    (settings, socket, exit_after, linger) until it returns; EXIT_BUSY when another link
    process holds this robot's lock."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--socket", type=Path, required=True)
    parser.add_argument("--settings-json", required=True)
    parser.add_argument("--exit-after", type=float, default=60.0)
    parser.add_argument("--linger", type=float, default=5.0)
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO, format="%(asctime)s %(process)d %(name)s %(levelname)s %(message)s"
    )
    from robot_driver.link.lock import LinkLockError

    # The sender thread needs the GIL on time; the default 5 ms switch interval is too long.
    sys.setswitchinterval(0.0005)
    settings = settings_type.model_validate_json(args.settings_json)
    try:
        asyncio.run(run(settings, args.socket, args.exit_after, args.linger))
    except LinkLockError as exc:
        log.warning("%s", exc)
        return EXIT_BUSY
    return 0
