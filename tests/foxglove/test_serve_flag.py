"""`vlmpc serve --foxglove-port N` as a user starts it: the banner names the view, and a
Foxglove client on that port gets the channels and the robots' health before any episode."""

from __future__ import annotations

import asyncio
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.foxglove.wsproto import foxglove_client
from tests.server.harness import TOKEN, free_socket


def free_port() -> int:
    sock = free_socket()
    port = int(sock.getsockname()[1])
    sock.close()
    return port


@pytest.fixture
def served(tmp_path: Path) -> Iterator[tuple[subprocess.Popen[str], int, list[str]]]:
    port, fox = free_port(), free_port()
    env = {**os.environ, "VLMPC_TOKEN": TOKEN}
    command = [sys.executable, "-m", "server.cli.main", "serve", "--port", str(port)]
    command += ["--data-dir", str(tmp_path), "--foxglove-port", str(fox)]
    process = subprocess.Popen(
        command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    banner: list[str] = []
    assert process.stdout is not None
    try:
        for line in process.stdout:  # bounded by the test timeout
            banner.append(line)
            if "Uvicorn running on" in line:
                break
        yield process, fox, banner
    finally:
        process.terminate()
        process.communicate(timeout=30)


async def test_serve_with_the_flag_streams_health_before_any_episode(
    served: tuple[subprocess.Popen[str], int, list[str]],
) -> None:
    _, port, banner = served
    assert f"Foxglove live view: ws://127.0.0.1:{port}\n" in banner, "".join(banner)
    async with foxglove_client(port) as client:
        assert client.server_info["name"] == "vlmpc"
        await client.advertised({"/head/image", "/tf", "/scene", "/health"})
        await client.subscribe("/health")
        async with asyncio.timeout(30):
            message = await client.next_message()
    assert message.topic == "/health"
    assert {"backend", "status", "ready", "blockers", "checks"} <= set(message.data)
