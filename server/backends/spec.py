"""What a backend is told (`BackendSpec`) and what the registry knows of it (`BackendEntry`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from robot_driver.robot import Robot
from server.settings import Settings
from vlmpc_types import Pose


class RenderedFrame(Protocol):
    """A picture a backend rendered while a skill ran (the sim's `LiveFrame`)."""

    @property
    def rgb(self) -> npt.NDArray[np.uint8]: ...

    @property
    def pose(self) -> Pose | None: ...


#: Where a backend that renders during skills hands each live frame (on the event loop).
FrameCallback = Callable[[RenderedFrame], None]


@dataclass(frozen=True, slots=True)
class BackendSpec:
    """What one episode asks of its backend."""

    course: str | None
    location: str | None
    seed: int
    realtime: bool
    settings: Settings
    #: called with each live frame by a backend that renders its own (see server.runner.live)
    on_frame: FrameCallback | None = None
    #: who ends the episode as a success (server.runner.goal): the sim stops at the goal only
    #: for its referee
    success: str = "referee"
    #: a named robot's name (for its messages); None: the backend's own
    robot: str | None = None


RobotFactory = Callable[[BackendSpec], Robot]


def _never(spec: BackendSpec) -> bool:
    return False


def _as_configured(settings: Settings) -> Settings:
    return settings


@dataclass(slots=True)
class BackendEntry:
    name: str
    factory: RobotFactory
    physical: bool
    description: str
    courses: Callable[[], list[str]] = field(default=lambda: [])
    course_map: Callable[[str, int | None], dict[str, Any]] | None = None
    #: every offered course's listing (`name`, `title`, `description`, `setting`, `source`,
    #: `origin`) from one read of the courses (GET /api/courses)
    course_list: Callable[[], list[dict[str, Any]]] | None = None
    available: Callable[[], bool] = field(default=lambda: True)
    needs_course: bool = False
    #: whether the robot built for `spec` pushes live frames to `spec.on_frame` (else the
    #: runner polls `observe()` while a skill runs)
    pushes_frames: Callable[[BackendSpec], bool] = _never
    #: the skill table this robot executes (None: any; the Go2's firmware offers only `go2`)
    skill_table: str | None = None
    #: the shipped backend this robot is one of (a named robot's kind; else its own name)
    kind: str = ""
    #: the service's settings as this robot sees them (a named robot's connection and camera)
    settings_for: Callable[[Settings], Settings] = _as_configured

    def __post_init__(self) -> None:
        self.kind = self.kind or self.name
