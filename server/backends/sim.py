"""The MuJoCo sim backend: its registry entry, its robot, and its course metadata."""

from __future__ import annotations

from typing import Any

from robot_driver.robot import Robot
from server.backends.loading import load, module_available
from server.backends.spec import BackendEntry, BackendSpec
from server.errors import BadRequestError
from server.settings import Settings, get_settings


def sim_entry(settings: Settings | None = None) -> BackendEntry:
    """With `settings` the sim offers the configured course folders and files too."""
    return BackendEntry(
        name="sim",
        factory=build_sim,
        physical=False,
        description="MuJoCo simulation of the paper's courses",
        courses=lambda: sim_courses(settings),
        course_map=lambda name, seed: sim_course_map(name, seed, settings),
        course_list=lambda: sim_course_list(settings),
        available=module_available("robot_driver.sim"),
        needs_course=True,
        pushes_frames=pushes_frames,
    )


def sim_courses(settings: Settings | None = None) -> list[str]:
    """The courses the sim offers: shipped, plus the configured folders' and files' courses."""
    try:
        from server.courses import CourseCatalog
    except ImportError:
        return []
    return CourseCatalog.from_settings(settings or get_settings()).names()


def sim_course_list(settings: Settings | None = None) -> list[dict[str, Any]]:
    """Every offered course's name, title, description, setting, source and origin, from one
    read of the catalog (nothing is placed)."""
    from server.courses import CourseCatalog

    entries = CourseCatalog.from_settings(settings or get_settings()).entries()
    return [entry.info() for entry in entries.values()]


def sim_course_map(
    name: str, seed: int | None = None, settings: Settings | None = None
) -> dict[str, Any]:
    """Obstacle footprints, start and goal of a course as placed for `seed` (nominal: None)."""
    from robot_driver.sim.course import place_seeded
    from server.courses import CourseCatalog

    entry = CourseCatalog.from_settings(settings or get_settings()).get(name)
    data: dict[str, Any] = place_seeded(entry.spec, seed).to_dict()  # the file as validated
    info = entry.info()
    data.update(origin=info["origin"], source=info["source"], witness=info["witness"])
    return data


def live_fps(spec: BackendSpec) -> float:
    """Live frames are rendered only for paced (watched) episodes: headless runs stay fast."""
    return spec.settings.runner.live_fps if spec.realtime else 0.0


def pushes_frames(spec: BackendSpec) -> bool:
    return live_fps(spec) > 0


def build_sim(spec: BackendSpec) -> Robot:
    sim = load("robot_driver.sim.robot", "sim")
    from server.courses import CourseCatalog

    if spec.course is None:
        raise BadRequestError("the sim backend needs a course", field="course")
    source = CourseCatalog.from_settings(spec.settings).get(spec.course).source
    fps = live_fps(spec)
    robot: Robot = sim.SimRobot(
        source,
        seed=spec.seed,
        realtime=spec.realtime,
        live_fps=fps,
        on_frame=spec.on_frame if fps > 0 else None,
        stop_at_goal=spec.success == "referee",
    )
    return robot
