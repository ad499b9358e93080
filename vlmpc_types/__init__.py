"""Value types shared by `planner` and `robot_driver`.

The design keeps the two packages apart: the planner decides *which* skill, a backend executes
*how*. The only things they both touch are the names of skills and magnitudes, the low-level
command a skill stands for, the pose, and the observation a backend returns. They live here so
neither package imports the other.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt


class Skill(enum.StrEnum):
    """The six skills of the paper, spelled as the prompts spell them."""

    WALK = "Walk"
    CRAWL = "Crawl"
    CLIMB = "Climb"
    LEFT = "Left"
    RIGHT = "Right"
    BACKWARD = "Backward"

    @classmethod
    def parse(cls, text: str) -> Skill:
        """Case-insensitive lookup: 'crawl' -> Skill.CRAWL; ValueError names the choices."""
        for member in cls:
            if member.value.lower() == text.strip().lower():
                return member
        raise ValueError(f"unknown skill {text!r}; expected one of {[m.value for m in cls]}")


class Magnitude(enum.StrEnum):
    """How much of a skill: each maps to a duration (and for Walk a speed) in the skill table."""

    SMALL = "Small"
    MEDIUM = "Medium"
    LARGE = "Large"

    @classmethod
    def parse(cls, text: str) -> Magnitude:
        for member in cls:
            if member.value.lower() == text.strip().lower():
                return member
        raise ValueError(f"unknown magnitude {text!r}; expected one of {[m.value for m in cls]}")


class Gait(enum.IntEnum):
    """Go1 high-level gait types (HighCmd.gaitType)."""

    IDLE = 0
    TROT = 1
    TROT_RUNNING = 2
    CLIMB_STAIR = 3
    TROT_OBSTACLE = 4


@dataclass(frozen=True, slots=True)
class SkillCommand:
    """One skill as the low-level controller sees it: held for `duration` seconds.

    `body_height` is a delta from the controller's default height (Go1 convention, metres);
    velocities are in the robot frame (x forward, y left), `yaw_speed` counter-clockwise.
    """

    skill: Skill
    magnitude: Magnitude
    vx: float
    vy: float
    yaw_speed: float
    gait: Gait
    body_height: float
    duration: float

    def with_changes(self, **changes: Any) -> SkillCommand:
        values = {name: getattr(self, name) for name in self.__slots__}
        values.update(changes)
        return SkillCommand(**values)


@dataclass(frozen=True, slots=True)
class Pose:
    """Planar pose in the world (sim) or odometry (robot) frame: metres and radians."""

    x: float
    y: float
    yaw: float
    z: float = 0.0

    def distance_to(self, other: Pose) -> float:
        return math.hypot(other.x - self.x, other.y - self.y)

    def yaw_change_to(self, other: Pose) -> float:
        """Signed yaw change in (-pi, pi]."""
        delta = other.yaw - self.yaw
        return math.atan2(math.sin(delta), math.cos(delta))


@dataclass(frozen=True, slots=True)
class CameraIntrinsics:
    """Pinhole intrinsics of the image in pixels, and where the camera sits on the robot.

    `height` is the optical centre above the ground under the robot (metres) and `pitch` the
    downward tilt (radians, positive looks down) at the moment of capture, when known: a real Go1
    knows both from its mount and its commanded body height.
    """

    width: int
    height_px: int
    fx: float
    fy: float
    cx: float
    cy: float
    height: float | None = None
    pitch: float = 0.0


@dataclass(frozen=True, slots=True)
class Observation:
    """What a backend sees at one decision point.

    `rgb` is HxWx3 uint8; `depth` is HxW float32 metres aligned to `rgb` when the camera gives
    depth (sim, RealSense), else None. `pose` is the backend's best estimate (sim ground truth
    or robot odometry), None when unknown.
    """

    rgb: npt.NDArray[np.uint8]
    timestamp: float
    step: int = 0
    depth: npt.NDArray[np.float32] | None = None
    pose: Pose | None = None
    intrinsics: CameraIntrinsics | None = None
    extras: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class ExecutionResult:
    """What happened when a backend ran one skill.

    `applied` is the command actually sent after clamping to limits; `seconds` is executed
    skill time (the paper's clock); `stopped` is True when a stop or cancellation cut it short.
    """

    applied: SkillCommand
    seconds: float
    pose_before: Pose | None = None
    pose_after: Pose | None = None
    stopped: bool = False
    moved: bool | None = None
    goal_reached: bool = False
    clamped: tuple[str, ...] = ()
    info: dict[str, Any] = field(default_factory=dict)


__all__ = [
    "CameraIntrinsics",
    "ExecutionResult",
    "Gait",
    "Magnitude",
    "Observation",
    "Pose",
    "Skill",
    "SkillCommand",
]
