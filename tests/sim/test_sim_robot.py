"""The `Robot` contract as the sim implements it: determinism, stop, cancel, pacing, frames."""

from __future__ import annotations

import asyncio
import math
import time

import pytest

from planner.skills import SkillTable
from robot_driver.errors import NotConnectedError
from robot_driver.sim import LiveFrame, SimRobot
from robot_driver.sim import robot_model as rm
from robot_driver.sim.robot_model import MIN_HEIGHT
from tests.sim.conftest import MakeRobot, command, run_plan
from vlmpc_types import Gait, Magnitude, Pose, Skill, SkillCommand

RANDOM_PLAN = "WM LS KS RM BS CM WS LL WL"


async def _poses(make_robot: MakeRobot, table: SkillTable, seed: int) -> list[tuple[float, ...]]:
    robot = await make_robot("outdoor-1", seed, randomize=True)
    results = await run_plan(robot, table, RANDOM_PLAN)
    return [(r.pose_after.x, r.pose_after.y, r.pose_after.yaw) for r in results if r.pose_after]


async def test_same_seed_same_skills_same_poses(make_robot: MakeRobot, table: SkillTable) -> None:
    first = await _poses(make_robot, table, 7)
    again = await _poses(make_robot, table, 7)
    other = await _poses(make_robot, table, 8)
    assert first == again
    assert first != other


async def test_execute_reports_pose_motion_and_time(
    make_robot: MakeRobot, table: SkillTable
) -> None:
    robot = await make_robot("outdoor-3")
    await robot.place(Pose(0.0, 0.0, math.pi))  # open ground behind the start
    result = await robot.execute(command(table, "WS"))
    assert result.seconds == pytest.approx(3.0)
    assert result.moved and not result.stopped and not result.goal_reached
    assert result.pose_before is not None and result.pose_after is not None
    assert result.pose_after.x - result.pose_before.x == pytest.approx(-1.2, abs=0.05)
    turned = await robot.execute(command(table, "LS"))
    assert turned.pose_after is not None
    assert turned.pose_after.yaw_change_to(Pose(0, 0, -math.pi + 0.75)) == pytest.approx(
        0, abs=0.03
    )
    assert robot.state().connected and not robot.state().moving


async def test_crawl_height_is_clamped_and_held(make_robot: MakeRobot, table: SkillTable) -> None:
    robot = await make_robot("outdoor-3")
    crawl = await robot.execute(command(table, "CS"))
    assert "body_height" in crawl.clamped, "the paper's -0.3 m is below the Go1's reach"
    assert crawl.applied.body_height == pytest.approx(MIN_HEIGHT - 0.27)
    observation = await robot.observe()
    assert observation.pose is not None and observation.pose.z == pytest.approx(
        MIN_HEIGHT, abs=0.01
    )
    fast = SkillCommand(Skill.WALK, Magnitude.SMALL, 3.0, 0.0, 0.0, Gait.TROT, 0.0, 0.5)
    clamped = await robot.execute(fast)
    assert clamped.applied.vx == 1.0 and clamped.clamped == ("vx",)


async def test_cancel_stops_the_robot_at_once(make_robot: MakeRobot, table: SkillTable) -> None:
    moving = asyncio.Event()
    robot = await make_robot(
        "outdoor-3", live_fps=20.0, realtime=True, on_frame=lambda frame: moving.set()
    )
    task = asyncio.create_task(robot.execute(command(table, "WL")))
    await asyncio.wait_for(moving.wait(), timeout=10)
    cancelled_at = time.monotonic()
    task.cancel()
    with pytest.raises(asyncio.CancelledError):
        await task
    first = robot.pose()
    await robot.stop()  # waits for the worker thread
    assert time.monotonic() - cancelled_at < 0.5
    second = robot.pose()
    assert first.distance_to(second) < 0.01
    assert 0.0 < second.x < 2.0, "stopped well short of a 7 s walk"
    assert not robot.state().moving
    still = await robot.execute(command(table, "LS").with_changes(yaw_speed=0.0, duration=0.5))
    assert not still.moved, "nothing carries on after the cancellation"


async def test_stop_ends_a_running_skill(make_robot: MakeRobot, table: SkillTable) -> None:
    frames: list[LiveFrame] = []
    first = asyncio.Event()

    def on_frame(frame: LiveFrame) -> None:
        frames.append(frame)
        first.set()

    robot = await make_robot("outdoor-3", live_fps=10.0, realtime=True, on_frame=on_frame)
    task = asyncio.create_task(robot.execute(command(table, "WL")))
    await asyncio.wait_for(first.wait(), timeout=10)
    await robot.stop()
    result = await asyncio.wait_for(task, timeout=5)
    assert result.stopped and result.seconds < 7.0
    assert frames[0].rgb.shape == (240, 320, 3)
    assert robot.latest_frame() is frames[-1]


async def test_realtime_and_headless_record_the_same_skill_time(
    make_robot: MakeRobot, table: SkillTable
) -> None:
    short = command(table, "WS").with_changes(duration=0.6)
    paced = await make_robot("outdoor-3", realtime=True)
    started = time.monotonic()
    slow = await paced.execute(short)
    assert time.monotonic() - started >= 0.55
    fast = await (await make_robot("outdoor-3")).execute(short)
    assert slow.seconds == fast.seconds == pytest.approx(0.6)
    assert slow.pose_after == fast.pose_after


async def test_use_before_connect_is_a_named_error(table: SkillTable) -> None:
    robot = SimRobot("indoor-1", seed=0)
    await robot.stop()  # always safe
    with pytest.raises(NotConnectedError):
        await robot.execute(command(table, "WS"))
    with pytest.raises(NotConnectedError):
        await robot.observe()
    async with robot:
        assert robot.state().connected
    assert not robot.state().connected


async def test_course_info_is_json_ready(make_robot: MakeRobot) -> None:
    import json

    robot = await make_robot("indoor-2", seed=3, randomize=True)
    info = json.loads(json.dumps(robot.course_info()))
    assert info["name"] == "indoor-2" and info["goal"]["radius"] == 0.4
    stools = [o for o in info["obstacles"] if o["kind"] == "stool"]
    assert len(stools) == 5 and all(len(o["footprint"]) == 4 for o in stools)
    assert math.isfinite(info["start"]["yaw"])


async def test_a_go2_body_walks_over_the_curb_a_go1_body_must_climb(
    make_robot: MakeRobot, table: SkillTable
) -> None:
    """outdoor-3's curb (11 cm) stops the Go1's walk (5 cm step); the Go2's ordinary gait
    (robot_model.GO2, 13 cm) walks over it, as the Go2 emulator's body does."""
    go1 = await make_robot("outdoor-3")
    go2 = await make_robot("outdoor-3", body=rm.GO2)
    walked = {}
    for name, robot in (("go1", go1), ("go2", go2)):
        result = await robot.execute(command(table, "WM"))  # 2 m toward the curb at 1.2 m
        assert result.pose_after is not None
        walked[name] = result.pose_after.x
    assert walked["go1"] < 1.1, walked  # stopped in front of the curb
    assert walked["go2"] > 1.5, walked  # beyond it


async def test_a_go2_body_is_the_go2s_size(make_robot: MakeRobot, table: SkillTable) -> None:
    """Walking into indoor-1's back wall, a Go2 body stops with its trunk 5 cm farther from
    it than a Go1 body: the Go2's head reaches 0.335 m ahead of its trunk centre, the Go1's
    0.285 m (robot_model.GO2_SHAPE, from Unitree's description); its success point is that
    much farther forward too, and its legs' footprint wider."""
    stopped = {}
    for name, body in (("go1", rm.GO1), ("go2", rm.GO2)):
        robot = await make_robot("indoor-1", body=body)
        await robot.place(Pose(-0.2, 0.0, math.pi))  # the back wall 1 m behind the start
        result = await robot.execute(command(table, "WM"))
        assert result.pose_after is not None
        stopped[name] = result.pose_after.x
    assert stopped["go2"] - stopped["go1"] == pytest.approx(0.05, abs=0.01), stopped
    go1, go2 = rm.GO1.shape, rm.GO2.shape
    assert go2.head_point[0] - go1.head_point[0] == pytest.approx(0.05)
    assert go2.legs_half[1] > go1.legs_half[1] and go2.up_xs[-1] > go1.up_xs[-1]
