"""What the head camera sees: real depth, the D435 field of view, a red toy and nothing else red."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest

from robot_driver.sim import course_names
from robot_driver.sim.robot_model import CAMERA_POS
from tests.sim.conftest import MakeRobot
from vlmpc_types import Pose


def red_mask(rgb: npt.NDArray[np.uint8]) -> npt.NDArray[np.bool_]:
    """Saturated red, as a colour-threshold goal detector would see it."""
    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    return (r > 110) & (r > 2 * g) & (r > 2 * b)


def _facing(target: tuple[float, float], distance: float, bearing: float = 0.0) -> Pose:
    """A yaw-0 pose whose camera is `distance` from `target`, seen `bearing` rad to the left."""
    cam_x = target[0] - distance * math.cos(bearing)
    cam_y = target[1] - distance * math.sin(bearing)
    return Pose(cam_x - CAMERA_POS[0], cam_y, 0.0)


async def test_red_toy_seen_when_facing_it_and_only_then(make_robot: MakeRobot) -> None:
    robot = await make_robot("outdoor-3")
    goal = robot.course.goal
    await robot.place(_facing((goal.x, goal.y), 1.5))
    facing = await robot.observe()
    assert red_mask(facing.rgb).sum() > 30
    await robot.place(Pose(goal.x - 1.5, goal.y, math.pi))
    away = await robot.observe()
    assert red_mask(away.rgb).sum() == 0


async def test_toy_lands_where_the_intrinsics_say(make_robot: MakeRobot) -> None:
    robot = await make_robot("outdoor-3")
    goal = robot.course.goal
    bearing = math.radians(25)  # inside the D435's 34.7° half-width, outside a 4:3 fovy's
    await robot.place(_facing((goal.x, goal.y), 1.6, bearing))
    obs = await robot.observe()
    assert obs.intrinsics is not None
    _, xs = np.nonzero(red_mask(obs.rgb))
    assert xs.size > 10
    k = obs.intrinsics
    assert k.fx == pytest.approx((k.width / 2) / math.tan(math.radians(69.4 / 2)))
    assert k.fy == pytest.approx((k.height_px / 2) / math.tan(math.radians(42.5 / 2)))
    assert k.height is not None
    forward, lateral, down = 1.6 * math.cos(bearing), 1.6 * math.sin(bearing), k.height - 0.04
    depth = forward * math.cos(k.pitch) + down * math.sin(k.pitch)  # along the pitched axis
    expected_u = k.cx - k.fx * lateral / depth
    assert abs(xs.mean() - expected_u) < 8


async def test_depth_reads_a_wall_at_one_metre(make_robot: MakeRobot) -> None:
    robot = await make_robot("indoor-1")
    far_wall_face = 5.75 - 0.05
    await robot.place(Pose(far_wall_face - 1.0 - CAMERA_POS[0], 1.4, 0.0))
    obs = await robot.observe()
    assert obs.depth is not None and obs.intrinsics is not None
    assert obs.depth.dtype == np.float32 and obs.depth.shape == obs.rgb.shape[:2]
    k = obs.intrinsics
    centre = float(np.median(obs.depth[118:122, 158:162]))
    assert centre * math.cos(k.pitch) == pytest.approx(1.0, abs=0.02)
    assert k.height == pytest.approx(0.27 + CAMERA_POS[2], abs=0.01)
    assert float(obs.depth[-1].mean()) < centre, "the floor below is nearer than the wall"


async def test_views_and_sizes(make_robot: MakeRobot) -> None:
    robot = await make_robot("outdoor-2", head_size=(640, 480), view_size=(320, 240))
    obs = await robot.observe()
    assert obs.rgb.shape == (480, 640, 3) and obs.depth is not None
    assert obs.intrinsics is not None and obs.intrinsics.width == 640
    chase = await robot.render("chase")
    assert chase.shape == (240, 320, 3)
    overhead = await robot.render("overhead")
    assert overhead.shape[1] == 320 and overhead.std() > 5
    mapped = await robot.map_image()
    assert mapped.shape == overhead.shape and not np.array_equal(mapped, overhead)


@pytest.mark.parametrize("name", course_names())
async def test_no_other_saturated_red_in_any_course(name: str, make_robot: MakeRobot) -> None:
    robot = await make_robot(name, seed=5, randomize=True, view_size=(240, 180))
    goal = robot.course.goal
    start = robot.course.start
    await robot.place(Pose(goal.x - 0.5, goal.y, math.pi))  # the whole course, toy behind
    behind = await robot.observe()
    assert red_mask(behind.rgb).sum() == 0
    await robot.place(start)
    chase = await robot.render("chase")
    assert red_mask(chase).sum() < 0.002 * chase.shape[0] * chase.shape[1]
