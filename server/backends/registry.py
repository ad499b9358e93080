"""Robot backends by name: each entry knows whether it moves a physical robot (one active
episode at a time), which courses it offers, and how to build a `Robot` for one episode."""

from __future__ import annotations

from robot_driver.robot import Robot
from server.backends.emulator import emulator_entry
from server.backends.go1 import go1_entry
from server.backends.go2 import go2_entry
from server.backends.go2_emulator import go2_emulator_entry
from server.backends.robots_file import load_robots, named_entry
from server.backends.sim import sim_entry
from server.backends.spec import BackendEntry, BackendSpec
from server.errors import BadRequestError
from server.settings import Settings


class BackendRegistry:
    def __init__(self) -> None:
        self._entries: dict[str, BackendEntry] = {}

    def register(self, entry: BackendEntry) -> None:
        self._entries[entry.name] = entry

    def names(self) -> list[str]:
        return list(self._entries)

    def entries(self) -> list[BackendEntry]:
        return list(self._entries.values())

    def get(self, name: str) -> BackendEntry:
        try:
            entry = self._entries[name]
        except KeyError:
            raise BadRequestError(
                f"unknown backend {name!r}; choose one of {self.names()}", field="backend"
            ) from None
        if not entry.available():
            raise BadRequestError(f"backend {name!r} is not installed here", field="backend")
        return entry

    def validate_course(self, entry: BackendEntry, course: str | None) -> None:
        if not entry.needs_course:
            return
        courses = entry.courses()
        if course not in courses:
            raise BadRequestError(
                f"unknown course {course!r} for backend {entry.name!r}; choose one of {courses}",
                field="course",
            )

    def build(self, name: str, spec: BackendSpec) -> Robot:
        entry = self.get(name)
        self.validate_course(entry, spec.course)
        return entry.factory(spec)


def default_backends(settings: Settings | None = None) -> BackendRegistry:
    """The shipped backends; each imports its package only when asked. With `settings` the
    sim offers the configured course folders and files too (`server.courses`), and the robots
    file's named robots follow the shipped ones (RobotsFileError when it is invalid)."""
    registry = BackendRegistry()
    for entry in (
        sim_entry(settings),
        go1_entry(),
        emulator_entry(),
        go2_entry(),
        go2_emulator_entry(),
    ):
        registry.register(entry)
    path = settings.resolved_robots_file if settings is not None else None
    if path is not None:
        shipped = {entry.name: entry for entry in registry.entries()}
        for robot in load_robots(path, reserved=frozenset(shipped)):
            registry.register(named_entry(shipped[robot.kind], robot))
    return registry
