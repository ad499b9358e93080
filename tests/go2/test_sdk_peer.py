"""Unitree's SDK (`unitree_sdk2py`, in its own process: sdk_peer.py) drives the Go2 course
emulator over DDS on loopback: `SportClient` calls get the codes it expects, Move moves the
body and it stops about 1 s after the last Move, `VideoClient.GetImageSample()` gives a JPEG
that `cv2.imdecode` decodes, and `ChannelSubscriber` reads rt/sportmodestate and rt/lowstate.

One course emulator (indoor-1, seed 0; the couch is ~1.65 m ahead) and one peer for the
module, in a DDS domain of their own.
"""

from __future__ import annotations

import asyncio
import base64
import json
import sys
import time
from collections.abc import AsyncIterator, Iterator
from pathlib import Path
from typing import Any

import cv2
import httpx
import numpy as np
import pytest
import pytest_asyncio

from robot_driver.go2.emulator_course import Go2CourseEmulator
from robot_driver.go2.emulator_sport import SportMode
from robot_driver.go2.idl import RpcCode, SportApi
from tests.go2.dds_domains import free_domain

pytestmark = pytest.mark.asyncio(loop_scope="module")

ROOT = Path(__file__).parents[2]
COURSE, SEED = "indoor-1", 0
#: The peer's start (interpreter, SDK, its clients' own waits) and one answer.
START_TIMEOUT, ANSWER_TIMEOUT = 30.0, 15.0


class SdkPeer:
    def __init__(self, process: asyncio.subprocess.Process) -> None:
        self.process = process

    async def ask(self, op: str, **args: Any) -> dict[str, Any]:
        assert self.process.stdin is not None and self.process.stdout is not None
        self.process.stdin.write((json.dumps({"op": op, **args}) + "\n").encode())
        await self.process.stdin.drain()
        line = await asyncio.wait_for(self.process.stdout.readline(), ANSWER_TIMEOUT)
        answer: dict[str, Any] = json.loads(line)
        assert "error" not in answer, answer["error"]
        return answer


@pytest.fixture(scope="module")
def domain() -> Iterator[int]:
    with free_domain() as d:
        yield d


@pytest_asyncio.fixture(scope="module", loop_scope="module")
async def course(domain: int) -> AsyncIterator[Go2CourseEmulator]:
    async with Go2CourseEmulator(COURSE, SEED, domain=domain, http_port=0) as emulator:
        yield emulator


@pytest_asyncio.fixture(scope="module", loop_scope="module")
async def peer(course: Go2CourseEmulator, domain: int) -> AsyncIterator[SdkPeer]:
    process = await asyncio.create_subprocess_exec(
        sys.executable,
        "-m",
        "tests.go2.sdk_peer",
        str(domain),
        cwd=ROOT,
        stdin=asyncio.subprocess.PIPE,
        stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.DEVNULL,
    )
    assert process.stdout is not None and process.stdin is not None
    try:
        ready = await asyncio.wait_for(process.stdout.readline(), START_TIMEOUT)
        assert json.loads(ready) == {"ready": True}
        yield SdkPeer(process)
    finally:
        process.stdin.close()
        try:
            await asyncio.wait_for(process.wait(), 5.0)
        except TimeoutError:
            process.kill()
            await process.wait()


async def test_sport_client_calls_get_code_0_and_unserved_ids_3203(
    course: Go2CourseEmulator, peer: SdkPeer
) -> None:
    sport = course.emulator.sport
    for name, mode in (
        ("StandUp", SportMode.JOINT_LOCK),
        ("BalanceStand", SportMode.BALANCE_STAND),
        ("StopMove", SportMode.BALANCE_STAND),
        ("Damp", SportMode.DAMPING),
        ("RecoveryStand", SportMode.BALANCE_STAND),
    ):
        assert await peer.ask("call", name=name) == {"code": RpcCode.OK}, name
        assert sport.mode is mode, name
    assert (await peer.ask("call", name="FrontFlip"))["code"] == RpcCode.SERVER_API_NOT_IMPL
    served = [h.api_id for h in sport.handled]
    assert served[-6:] == [1004, 1002, 1003, 1001, 1006, SportApi.FRONT_FLIP]
    # The settings calls a driver may make, with the SDK's own parameters.
    for name, args in (
        ("SpeedLevel", [1]),
        ("Euler", [0.1, 0.0, 0.0]),
        ("SwitchJoystick", [False]),
        ("ClassicWalk", [True]),
        ("FreeWalk", []),
        ("AutoRecoverySet", [False]),
    ):
        assert (await peer.ask("call", name=name, args=args))["code"] == RpcCode.OK, name
    assert (await peer.ask("call", name="AutoRecoveryGet"))["code"] == [0, False]
    assert (sport.speed_level, sport.joystick, sport.classic_walk) == (1, False, True)


async def test_move_walks_the_body_and_it_stops_about_1_s_after_the_last_move(
    course: Go2CourseEmulator, peer: SdkPeer
) -> None:
    emulator = course.emulator
    assert (await peer.ask("call", name="BalanceStand"))["code"] == 0
    start = course.motion.world_pose
    assert start is not None
    moved = await peer.ask("move", x=0.4, y=0.0, z=0.0, seconds=0.5, hz=20.0)
    assert moved["codes"] == [0] and moved["sent"] >= 5
    last_move = moved["last_move_wall"]
    walking = emulator.sport.handled[-1]
    assert walking.api_id == SportApi.MOVE and walking.noreply
    assert json.loads(walking.parameter) == {"x": 0.4, "y": 0.0, "z": 0.0}
    assert emulator.body.vx > 0.2, "it walks while Moves come"
    # Now no more Moves: it walks on for about 1 s, then stands.
    deadline = time.monotonic() + 3.0
    while abs(emulator.body.vx) > 0.02:
        assert time.monotonic() < deadline, "the body never stopped"
        emulator.state_sent.clear()
        await asyncio.wait_for(emulator.state_sent.wait(), 1.0)
    stopped = time.time()
    assert 0.9 < stopped - last_move < 1.6
    end = course.motion.world_pose
    assert end is not None
    assert 0.35 < end.x - start.x < 0.8  # 0.4 m/s for about 1.5 s
    state = emulator.last_state
    assert state is not None and state.mode == SportMode.BALANCE_STAND


async def test_video_client_gets_a_jpeg_of_the_head_camera(
    course: Go2CourseEmulator, peer: SdkPeer
) -> None:
    answer = await peer.ask("image")
    assert answer["code"] == RpcCode.OK
    jpeg = base64.b64decode(answer["jpeg"])
    assert jpeg[:2] == b"\xff\xd8"
    image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert image is not None
    width, height = course.sim.head_size
    assert image.shape == (height, width, 3)
    assert 20 < float(image.mean()) < 235, "a real picture, not a blank frame"
    assert course.emulator.video is not None and course.emulator.video.served >= 1


async def test_channel_subscriber_reads_sportmodestate_and_lowstate(
    course: Go2CourseEmulator, peer: SdkPeer
) -> None:
    state = await peer.ask("read", topic="rt/sportmodestate", count=20)
    assert state["count"] == 20
    last = state["last"]
    assert last["mode"] == SportMode.BALANCE_STAND
    assert len(last["path_point"]) == 10 and len(last["foot_position_body"]) == 12
    assert last["body_height"] == pytest.approx(0.31, abs=0.03)
    assert last["position"][0] == pytest.approx(course.emulator.body.x, abs=0.02)
    low = await peer.ask("read", topic="rt/lowstate", count=10)
    assert low["count"] == 10
    bms = low["last"]["bms_state"]
    assert bms["soc"] == 90 and bms["cell_vol"][:8] == [3900] * 8
    assert low["last"]["power_v"] == pytest.approx(31.2)
    assert len(low["last"]["motor_state"]) == 20
    assert low["last"]["imu_state"]["rpy"][:2] == [0.0, 0.0]


async def test_the_referee_answers_on_http(
    course: Go2CourseEmulator,
) -> None:
    async with httpx.AsyncClient() as client:
        verdict = (await client.get(course.referee_url, timeout=5.0)).json()
    assert verdict["course"] == COURSE and verdict["seed"] == SEED
    assert verdict["reached"] is False and verdict["distance_m"] > verdict["radius_m"]
    assert verdict["sim_seconds"] > 0
