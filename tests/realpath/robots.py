"""Robots files for tests and benches: named Go1 course emulators on loopback."""

from __future__ import annotations

import socket
from collections.abc import Iterable
from pathlib import Path


def free_port(kind: socket.SocketKind) -> int:
    """A loopback port free now (a robots file needs a fixed one before the emulator starts)."""
    with socket.socket(socket.AF_INET, kind) as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


def free_address() -> tuple[int, str]:
    """A free UDP port and a camera URL on a free TCP port, for an emulator to serve there."""
    camera = f"http://127.0.0.1:{free_port(socket.SOCK_STREAM)}/stream.mjpg"
    return free_port(socket.SOCK_DGRAM), camera


def write_emulator_robots(path: Path, robots: Iterable[tuple[str, int, str]]) -> Path:
    """A robots file of `emulator` robots, each (name, UDP port, camera URL)."""
    path.write_text(
        "\n".join(
            f'[[robot]]\nname = "{name}"\nkind = "emulator"\nport = {port}\ncamera = "{camera}"\n'
            for name, port, camera in robots
        ),
        "utf-8",
    )
    return path
