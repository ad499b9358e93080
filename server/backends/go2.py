"""The real Unitree Go2 backend: sport mode over DDS on its wired interface, the front camera
through videohub. It executes the `go2` skill table only (no Crawl or Climb in sport mode)."""

from __future__ import annotations

from robot_driver.robot import Robot
from server.backends.loading import load, module_available
from server.backends.spec import BackendEntry, BackendSpec

#: The skill table a Go2 can execute (planner/data/skills/go2.toml).
GO2_TABLE = "go2"


def go2_entry() -> BackendEntry:
    return BackendEntry(
        name="go2",
        factory=build_go2,
        physical=True,
        description="Unitree Go2 in sport mode over DDS (Move, videohub camera)",
        available=module_available("cyclonedds"),
        skill_table=GO2_TABLE,
    )


def build_go2(spec: BackendSpec) -> Robot:
    robot_module = load("robot_driver.go2.robot", "go2")
    camera_module = load("robot_driver.go2.camera", "go2")
    go2 = spec.settings.go2
    robot: Robot = robot_module.Go2Robot(
        go2,
        camera=camera_module.VideohubCamera(
            go2.domain, go2.interface, find_timeout=go2.connect_timeout
        ),
        name=spec.robot or "go2",
        frame_max_age=spec.settings.camera.max_frame_age_s,
    )
    return robot
