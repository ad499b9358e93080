"""`vlmpc mcp` over stdio, started by the MCP SDK's client as an agent host starts it, against a
real `vlmpc serve` child process; and the pre-flight refusal of a physical robot (the course
emulator with a low battery, over UDP) read through the tools."""

from __future__ import annotations

import base64
import tempfile
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcp_types import ImageContent

from robot_driver.go1.codec import Mode
from robot_driver.go1.emulated_health import EmulatedHealth
from tests.health.conftest import rig
from tests.mcp.peers import call, http_session, refused, stdio_session
from tests.mcp.test_http_tools import TOOLS
from tests.server.harness import TOKEN
from tests.server.serve_process import ServeProcess


@pytest.fixture
def served(tmp_path: Path) -> Iterator[ServeProcess]:
    process = ServeProcess(tmp_path / "service")
    try:
        yield process
    finally:
        process.terminate()


async def test_stdio_follows_a_sim_episode_to_its_end(served: ServeProcess, tmp_path: Path) -> None:
    env = {"VLMPC_TOKEN": TOKEN, "VLMPC_DATA_DIR": str(tmp_path / "client")}
    with tempfile.TemporaryFile("w+") as errlog:
        async with stdio_session(served.url, env, errlog) as session:
            assert {t.name for t in (await session.list_tools()).tools} == TOOLS
            started = await call(
                session,
                "start_episode",
                course="indoor-2",
                method="offline",
                seed=1,
                budget_s=4.0,
                realtime=False,
            )
            episode = await call(session, "get_episode", episode_id=started["id"])
            # follow it as an agent does, one atomic read after another (bounded)
            for _ in range(2000):
                if episode["ended"]:
                    break
                episode = await call(session, "get_episode", episode_id=started["id"])
            assert episode["ended"] and episode["state"] in ("timed_out", "succeeded"), episode
            result = await session.call_tool("get_frame", {"episode_id": started["id"]})
        errlog.seek(0)
        assert TOKEN not in errlog.read()
    image = result.content[0]
    assert isinstance(image, ImageContent) and image.mime_type == "image/jpeg"
    decoded = cv2.imdecode(np.frombuffer(base64.b64decode(image.data), np.uint8), 1)
    assert decoded is not None and decoded.ndim == 3


async def test_stdio_without_a_token_refuses_what_moves_the_robot(
    served: ServeProcess, tmp_path: Path
) -> None:
    env = {"VLMPC_DATA_DIR": str(tmp_path / "no-token-here")}
    with tempfile.TemporaryFile("w+") as errlog:
        async with stdio_session(served.url, env, errlog) as session:
            courses = await call(session, "list_courses")  # reading needs no token
            assert courses["courses"]
            start = await refused(session, "start_episode", course="indoor-1")
            stop = await refused(session, "estop")
        errlog.seek(0)
        assert "no API token" in errlog.read()
    assert "not authorised (401)" in start and "nothing was done to the robot" in start
    assert "not authorised (401)" in stop


async def test_a_failed_preflight_comes_back_as_a_readable_refusal(tmp_path: Path) -> None:
    async with (
        rig(tmp_path, EmulatedHealth(battery_soc=20)) as (course, live),
        http_session(live.url, TOKEN) as session,
    ):
        health = await call(session, "robot_health", method="offline")
        emulator = next(r for r in health if r["backend"] == "emulator")
        assert not emulator["ready"] and len(emulator["blockers"]) == 2
        text = await refused(session, "start_episode", backend="emulator", method="offline")
        listed = (await live.client.get("/api/episodes")).json()["episodes"]
        walked = [c for c in course.emulator.history if c.cmd.mode == Mode.WALK]
    assert "refused (409)" in text
    assert "- failed check battery:" in text and "20 %" in text
    assert "- failed check depth:" in text
    assert listed == []  # nothing was created
    assert all(c.cmd.velocity == (0.0, 0.0) for c in walked)  # the robot never walked
