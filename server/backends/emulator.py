"""The emulator backend: the real Go1 driver and the course emulator's camera against
`vlmpc go1 emulate` on loopback."""

from __future__ import annotations

from typing import Any

from robot_driver.robot import Robot
from server.backends.cameras import base_url_of
from server.backends.loading import load, module_available
from server.backends.spec import BackendEntry, BackendSpec
from server.settings import CameraSettings


def emulator_entry() -> BackendEntry:
    return BackendEntry(
        name="emulator",
        factory=build_emulator,
        physical=True,
        description="Go1 driver against the loopback Go1 emulator",
        available=module_available("robot_driver.go1"),
    )


def emulator_camera(cam: CameraSettings) -> Any:
    """RGB-D over HTTP beside the emulator's stream, or the colour stream alone."""
    if cam.emulator_depth:
        rgbd = load("robot_driver.cameras.rgbd_http", "emulator")
        return rgbd.RgbdHttpCamera(base_url_of(cam.emulator_url), max_depth_lag=cam.max_depth_lag_s)
    return load("robot_driver.cameras.opencv", "emulator").OpenCVCamera(cam.emulator_url)


def build_emulator(spec: BackendSpec) -> Robot:
    go1 = load("robot_driver.go1.robot", "emulator")
    settings = spec.settings.go1.model_copy(
        update={"robot_host": spec.settings.go1.robot_host or "127.0.0.1", "local_port": 0}
    )
    robot: Robot = go1.Go1Robot(
        settings,
        camera=emulator_camera(spec.settings.camera),
        name=spec.robot or "emulator",
        frame_max_age=spec.settings.camera.max_frame_age_s,
    )
    return robot
