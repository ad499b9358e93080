"""The per-tick sim seam (`SimRobot.move`) and `SimMotion`, the emulator's course model."""

from __future__ import annotations

import math
from collections.abc import AsyncIterator

import pytest

from robot_driver.go1.codec import HighCmd, Mode
from robot_driver.go1.emulator import DEFAULT_BODY_HEIGHT
from robot_driver.go1.sim_motion import SimMotion
from robot_driver.sim import SimRobot
from robot_driver.sim.robot_model import DEFAULT_HEIGHT, MIN_HEIGHT
from vlmpc_types import Gait, Pose

#: Open ground behind the start of outdoor-3, facing away from the course.
OPEN = Pose(0.0, 0.0, math.pi)


@pytest.fixture
async def sim() -> AsyncIterator[SimRobot]:
    robot = SimRobot("outdoor-3", 0, randomize=False)
    await robot.connect()
    await robot.place(OPEN)
    yield robot
    await robot.close()


async def test_move_holds_a_velocity_for_whole_control_ticks(sim: SimRobot) -> None:
    motion = await sim.move(1.0, 0.4)
    assert motion.seconds == pytest.approx(1.0)
    assert motion.pose.x - OPEN.x == pytest.approx(-0.4, abs=0.03)
    assert abs(motion.pose.y) < 0.01
    assert motion.height == pytest.approx(DEFAULT_HEIGHT, abs=0.01)
    assert motion.posture == "walk" and not motion.contacts
    turned = await sim.move(1.0, 0.0, 0.0, 0.5)
    assert OPEN.yaw_change_to(turned.pose) == pytest.approx(0.5, abs=0.03)
    assert turned.sim_time == pytest.approx(2.0)
    assert sim.state().detail["skills"] == 0, "ticks are not skills"


async def test_move_applies_gait_body_height_and_limits(sim: SimRobot) -> None:
    low = await sim.move(0.5, body_height=-0.3)
    assert low.posture == "crawl" and low.height == pytest.approx(MIN_HEIGHT, abs=0.01)
    climb = await sim.move(0.5, gait=Gait.CLIMB_STAIR)
    assert climb.posture == "climb" and climb.height == pytest.approx(DEFAULT_HEIGHT, abs=0.01)
    start = climb.pose
    fast = await sim.move(1.0, 3.0)  # the backend's vx limit is 1.0 m/s (~0.2 s to reach it)
    assert 0.8 < start.distance_to(fast.pose) < 1.02


def test_command_mapping_follows_the_go1_modes() -> None:
    motion = SimMotion.__new__(SimMotion)
    motion._body_height, motion._gait = 0.0, Gait.TROT
    walk = HighCmd(
        mode=Mode.WALK, gait_type=1, body_height=-0.1, velocity=(0.4, 0.1), yaw_speed=0.2
    )
    assert motion.command_args(walk) == (0.4, 0.1, 0.2, Gait.TROT, -0.1)
    # no command, or a mode without velocity: stand still, keeping the height
    assert motion.command_args(None) == (0.0, 0.0, 0.0, Gait.TROT, -0.1)
    force = HighCmd(mode=Mode.FORCE_STAND, body_height=0.02, velocity=(0.4, 0.0))
    assert motion.command_args(force)[:3] == (0.0, 0.0, 0.0)
    assert motion.command_args(force)[4] == 0.02
    damping = motion.command_args(HighCmd(mode=Mode.DAMPING))
    assert damping[:3] == (0.0, 0.0, 0.0) and damping[4] < -0.13
    odd = HighCmd(mode=Mode.WALK, gait_type=77, velocity=(0.2, 0.0))
    assert motion.command_args(odd)[3] == Gait.TROT


async def test_sim_motion_reports_odometry_from_its_start_pose(sim: SimRobot) -> None:
    async with SimMotion(sim) as motion:
        assert motion.body.x == 0.0 and motion.body.yaw == 0.0
        assert motion.body.body_height == pytest.approx(DEFAULT_BODY_HEIGHT, abs=0.01)
        body = motion.step(HighCmd(mode=Mode.WALK, gait_type=1, velocity=(0.5, 0.0)), 0.002)
        assert body.mode == Mode.WALK and body.gait_type == 1
        while motion.sim_seconds < 1.0:
            motion.advanced.clear()
            await motion.advanced.wait()
        # facing -x in the course, forward is +x in odometry (the robot's frame at start)
        assert motion.body.x > 0.3 and abs(motion.body.y) < 0.02
        assert motion.world_pose is not None and motion.world_pose.x < -0.3
        assert motion.body.vx == pytest.approx(0.5, abs=0.05)
        low = HighCmd(mode=Mode.WALK, body_height=-0.1)
        motion.step(low, 0.002)
        reached = motion.sim_seconds + 1.0
        while motion.sim_seconds < reached:
            motion.advanced.clear()
            await motion.advanced.wait()
        assert abs(motion.body.vx) < 0.02
        assert motion.body.body_height == pytest.approx(DEFAULT_BODY_HEIGHT - 0.1, abs=0.01)
