"""The support and ceiling shortcuts answer what the rays would: the floor in the open."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from robot_driver.sim import course_names, load_course
from robot_driver.sim import robot_model as rm
from robot_driver.sim.physics import SimWorld
from vlmpc_types import Pose


@pytest.mark.parametrize("name", course_names())
def test_clear_poses_cast_only_the_floor(name: str) -> None:
    course = load_course(name)
    world = SimWorld(course, np.random.default_rng(0))
    rng = np.random.default_rng(7)
    xmin, xmax, ymin, ymax = course.bounds
    clear = blocked = 0
    for i in range(150):
        heading = rng.uniform(-math.pi, math.pi)
        pose = Pose(rng.uniform(xmin, xmax), rng.uniform(ymin, ymax), heading)
        posture = (rm.WALK, rm.CRAWL)[i % 2]
        world.reset(pose, posture)
        x, y, z = world.data.xpos[world.model.body("trunk").id].tolist()
        origin_z = z - world.shape.trunk_half[2] - 0.002
        drop = min(world.support - origin_z, -0.05)
        yaw = float(world.data.qpos[world.model.joint("base_yaw").qposadr[0]])
        cast = world._cast_support(x, y, origin_z, drop, yaw, False)
        ceiling = world._ceiling(world.support + rm.MAX_HEIGHT + 0.2)
        reach = world.shape.support_reach * origin_z / -drop
        if world._clearance.clear(x, y, max(reach, world.shape.up_radius)):
            clear += 1
            assert world.support == 0.0
            assert cast == pytest.approx(0.0, abs=1e-9)
            assert ceiling == world.support + rm.MAX_HEIGHT + 0.2  # nothing overhead
        else:
            blocked += 1
    assert clear > 10 and blocked > 10  # both sides of the shortcut were tried


def test_a_cast_is_reused_only_while_the_body_stays_put() -> None:
    world = SimWorld(load_course("indoor-1"), np.random.default_rng(0))
    calls = 0
    cast = world._cast_support

    def counting(*args: float) -> float:
        nonlocal calls
        calls += 1
        return cast(*args)

    world._cast_support = counting  # type: ignore[method-assign]
    world._clearance.clear = lambda x, y, radius: False  # type: ignore[method-assign]
    world._support()
    world._support()
    assert calls == 1
    world.data.qpos[world.model.joint("base_x").qposadr[0]] += 1e-3
    mujoco.mj_kinematics(world.model, world.data)
    world._support()
    assert calls == 2
