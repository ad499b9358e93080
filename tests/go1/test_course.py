"""The real-robot path in a sim course: Go1Robot (driver + OpenCV on the emulator's MJPEG).

The emulator runs `indoor-1` (seed 0) on loopback; everything the robot does goes through
HighCmd/HighState over UDP and JPEG over HTTP, as with the real Go1 and a network camera.
"""

from __future__ import annotations

import asyncio
import re
import signal
import sys
import time
from collections.abc import AsyncIterator

import numpy as np
import pytest

from planner.skills import load_skill_table
from robot_driver.cameras.opencv import OpenCVCamera
from robot_driver.go1.codec import HighCmd, Mode
from robot_driver.go1.course_emulator import CourseEmulator
from robot_driver.go1.link_server import STATE_FORWARD_HZ
from robot_driver.go1.robot import Go1Robot
from tests.go1.conftest import loopback_settings
from vlmpc_types import Magnitude, Skill

TABLE = load_skill_table("paper")
COURSE, SEED = "indoor-1", 0
#: The issue's bound for stop reaching the robot.
STOP_LATENCY = 0.05


def still(cmd: HighCmd) -> bool:
    return cmd.mode == Mode.WALK and cmd.velocity == (0.0, 0.0) and cmd.yaw_speed == 0.0


def walking(cmd: HighCmd) -> bool:
    return cmd.mode == Mode.WALK and cmd.velocity[0] > 0.0


@pytest.fixture
async def course() -> AsyncIterator[CourseEmulator]:
    async with CourseEmulator(COURSE, SEED, port=0, camera_port=0) as emulator:
        yield emulator


def robot_on(course: CourseEmulator) -> Go1Robot:
    return Go1Robot(
        loopback_settings(course.address[1]),
        camera=OpenCVCamera(course.camera_url),
        name="emulator",
        physical=False,
    )


async def test_walk_small_moves_forward_and_the_couch_stops_it(course: CourseEmulator) -> None:
    walk = TABLE.command(Skill.WALK, Magnitude.SMALL)
    async with robot_on(course) as robot:
        walked_before = course.motion.moving_seconds
        first = await robot.execute(walk)
        assert first.pose_before is not None and first.pose_after is not None
        assert first.moved and not first.stopped
        # 0.4 m/s for the sim seconds the emulated robot walked: 3 s on an idle box; on a
        # loaded one the sim lags the wall clock and catches up under the stop that followed
        walked = course.motion.moving_seconds - walked_before
        assert 1.0 < walked <= 3.0 + 0.1, walked
        assert first.pose_after.x - first.pose_before.x == pytest.approx(0.4 * walked, rel=0.15)
        assert abs(first.pose_after.y - first.pose_before.y) < 0.1
        assert not course.motion.contacts

        # The couch is ~1.65 m from the start: the second Walk Small runs into it.
        samples: list[tuple[float, float, float]] = []  # (time, odometry x, reported vx)
        task = asyncio.create_task(robot.execute(walk))
        await course.emulator.wait_for_command(walking, within=2.0)
        while not task.done():
            state = await robot.driver.link.wait_state(within=1.0)
            last = course.emulator.last_command
            if last is not None and walking(last.cmd):
                samples.append((time.monotonic(), state.position[0], state.velocity[0]))
        second = await task
    assert second.pose_before is not None and second.pose_after is not None
    travelled = second.pose_after.x - second.pose_before.x
    assert 0.1 < travelled < 0.8, "unobstructed it would have gone 1.2 m"
    assert "couch" in course.motion.contacts
    # commanded forward to the end, but for the last second the pose did not change
    end = samples[-1][0]
    pinned = [(x, vx) for t, x, vx in samples if t >= end - 1.0]
    # The link process forwards states at up to STATE_FORWARD_HZ (100): a loaded box gets fewer.
    assert len(pinned) > 0.3 * STATE_FORWARD_HZ
    assert max(x for x, _ in pinned) - min(x for x, _ in pinned) < 0.01
    assert max(abs(vx) for _, vx in pinned) < 0.05
    assert max(vx for _, _, vx in samples) > 0.3, "it did walk before the couch"


async def test_camera_frames_decode_and_change_when_the_robot_turns(
    course: CourseEmulator,
) -> None:
    async with robot_on(course) as robot:
        assert robot.camera is not None
        before = await robot.observe()
        again = await robot.camera.next_frame()
        turn = await robot.execute(TABLE.command(Skill.LEFT, Magnitude.SMALL))
        await robot.camera.next_frame()
        after = await robot.observe()
    height, width = course.sim.head_size[1], course.sim.head_size[0]
    for obs in (before, after):
        assert obs.rgb.shape == (height, width, 3) and obs.rgb.dtype == np.uint8
        assert 20 < float(obs.rgb.mean()) < 235, "a real picture, not a blank frame"
    standing = float(np.abs(again.rgb.astype(int) - before.rgb.astype(int)).mean())
    turned = float(np.abs(after.rgb.astype(int) - before.rgb.astype(int)).mean())
    assert standing < 2.0
    assert turned > 10.0
    assert turn.pose_before is not None and turn.pose_after is not None
    assert turn.pose_before.yaw_change_to(turn.pose_after) == pytest.approx(0.75, rel=0.15)
    assert before.pose is not None and after.pose is not None
    assert after.pose.yaw - before.pose.yaw == pytest.approx(0.75, rel=0.15)


async def test_stop_reaches_the_emulator_within_50_ms_the_body_stops_estop_sinks(
    course: CourseEmulator,
) -> None:
    emulator = course.emulator
    async with robot_on(course) as robot:
        task = asyncio.create_task(robot.execute(TABLE.command(Skill.WALK, Magnitude.LARGE)))
        await emulator.wait_for_command(walking, within=2.0)
        while course.motion.body.vx < 0.3:
            await robot.driver.link.wait_state(within=1.0)
        stopped_seen = asyncio.create_task(emulator.wait_for_command(still, within=2.0))
        await asyncio.sleep(0)  # let the waiter register before the stop goes out
        t0 = time.monotonic()
        await robot.stop()
        seen = await stopped_seen
        result = await asyncio.wait_for(task, 1.0)
        deadline = time.monotonic() + 1.0
        while abs(course.motion.body.vx) > 0.01 and time.monotonic() < deadline:
            await robot.driver.link.wait_state(within=1.0)
        settled = course.motion.world_pose
        for _ in range(100):  # ~0.2 s of states
            await robot.driver.link.wait_state(within=1.0)
        later = course.motion.world_pose
        # e-stop: damping reaches the emulator and the body sinks as far as the sim goes
        await robot.estop()
        await emulator.wait_for_command(lambda c: c.mode == Mode.DAMPING, within=STOP_LATENCY * 4)
        deadline = time.monotonic() + 2.0
        sunk = await robot.driver.link.wait_state(within=1.0)
        while sunk.body_height > 0.2 and time.monotonic() < deadline:
            sunk = await robot.driver.link.wait_state(within=1.0)
    assert seen.at - t0 < STOP_LATENCY
    assert result.stopped and result.seconds < 2.0
    assert abs(course.motion.body.vx) <= 0.01, "the sim body kept moving after the stop"
    assert settled is not None and later is not None and settled.distance_to(later) < 0.005
    assert sunk.mode == Mode.DAMPING and sunk.body_height <= 0.2


async def test_emulate_course_command_serves_protocol_and_camera() -> None:
    proc = await asyncio.create_subprocess_exec(
        sys.executable,
        "-c",
        "from server.cli.go1 import go1_app; go1_app()",
        "emulate",
        "--course",
        COURSE,
        "--port",
        "0",
        "--camera-port",
        "0",
        "--quiet",
        stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.DEVNULL,
    )
    try:
        assert proc.stdout is not None
        lines = [(await asyncio.wait_for(proc.stdout.readline(), 60.0)).decode() for _ in "ab"]
        udp = re.search(r"udp://127\.0\.0\.1:(\d+).* in course indoor-1", lines[0])
        url = re.search(r"(http://127\.0\.0\.1:\d+/stream\.mjpg)", lines[1])
        assert udp and url, lines
        robot = Go1Robot(
            loopback_settings(int(udp.group(1))), camera=OpenCVCamera(url.group(1)), physical=False
        )
        async with robot:
            seen = await robot.observe()
            command = TABLE.command(Skill.WALK, Magnitude.SMALL).with_changes(duration=0.5)
            result = await robot.execute(command)
        assert seen.rgb.shape == (240, 320, 3)
        assert result.pose_after is not None and result.pose_after.x > 0.1
    finally:
        proc.send_signal(signal.SIGINT)
        assert await asyncio.wait_for(proc.wait(), 20.0) == 0
