"""Clamp a skill command to the configured Go1 limits and say which fields were changed."""

from __future__ import annotations

import math

from robot_driver.errors import LimitExceededError
from robot_driver.go1.settings import Go1Limits
from vlmpc_types import SkillCommand

_FIELDS = ("vx", "vy", "yaw_speed", "body_height", "duration")


def clamp_command(command: SkillCommand, limits: Go1Limits) -> tuple[SkillCommand, tuple[str, ...]]:
    """Return (command within limits, names of the fields that were clamped).

    A non-finite value cannot be clamped to anything meaningful: LimitExceededError.
    """
    for name in _FIELDS:
        if not math.isfinite(getattr(command, name)):
            raise LimitExceededError(f"{name}={getattr(command, name)!r} is not a finite number")
    if command.duration < 0:
        raise LimitExceededError(f"duration {command.duration} s is negative")
    gait = limits.gaits.get(command.gait)
    if gait is None:
        raise LimitExceededError(f"gait {command.gait!r} has no configured limits")
    bounds = {
        "vx": (gait.vx_min, gait.vx_max),
        "vy": (-gait.vy_max, gait.vy_max),
        "yaw_speed": (-gait.yaw_speed_max, gait.yaw_speed_max),
        "body_height": (limits.body_height_min, limits.body_height_max),
    }
    changes: dict[str, float] = {}
    for name, (low, high) in bounds.items():
        value = getattr(command, name)
        clamped = min(max(value, low), high)
        if clamped != value:
            changes[name] = clamped
    if not changes:
        return command, ()
    return command.with_changes(**changes), tuple(changes)
