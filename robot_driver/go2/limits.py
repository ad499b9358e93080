"""What the Go2 driver lets through to sport mode's Move, and the clamp both ends apply.

Unitree documents Move's range as vx -2.5..3.8 m/s, vy -1..1 m/s, vyaw -4..4 rad/s, and the
robot does not filter it. The defaults here are far narrower on purpose — a model that asks for
more is clamped, and every clamp is logged: forward 0.6 m/s (the paper's fastest Walk),
backward and sideways 0.3 m/s, 0.8 rad/s of yaw (near inspect-robots' Go2 caps). Widen them in
settings (`VLMPC_GO2__LIMITS__VX_MAX=1.0`) for a robot in a space that allows it.

Sport mode has no body height or gait in Move: a skill that asks for either cannot be done as
asked; the driver refuses it (`LimitExceededError`) rather than run something else.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field

from robot_driver.errors import LimitExceededError
from robot_driver.limits import clamp_fields
from vlmpc_types import SkillCommand

#: Unitree's documented Move range: the most any setting may allow.
MOVE_VX = (-2.5, 3.8)
MOVE_VY = 1.0
MOVE_VYAW = 4.0


class Go2Limits(BaseModel):
    """Move's allowed ranges; anything outside is clamped and logged."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    vx_min: float = Field(default=-0.3, ge=MOVE_VX[0], le=0.0)
    vx_max: float = Field(default=0.6, ge=0.0, le=MOVE_VX[1])
    vy_max: float = Field(default=0.3, ge=0.0, le=MOVE_VY)
    yaw_speed_max: float = Field(default=0.8, ge=0.0, le=MOVE_VYAW)
    #: longest skill (seconds); the skill tables' longest is 12 s
    duration_max: float = Field(default=30.0, gt=0.0)

    def bounds(self) -> dict[str, tuple[float, float]]:
        return {
            "vx": (self.vx_min, self.vx_max),
            "vy": (-self.vy_max, self.vy_max),
            "yaw_speed": (-self.yaw_speed_max, self.yaw_speed_max),
            "duration": (0.0, self.duration_max),
        }

    def clamp_move(self, vx: float, vy: float, vyaw: float) -> tuple[float, float, float]:
        """The link process's last guard on a Move about to go out: clamped, and zero for a
        non-finite value (the wire must get something safe)."""
        if not all(math.isfinite(v) for v in (vx, vy, vyaw)):
            return 0.0, 0.0, 0.0
        return (
            min(max(vx, self.vx_min), self.vx_max),
            min(max(vy, -self.vy_max), self.vy_max),
            min(max(vyaw, -self.yaw_speed_max), self.yaw_speed_max),
        )


def clamp_skill(command: SkillCommand, limits: Go2Limits) -> tuple[SkillCommand, tuple[str, ...]]:
    """(the command within limits, the names of the clamped fields).

    LimitExceededError for a non-finite or negative value, or a skill that needs a body height
    (sport mode's Move cannot lower the body)."""
    for name in ("vx", "vy", "yaw_speed", "body_height", "duration"):
        if not math.isfinite(getattr(command, name)):
            raise LimitExceededError(f"{name}={getattr(command, name)!r} is not a finite number")
    if command.duration < 0:
        raise LimitExceededError(f"duration {command.duration} s is negative")
    if command.body_height != 0.0:
        raise LimitExceededError(
            f"{command.skill} asks for a body height of {command.body_height:g} m; the Go2's "
            "sport mode cannot change it (skill table go2)"
        )
    changes = clamp_fields(command, limits.bounds())
    if not changes:
        return command, ()
    return command.with_changes(**changes), tuple(changes)
