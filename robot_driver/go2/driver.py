"""Go2Driver: skills as sport-mode Move streamed over the Go2's link, with stop, e-stop (Damp)
and the operator's calls.

A skill (`SkillCommand`) becomes Move(vx, vy, vyaw), re-sent at `rate_hz` by the link process
for the skill's seconds; at its end the link sends StopMove and streams zero Move. The deadline
lives in the link's stream thread, so a late or dead event loop cannot stretch a skill.
Commands are clamped to the configured limits first (every clamp logged) and once more by the
link. Stop and e-stop go out at once (`send_now`), also while a skill's task is awaited.
StandUp, BalanceStand and RecoveryStand are the operator's calls: each waits for the robot's
reply and raises `SportCallError` with its code when it is not 0. A lost link process
(`LinkLostError`) fails the skill in flight and is passed to the fault listeners at once.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable

from robot_driver.errors import NotConnectedError, RobotError
from robot_driver.go2.limits import clamp_skill
from robot_driver.go2.link import Go2Link, Go2LinkHealth
from robot_driver.go2.link_state import Go2State
from robot_driver.go2.rpc import describe_code
from robot_driver.go2.settings import Go2Settings
from robot_driver.link.driver import EstopActiveError as EstopActiveError  # the tests raise it
from robot_driver.link.driver import LinkDriver
from vlmpc_types import ExecutionResult, Pose, SkillCommand

log = logging.getLogger(__name__)

#: The operator's calls (sport api names the link passes on).
OPERATOR_CALLS = ("StandUp", "BalanceStand", "RecoveryStand", "StandDown")


class SportCallError(RobotError):
    """A sport call the robot refused or did not answer (the code says which)."""

    def __init__(self, call: str, code: int) -> None:
        super().__init__(f"Go2 {call} failed: {describe_code(code)}")
        self.call, self.code = call, code


def pose_of(state: Go2State) -> Pose:
    """Odometry pose: position x/y from sport mode, yaw from the IMU, z = body height."""
    return Pose(x=state.position[0], y=state.position[1], yaw=state.rpy[2], z=state.body_height)


class Go2Driver(LinkDriver[Go2State, Go2LinkHealth]):
    """Sport-mode control of a Go2 over DDS. `async with` connects and leaves it still."""

    robot = "Go2"
    settings: Go2Settings
    link: Go2Link

    def __init__(
        self, settings: Go2Settings | None = None, clock: Callable[[], float] = time.monotonic
    ) -> None:
        settings = settings or Go2Settings()
        super().__init__(settings, Go2Link(settings, clock=clock), clock)

    pose_of = staticmethod(pose_of)

    # motion --------------------------------------------------------------------------------
    async def execute(self, command: SkillCommand) -> ExecutionResult:
        """Run one skill as Move for its duration, then StopMove; cancellation stops at once."""
        self._require_ready()
        applied, clamped = clamp_skill(command, self.settings.limits)
        self._log_clamps(command, applied, clamped, log)
        before = self.pose()
        self._interrupt = asyncio.Event()
        self._trip = None
        start = self._clock()
        self.link.set_motion(applied.vx, applied.vy, applied.yaw_speed, start + applied.duration)
        self.link.send_now()
        return await self._skill_runs(applied, clamped, before, start)

    async def estop(self) -> None:
        """Damp (motors limp, the robot sinks down) until `release_estop()`."""
        self._interrupt.set()
        self._estopped = True
        self.link.clear_motion()
        self.link.damp(True)
        self.link.send_now()
        log.warning("go2: e-stop, Damp")

    async def release_estop(self) -> None:
        """Leave damping; the robot lies until the operator stands it up (`stand_up()`)."""
        self._estopped = False
        self.link.damp(False)

    # the operator's calls -------------------------------------------------------------------
    async def stand_up(self) -> None:
        """StandUp, then BalanceStand (sport mode walks only from the balance stand)."""
        await self.call("StandUp")
        await self.call("BalanceStand")

    async def balance_stand(self) -> None:
        await self.call("BalanceStand")

    async def recovery_stand(self) -> None:
        """Right a fallen robot and stand (needs release_estop() after a Damp)."""
        await self.call("RecoveryStand")

    async def call(self, name: str) -> None:
        """One sport call through the link; SportCallError unless the robot answered 0."""
        if self._lost is not None:
            raise self._lost
        if not self.connected:
            raise NotConnectedError("Go2 driver is not connected")
        code = await self.link.call(name)
        if code != 0:
            raise SportCallError(name, code)
        log.info("go2: %s done", name)

    def _halt(self) -> None:
        """StopMove, then zero Move streamed (the link's idle)."""
        self.link.clear_motion()
        self.link.send_now()
