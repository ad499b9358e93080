"""Motion stereo (`planner/offline/parallax.py`, off by default): depth at edges from two colour
frames and the poses between them, checked against the sim's own depth. Session 8 measured it
and did not keep it on: on the tuning seeds it did not raise colour-only success
(docs/offline-planner.md)."""

from __future__ import annotations

import numpy as np

from planner.offline.parallax import Frame, grey, parallax_depth
from planner.offline.perception import camera_model
from planner.offline.settings import OfflineSettings
from robot_driver.sim import SimRobot
from vlmpc_types import Observation, Pose

SETTINGS = OfflineSettings(use_depth=False, parallax=True)


def _frame(observation: Observation) -> Frame:
    assert observation.pose is not None
    pose = observation.pose
    camera = camera_model(observation.intrinsics, observation.rgb.shape[:2], SETTINGS)
    return Frame(grey(observation.rgb), camera, (pose.x, pose.y, pose.yaw))


async def test_a_step_towards_the_couch_measures_its_edges() -> None:
    async with SimRobot("indoor-1", seed=0) as robot:
        await robot.place(Pose(-0.4, 0.0, 0.0))
        older = await robot.observe()
        await robot.place(Pose(0.0, 0.0, 0.0))
        newer = await robot.observe()
        await robot.place(Pose(0.0, 0.0, 0.0))
        still = await robot.observe()
    assert newer.depth is not None
    measured = parallax_depth(_frame(older), _frame(newer), SETTINGS)
    assert measured is not None
    found = measured > 0
    error = np.abs(measured[found] - newer.depth[found]) / newer.depth[found]
    assert found.sum() >= 100, found.sum()
    assert float(np.median(error)) < 0.1, float(np.median(error))
    # without a baseline there is nothing to measure
    assert parallax_depth(_frame(newer), _frame(still), SETTINGS) is None
