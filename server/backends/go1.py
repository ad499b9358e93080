"""The real Unitree Go1 backend: the high-level UDP driver with the head camera the settings
name."""

from __future__ import annotations

from robot_driver.robot import Robot
from server.backends.cameras import head_camera
from server.backends.loading import load, module_available
from server.backends.spec import BackendEntry, BackendSpec


def go1_entry() -> BackendEntry:
    return BackendEntry(
        name="go1",
        factory=build_go1,
        physical=True,
        description="Unitree Go1 over high-level UDP",
        available=module_available("robot_driver.go1"),
    )


def build_go1(spec: BackendSpec) -> Robot:
    go1 = load("robot_driver.go1.robot", "go1")
    robot: Robot = go1.Go1Robot(
        spec.settings.go1,
        camera=head_camera(spec.settings.camera, "go1"),
        name=spec.robot or "go1",
        frame_max_age=spec.settings.camera.max_frame_age_s,
    )
    return robot
