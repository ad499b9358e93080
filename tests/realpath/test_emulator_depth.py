"""Depth on the emulator path: the course emulator's RGB-D stream through the emulator backend.

The backend is built as the service builds it (settings -> `build_emulator`), so this is the
default camera of `backend: emulator`: colour, aligned 16-bit depth and intrinsics over HTTP,
HighCmd/HighState over UDP, all on loopback.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from pathlib import Path

import httpx
import numpy as np
import pytest

from robot_driver.cameras.rgbd_http import RgbdHttpCamera
from robot_driver.go1.course_emulator import CourseEmulator
from server.backends import BackendSpec
from server.backends.emulator import build_emulator
from server.settings import Settings
from tests.go1.conftest import loopback_camera, loopback_settings


@pytest.fixture
async def course() -> AsyncIterator[CourseEmulator]:
    async with CourseEmulator("indoor-1", 0, port=0, camera_port=0) as emulator:
        yield emulator


def emulator_settings(course: CourseEmulator, tmp: Path, **camera: object) -> Settings:
    return Settings(
        data_dir=tmp,
        go1=loopback_settings(course.address[1]).model_dump(mode="json"),
        camera=loopback_camera(course.camera_url, **camera),
    )


async def test_the_emulator_backend_observes_aligned_depth_and_intrinsics(
    course: CourseEmulator, tmp_path: Path
) -> None:
    spec = BackendSpec(None, None, 0, True, emulator_settings(course, tmp_path))
    robot = build_emulator(spec)
    async with robot:
        assert isinstance(robot.camera, RgbdHttpCamera)  # type: ignore[attr-defined]
        observation = await robot.observe()
        # the robot stands still, so a fresh render of the head is the same picture
        _, truth, intrinsics = await course.sim.head(True)
    assert observation.depth is not None and truth is not None
    assert observation.depth.dtype == np.float32
    assert observation.depth.shape == observation.rgb.shape[:2] == truth.shape
    assert np.allclose(observation.depth, truth, atol=0.0006)  # 1 mm units, rounded
    assert (observation.depth == 0).sum() == (truth < 0.0005).sum()  # no return stays none
    intr = observation.intrinsics
    assert intr is not None
    assert (intr.width, intr.height_px) == (intrinsics.width, intrinsics.height_px)
    assert intr.fx == pytest.approx(intrinsics.fx) and intr.cy == pytest.approx(intrinsics.cy)
    assert intr.height == pytest.approx(intrinsics.height, abs=1e-4)
    assert intr.pitch == pytest.approx(intrinsics.pitch, abs=1e-5)


async def test_colour_only_stays_supported_when_depth_is_switched_off(
    course: CourseEmulator, tmp_path: Path
) -> None:
    settings = emulator_settings(course, tmp_path, emulator_depth=False)
    robot = build_emulator(BackendSpec(None, None, 0, True, settings))
    async with robot:
        observation = await robot.observe()
    assert observation.depth is None and observation.rgb.shape == (240, 320, 3)


async def test_the_referee_side_channel_says_how_far_the_toy_is(course: CourseEmulator) -> None:
    async with httpx.AsyncClient(timeout=5) as client:
        verdict = (await client.get(course.referee_url)).json()
    assert verdict["reached"] is False and verdict["course"] == "indoor-1"
    assert verdict["radius_m"] == pytest.approx(0.4)
    assert verdict["distance_m"] > 2.0
