"""A stop under load reaches the Go1 link process before the API handles the request (issue
29): with viewers watching (one of them stalled), the frames that stop the robot are written
to the link's socket before the stop's handler starts, and the emulator then sees zero velocity.

Behaviour, not timing: what the service had written to the link when the handler began.
Real parts: the link process, the Go1 emulator on loopback UDP, uvicorn, WebSocket viewers.
"""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from robot_driver.go1.codec import HighCmd
from robot_driver.go1.emulator import Go1Emulator
from robot_driver.go1.link import Go1Link
from robot_driver.link.frames import Kind
from server.events import SkillStartedEvent
from server.runner.manager import EpisodeManager
from tests.faults.conftest import fault_settings
from tests.faults.rig import Go1Lab
from tests.server.fakes import walk
from tests.server.harness import LiveServer, live_server, next_event
from tests.server.wsclient import connect, read_raw, stalled_socket
from vlmpc_types import Magnitude


def still(cmd: HighCmd) -> bool:
    return cmd.velocity == (0.0, 0.0) and cmd.yaw_speed == 0.0


@pytest.fixture
async def rig(tmp_path: Path) -> AsyncIterator[tuple[LiveServer, Go1Lab]]:
    lab = Go1Lab(script=[walk(Magnitude.LARGE)])
    async with live_server(fault_settings(tmp_path / "data"), lab) as server:
        yield server, lab


async def test_a_stop_under_load_reaches_the_link_before_its_handler_runs(
    rig: tuple[LiveServer, Go1Lab], monkeypatch: pytest.MonkeyPatch
) -> None:
    server, lab = rig
    written: list[str] = []
    real_write = Go1Link._write

    def write(link: Go1Link, data: bytes) -> None:
        written.append(Kind(data[4]).name)
        real_write(link, data)

    monkeypatch.setattr(Go1Link, "_write", write)
    manager: EpisodeManager = server.app_state().manager
    real_stop = manager.stop
    at_handler: list[list[str]] = []

    async def stop(episode_id: str, *, estop: bool = False) -> None:
        at_handler.append(list(written))
        await real_stop(episode_id, estop=estop)

    monkeypatch.setattr(manager, "stop", stop)
    subscription = server.app_state().bus.subscribe()
    async with Go1Emulator(port=0) as emulator:
        lab.emulator = emulator
        try:
            created = await server.create(backend="go1emu", method="scripted")
            episode = str(created["id"])
            path = f"/ws/episodes/{episode}"
            async with stalled_socket(server.url, path):
                viewers = [await connect(f"{server.ws_url}{path}") for _ in range(3)]
                readers = [asyncio.create_task(read_raw(ws)) for ws in viewers]
                await next_event(subscription, SkillStartedEvent, within=20)
                await emulator.wait_for_command(lambda cmd: cmd.velocity[0] > 0.0, within=10)
                halted = asyncio.ensure_future(emulator.wait_for_command(still, within=10))
                stopped = await server.control(episode, "stop")
                await halted
                final = await server.wait_ended(episode, within=30)
                async with asyncio.timeout(30):
                    seen = await asyncio.gather(*readers)
        finally:
            subscription.close()

    (before,) = at_handler
    last_motion = max(i for i, kind in enumerate(before) if kind == "MOTION")
    assert {"CLEAR", "SEND_NOW"} <= set(before[last_motion:]), before[-8:]
    # (The answer may come before the end is written on a loaded machine: stop() waits 2 s.)
    assert stopped["state"] in ("running", "stopped")
    assert final["state"] == "stopped" and final["end_reason"] == "operator stop"
    assert all(v.close_code == 1000 for v in seen)
