"""SimCamera: the sim's head renders behind the Camera seam (RGB, depth, intrinsics, loss)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_driver.cameras.sim import SimCamera
from robot_driver.errors import CameraError
from robot_driver.sim import SimRobot
from vlmpc_types import Pose


async def test_frames_follow_the_robot_and_carry_depth_and_intrinsics() -> None:
    robot = SimRobot("outdoor-3", 0, randomize=False)
    await robot.connect()
    try:
        async with SimCamera(robot, fps=20.0, depth=True) as camera:
            first = await camera.latest()
            second = await camera.next_frame()
            await robot.place(Pose(0.0, 0.0, math.pi))
            await camera.next_frame()  # may have been rendered before the move
            turned = await camera.next_frame()
    finally:
        await robot.close()
    assert first.rgb.shape == (240, 320, 3) and first.rgb.dtype == np.uint8
    assert first.depth is not None and first.depth.shape == (240, 320)
    assert float(first.depth.max()) > 0.5
    assert first.intrinsics is not None and first.intrinsics.width == 320
    assert second.seq == first.seq + 1
    assert np.array_equal(first.rgb, second.rgb), "a still robot sees a still scene"
    assert float(np.abs(turned.rgb.astype(int) - first.rgb.astype(int)).mean()) > 10.0


async def test_a_closed_robot_is_camera_loss_not_a_hang() -> None:
    robot = SimRobot("indoor-1", 0, randomize=False)
    with pytest.raises(CameraError, match="cannot render"):
        await SimCamera(robot).start()
    await robot.connect()
    camera = SimCamera(robot, fps=20.0)
    events: list[CameraError] = []
    camera.add_error_listener(events.append)
    try:
        await camera.start()
        await camera.next_frame()
        await robot.close()
        with pytest.raises(CameraError, match="lost"):
            while True:
                await camera.next_frame(within=2.0)
    finally:
        await camera.close()
        await robot.close()
    assert len(events) == 1
    with pytest.raises(ValueError):
        SimCamera(robot, fps=0.0)
