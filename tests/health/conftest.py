"""A course emulator on loopback with emulated battery and posture and a colour-only camera
(`depth=False`: the camera without depth the checks must catch), and a live service whose
`emulator` backend (the real Go1 driver over UDP, OpenCV on the emulator's MJPEG) points at it."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from robot_driver.go1.course_emulator import CourseEmulator
from robot_driver.go1.emulated_health import EmulatedHealth
from server.settings import Settings
from tests.go1.conftest import loopback_camera, loopback_health, loopback_settings
from tests.server.harness import TOKEN, Lab, LiveServer, live_server

COURSE, SEED = "indoor-1", 0


def go1_values(port: int) -> dict[str, Any]:
    """Loopback, timeouts a loaded box does not trip; no robot host or link socket of its own,
    so the `emulator` backend aims at 127.0.0.1 and the `go1` backend at the robot's address,
    each with the link process of its address (one link per robot)."""
    values = loopback_settings(port).model_dump()
    # the robot's own link lingers (with its damping after an e-stop) as in service
    values.update(robot_host=None, link_socket=None, link_linger=5.0)
    return values


def emulator_settings(tmp: Path, course: CourseEmulator, **health: Any) -> Settings:
    return Settings(
        data_dir=tmp,
        token=TOKEN,
        runner={"budget_s": 100.0, "live_fps": 0.0},
        defaults={"backend": "emulator", "method": "scripted"},
        go1=go1_values(course.address[1]),
        camera=loopback_camera(course.camera_url, emulator_depth=False),
        health=loopback_health(**health),
    )


@asynccontextmanager
async def rig(
    tmp: Path, emulated: EmulatedHealth, **health: Any
) -> AsyncIterator[tuple[CourseEmulator, LiveServer]]:
    """The emulator (emulating `emulated`) and a service using it as its `emulator` backend."""
    async with CourseEmulator(
        COURSE, SEED, port=0, camera_port=0, health=emulated, depth=False
    ) as course:
        settings = emulator_settings(tmp, course, **health)
        async with live_server(settings, Lab()) as live:
            yield course, live
