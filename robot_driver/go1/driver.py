"""Go1Driver: skills as held high-level commands, with stop, e-stop and the watchdog.

A skill (`SkillCommand`) becomes mode 2 (target velocity) with its gait, velocities and body
height, streamed for its duration; then the robot stands still keeping that body height — the
paper's code kept sending mode 2 with the lowered height so the robot "stays frozen in the
position it was left in". The deadline lives in the link process's sender thread, so a late
or dead event loop cannot stretch a skill. Commands are clamped to the configured limits first
(and once more by the link process). A lost link process (`LinkLostError`) fails the skill in
flight and is passed to the fault listeners at once (`robot_driver.link.driver`).
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from collections.abc import Callable

from robot_driver.go1.codec import HighCmd, HighState, Mode
from robot_driver.go1.link import Go1Link, LinkHealth
from robot_driver.go1.settings import Go1Settings
from robot_driver.limits import clamp_command
from robot_driver.link.driver import EstopActiveError as EstopActiveError  # the tests raise it
from robot_driver.link.driver import LinkDriver
from vlmpc_types import ExecutionResult, Gait, Pose, SkillCommand

log = logging.getLogger(__name__)


def motion_cmd(command: SkillCommand) -> HighCmd:
    """The HighCmd a skill streams (mode 2, as the paper's code sends every skill)."""
    return HighCmd(
        mode=Mode.WALK,
        gait_type=int(command.gait),
        body_height=command.body_height,
        velocity=(command.vx, command.vy),
        yaw_speed=command.yaw_speed,
    )


def still_cmd(body_height: float, gait: Gait) -> HighCmd:
    """Stand still at a kept body height: mode 2, zero velocity (the paper's frozen posture)."""
    return HighCmd(mode=Mode.WALK, gait_type=int(gait), body_height=body_height)


def pose_of(state: HighState) -> Pose:
    """Odometry pose: position x/y from the controller, yaw from the IMU, z = body height."""
    return Pose(x=state.position[0], y=state.position[1], yaw=state.imu.rpy[2], z=state.body_height)


class Go1Driver(LinkDriver[HighState, LinkHealth]):
    """High-level Go1 control over UDP. `async with` connects and always leaves it still."""

    robot = "Go1"
    settings: Go1Settings
    link: Go1Link

    def __init__(
        self, settings: Go1Settings | None = None, clock: Callable[[], float] = time.monotonic
    ) -> None:
        settings = settings or Go1Settings()
        super().__init__(settings, Go1Link(settings, clock=clock), clock)
        self._kept_height = 0.0
        self._kept_gait = Gait.TROT

    pose_of = staticmethod(pose_of)

    # motion --------------------------------------------------------------------------------
    async def execute(self, command: SkillCommand) -> ExecutionResult:
        """Run one skill for its duration, then stand still; cancellation stops at once."""
        self._require_ready()
        applied, clamped = clamp_command(command, self.settings.limits)
        self._log_clamps(command, applied, clamped, log)
        before = self.pose()
        self._interrupt = asyncio.Event()
        self._trip = None
        self._kept_height, self._kept_gait = applied.body_height, applied.gait
        start = self._clock()
        self.link.set_motion(motion_cmd(applied), until=start + applied.duration)
        self.link.set_idle(still_cmd(self._kept_height, self._kept_gait))
        self.link.send_now()
        return await self._skill_runs(applied, clamped, before, start)

    async def drive(self, command: SkillCommand) -> SkillCommand:
        """Open-ended motion (teleop): streams until stop(); the caller must feed() it.

        Returns the command after clamping. Not feeding within `feed_timeout` stops the robot.
        """
        self._require_ready()
        applied, clamped = clamp_command(command, self.settings.limits)
        self._log_clamps(command, applied, clamped, log)
        self._kept_height, self._kept_gait = applied.body_height, applied.gait
        self.link.set_motion(motion_cmd(applied), until=math.inf, fed=True)
        self.link.set_idle(still_cmd(self._kept_height, self._kept_gait))
        self.link.send_now()
        return applied

    def feed(self) -> None:
        """Keep an open-ended `drive()` alive."""
        self.link.feed()

    async def estop(self) -> None:
        """Damping (motors limp, the robot sinks down) until `release_estop()`."""
        self._interrupt.set()
        self._estopped = True
        self.link.clear_motion()
        self.link.set_damping(HighCmd(mode=Mode.DAMPING))
        self.link.send_now()
        log.warning("go1: e-stop, damping")

    async def release_estop(self) -> None:
        """Leave damping for the controller's default stand (mode 0)."""
        self._estopped = False
        self._kept_height = 0.0
        self.link.set_idle(HighCmd())
        self.link.set_damping(None)
        self.link.send_now()

    def _halt(self) -> None:
        """Zero velocity, keeping the body height."""
        self.link.clear_motion()
        self.link.set_idle(still_cmd(self._kept_height, self._kept_gait))
        self.link.send_now()
