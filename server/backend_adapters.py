"""How the server builds each backend's `Robot` and reads sim course metadata.

Imports happen inside the functions: the service starts (and lists backends) without MuJoCo,
and a backend that is not installed is reported as a 422 naming it.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

from robot_driver.robot import Robot
from server.backends import BackendSpec
from server.errors import BadRequestError, NotFoundError


def _load(module: str, backend: str) -> ModuleType:
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise BadRequestError(
            f"backend {backend!r} is not available here: {exc}", field="backend"
        ) from exc


def sim_courses() -> list[str]:
    try:
        course = importlib.import_module("robot_driver.sim.course")
    except ImportError:
        return []
    names: list[str] = course.course_names()
    return names


def sim_course_map(name: str, seed: int | None = None) -> dict[str, Any]:
    """Obstacle footprints, start and goal of a course as placed for `seed` (nominal: None)."""
    if name not in sim_courses():
        raise NotFoundError(f"no course {name!r}")
    course = importlib.import_module("robot_driver.sim.course")
    data: dict[str, Any] = course.load_course(name, seed=seed).to_dict()
    return data


def build_sim(spec: BackendSpec) -> Robot:
    sim = _load("robot_driver.sim.robot", "sim")
    # Live frames are rendered only for paced (watched) episodes: headless runs stay fast.
    fps = spec.settings.runner.live_fps if spec.realtime else 0.0
    spec.live.pushed = fps > 0

    def on_frame(frame: Any) -> None:
        spec.live.emit(frame.rgb, frame.pose)

    robot: Robot = sim.SimRobot(
        spec.course,
        seed=spec.seed,
        realtime=spec.realtime,
        live_fps=fps,
        on_frame=on_frame if fps > 0 else None,
    )
    return robot


def build_go1(spec: BackendSpec) -> Robot:
    go1 = _load("robot_driver.go1", "go1")
    robot: Robot = go1.Go1Robot()
    return robot


def build_emulator(spec: BackendSpec) -> Robot:
    go1 = _load("robot_driver.go1", "emulator")
    robot: Robot = go1.Go1Robot()
    return robot
