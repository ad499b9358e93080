"""MuJoCo simulation backend: a Go1-sized commanded-base robot on the paper's obstacle courses.

Parts: `course` (course files -> placed courses), `obstacles` (what each kind looks like),
`robot_model` (the robot), `world` (arena + course + robot as one `MjSpec`), `physics` (the
controller), `render` (head RGB + depth, chase, map), `robot` (`SimRobot`, the `Robot` seam),
`examples` (labelled in-context images). Offscreen rendering defaults to EGL, with OSMesa when
no EGL library is installed; set `MUJOCO_GL` yourself to choose. Importing this package sets
only those rendering defaults; nothing is built until a `SimRobot` connects.
"""

from __future__ import annotations

import ctypes.util
import os
from pathlib import Path


def _rendering_defaults() -> None:
    if "MUJOCO_GL" not in os.environ:
        has_egl = ctypes.util.find_library("EGL") is not None
        os.environ["MUJOCO_GL"] = (
            "egl" if has_egl or not ctypes.util.find_library("OSMesa") else ("osmesa")
        )
    os.environ.setdefault(
        "MESA_SHADER_CACHE_DIR",
        str(Path(os.environ.get("VLMPC_DATA_DIR", "data")).resolve() / "mesa-shader-cache"),
    )


_rendering_defaults()

from robot_driver.sim.course import (  # noqa: E402 - after the rendering defaults
    Course,
    CourseError,
    course_names,
    load_course,
)
from robot_driver.sim.robot import LiveFrame, Motion, SimRobot  # noqa: E402

__all__ = [
    "Course",
    "CourseError",
    "LiveFrame",
    "Motion",
    "SimRobot",
    "course_names",
    "load_course",
]
