"""The go2-emulator backend: the real Go2 driver, link process and videohub camera against
`vlmpc go2 emulate` in its DDS domain on loopback (`vlmpc eval --backend go2-emulator` starts
one per trial instead: server/eval/emulated_go2.py)."""

from __future__ import annotations

from robot_driver.robot import Robot
from server.backends.go2 import GO2_TABLE
from server.backends.loading import load, module_available
from server.backends.spec import BackendEntry, BackendSpec


def go2_emulator_entry() -> BackendEntry:
    return BackendEntry(
        name="go2-emulator",
        factory=build_go2_emulator,
        physical=True,
        description="Go2 driver against the loopback Go2 emulator (DDS on lo)",
        available=module_available("cyclonedds"),
        skill_table=GO2_TABLE,
    )


def build_go2_emulator(spec: BackendSpec) -> Robot:
    robot_module = load("robot_driver.go2.robot", "go2-emulator")
    camera_module = load("robot_driver.go2.camera", "go2-emulator")
    emu = spec.settings.go2_emulator
    settings = spec.settings.go2.model_copy(update={"domain": emu.domain, "interface": "lo"})
    robot: Robot = robot_module.Go2Robot(
        settings,
        camera=camera_module.VideohubCamera(
            emu.domain, "lo", max_fps=emu.videohub_fps, find_timeout=settings.connect_timeout
        ),
        name=spec.robot or "go2-emulator",
        frame_max_age=spec.settings.camera.max_frame_age_s,
    )
    return robot
