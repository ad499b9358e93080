"""A stop comes first (issue 29): the robot is told before the API handles the request, with or
without the token's say-so only as it allows, and slow or dead viewers delay neither the stop
nor a viewer that keeps up.

Behaviour, not timing: the tests check what had happened when the stop's handler began (the
robot already stopped), and what every party saw in the end. Real parts: uvicorn on loopback
in the test's loop, `websockets` viewers, raw TCP sockets for the stalled and the dead viewer.
"""

from __future__ import annotations

import asyncio
import base64
import socket
import struct
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import pytest

from server.runner.manager import EpisodeManager
from tests.server.fakes import walk
from tests.server.harness import Lab, LiveServer, live_server, make_settings
from tests.server.test_fanout import check_viewer, published
from tests.server.wsclient import connect, read_raw, stalled_socket
from vlmpc_types import Magnitude


@pytest.fixture
async def live(tmp_path: Path) -> AsyncIterator[LiveServer]:
    # Walk Large is 7 s: at time scale 1 the fake robot is mid-skill when each stop lands.
    lab = Lab(time_scale=1.0, script=[walk(Magnitude.LARGE)])
    async with live_server(make_settings(tmp_path), lab) as server:
        yield server


class HandlerWatch:
    """Records, when the stop handlers reach the manager, what the newest robot had been told:
    (handler, stops, e-stops)."""

    def __init__(self, server: LiveServer, monkeypatch: pytest.MonkeyPatch) -> None:
        self.seen: list[tuple[str, int, int]] = []
        manager: EpisodeManager = server.app_state().manager
        real_stop, real_all = manager.stop, manager.stop_all
        robots = server.lab.robots

        async def stop(episode_id: str, *, estop: bool = False) -> None:
            self.seen.append(("stop", *self._told(robots)))
            await real_stop(episode_id, estop=estop)

        async def stop_all() -> list[str]:
            self.seen.append(("stop-all", *self._told(robots)))
            return await real_all()

        monkeypatch.setattr(manager, "stop", stop)
        monkeypatch.setattr(manager, "stop_all", stop_all)

    @staticmethod
    def _told(robots: list[Any]) -> tuple[int, int]:
        return len(robots[-1].stops), len(robots[-1].estops)


async def _walking(server: LiveServer, **body: Any) -> str:
    created = await server.create(backend="fake", method="scripted", **body)
    robot = server.lab.robots[-1]
    await asyncio.wait_for(robot.started.wait(), 30)
    return str(created["id"])


async def test_the_robot_hears_a_stop_before_the_api_handles_it(
    live: LiveServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    watch = HandlerWatch(live, monkeypatch)
    # Without the token: refused, and nobody told the robot anything.
    episode = await _walking(live)
    robot = live.lab.robots[-1]
    refused = await live.client.post(f"/api/episodes/{episode}/stop")
    assert refused.status_code == 401
    assert robot.stops == [] and robot.moving
    # With it: the robot was stopped when the handler began, and the episode ends stopped.
    await live.control(episode, "stop")
    assert watch.seen == [("stop", 1, 0)]
    stopped = await live.wait_ended(episode)
    assert stopped["state"] == "stopped" and stopped["end_reason"] == "operator stop"
    # The e-stop: damping first, then the handler.
    episode = await _walking(live)
    await live.control(episode, "estop")
    assert watch.seen[-1] == ("stop", 0, 1)
    estopped = await live.wait_ended(episode)
    assert estopped["state"] == "stopped" and estopped["end_reason"] == "e-stop"
    # Stop-all: every running robot first.
    episode = await _walking(live)
    answer = await live.client.post("/api/stop-all", headers=live.auth)
    assert answer.status_code == 200, answer.text
    assert watch.seen[-2:] == [("stop-all", 1, 0), ("stop", 1, 0)]  # stop-all stops each
    assert [e["id"] for e in answer.json()["stopped"]] == [episode]
    await live.wait_ended(episode)
    # A stop for an episode that is not running is the handler's to refuse, as before.
    again = await live.client.post(f"/api/episodes/{episode}/stop", headers=live.auth)
    assert again.status_code == 200 and again.json()["state"] == "stopped"
    missing = await live.client.post("/api/episodes/nope/stop", headers=live.auth)
    assert missing.status_code == 404


def dead_viewer(base_url: str, path: str) -> None:
    """A viewer whose machine vanished: the handshake, then a reset (RST, no close frame)."""
    host, port = base_url.removeprefix("http://").split(":")
    key = base64.b64encode(b"vlmpc dead viewr").decode()
    request = (
        f"GET {path} HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
        f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
    )
    with socket.create_connection((host, int(port))) as sock:
        sock.sendall(request.encode("ascii"))
        assert sock.recv(4096).startswith(b"HTTP/1.1 101")
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))


async def test_slow_and_dead_viewers_delay_neither_the_stop_nor_a_fast_viewer(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Big noisy frames (about 240 kB each) at a fast pace: the stalled viewer backs up at once.
    lab = Lab(time_scale=0.002, frame_size=(640, 480), script=[walk(Magnitude.LARGE)])
    async with live_server(make_settings(tmp_path, budget_s=3000.0), lab) as server:
        watch = HandlerWatch(server, monkeypatch)
        bus = server.app_state().bus
        reference = bus.subscribe(maxsize=100_000)
        created = await server.create(backend="fake", method="scripted")
        episode = str(created["id"])
        await server.control(episode, "pause")
        path = f"/ws/episodes/{episode}"
        async with stalled_socket(server.url, path):
            await asyncio.to_thread(dead_viewer, server.url, path)
            fast = await connect(f"{server.ws_url}{path}", max_size=None)
            reader = asyncio.create_task(read_raw(fast))
            await server.control(episode, "resume")
            # Steps go on while the stalled viewer's queue fills and the dead one is found out.
            recorded = bus.subscribe(episode, maxsize=100_000)
            for _ in range(20):
                while (await asyncio.wait_for(recorded.get(), 30)).type != "step":
                    pass
            recorded.close()
            await server.control(episode, "stop")
            stopped = await server.wait_ended(episode)
            async with asyncio.timeout(30):
                viewer = await reader
        events = await published(reference, episode)

    assert stopped["state"] == "stopped" and stopped["step_count"] >= 20
    assert watch.seen == [("stop", 1, 0)]  # the robot was told before the handler ran
    assert viewer.close_code == 1000
    check_viewer(viewer, events)  # every event after its snapshot, in order, to the end
    assert any(getattr(e, "state", None) == "stopped" for e in events)
