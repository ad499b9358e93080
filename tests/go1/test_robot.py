"""Go1Robot: the Robot seam over the driver and a camera, end to end on loopback."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from planner.skills import load_skill_table
from robot_driver.cameras.mjpeg import MjpegServer
from robot_driver.cameras.opencv import OpenCVCamera
from robot_driver.cameras.replay import FolderCamera
from robot_driver.errors import CameraError, NotConnectedError
from robot_driver.go1.emulator import Go1Emulator
from robot_driver.go1.robot import Go1Robot
from tests.go1.conftest import loopback_settings
from vlmpc_types import Magnitude, Skill


async def test_robot_seam_with_a_camera_over_mjpeg(tmp_path: Path, emulator: Go1Emulator) -> None:
    image = np.zeros((480, 640, 3), np.uint8)
    image[..., 2] = 180
    cv2.imwrite(str(tmp_path / "0.png"), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    async with FolderCamera(tmp_path, fps=30.0, loop=True) as source:
        server = MjpegServer(source, port=0)
        await server.start()
        try:
            robot = Go1Robot(
                loopback_settings(emulator.address[1]),
                camera=OpenCVCamera(server.url),
                name="emulator",
                physical=False,
            )
            with pytest.raises(NotConnectedError):
                await robot.observe()
            async with robot:
                seen = await robot.observe()
                command = load_skill_table("paper").command(Skill.WALK, Magnitude.SMALL)
                result = await robot.execute(command.with_changes(duration=0.5))
                after = await robot.observe()
                state = robot.state()
            assert not robot.state().connected
        finally:
            await server.close()
    assert seen.rgb.shape == (480, 640, 3) and abs(int(seen.rgb[..., 2].mean()) - 180) < 5
    assert seen.step == 0 and after.step == 1
    assert after.pose is not None and after.pose.x > 0.1
    assert result.seconds == pytest.approx(0.5, abs=0.1)
    assert state.connected and state.detail["received"] > 0 and "pose" in state.detail


async def test_observe_without_camera_is_a_clear_error(emulator: Go1Emulator) -> None:
    async with Go1Robot(loopback_settings(emulator.address[1])) as robot:
        with pytest.raises(CameraError, match="no camera"):
            await robot.observe()
