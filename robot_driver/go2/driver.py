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

from robot_driver.errors import LinkLostError, NotConnectedError, RobotError
from robot_driver.go2.limits import clamp_skill
from robot_driver.go2.link import Go2Link, Go2LinkHealth
from robot_driver.go2.link_state import Go2State
from robot_driver.go2.rpc import describe_code
from robot_driver.go2.settings import Go2Settings
from robot_driver.link.end import WatchdogTrip
from vlmpc_types import ExecutionResult, Pose, SkillCommand

log = logging.getLogger(__name__)

#: Movement below these is "did not move" in ExecutionResult.moved (odometry noise level).
MOVED_DISTANCE = 0.05
MOVED_YAW = 0.05
#: How long to wait for a fresh state after a skill, for the pose after it.
POSE_AFTER_WAIT = 0.1
#: The operator's calls (sport api names the link passes on).
OPERATOR_CALLS = ("StandUp", "BalanceStand", "RecoveryStand", "StandDown")


class EstopActiveError(RobotError):
    """The driver is in e-stop (Damp); motion needs `release_estop()` first."""


class SportCallError(RobotError):
    """A sport call the robot refused or did not answer (the code says which)."""

    def __init__(self, call: str, code: int) -> None:
        super().__init__(f"Go2 {call} failed: {describe_code(code)}")
        self.call, self.code = call, code


def pose_of(state: Go2State) -> Pose:
    """Odometry pose: position x/y from sport mode, yaw from the IMU, z = body height."""
    return Pose(x=state.position[0], y=state.position[1], yaw=state.rpy[2], z=state.body_height)


class Go2Driver:
    """Sport-mode control of a Go2 over DDS. `async with` connects and leaves it still."""

    def __init__(
        self, settings: Go2Settings | None = None, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.settings = settings or Go2Settings()
        self._clock = clock
        self.link = Go2Link(self.settings, clock=clock)
        self._connected = False
        self._estopped = False
        self._interrupt = asyncio.Event()
        self._trip: WatchdogTrip | None = None
        self._lost: LinkLostError | None = None
        self._fault_listeners: list[Callable[[RobotError], None]] = []

    # lifecycle ---------------------------------------------------------------------------
    @property
    def connected(self) -> bool:
        return self._connected and self.link.is_open

    async def connect(self) -> None:
        """Open the link and wait for the first rt/sportmodestate (LinkLostError if none)."""
        if self._connected and self._lost is None:
            return
        if self._lost is not None:
            await self.link.close()
            self._connected = False
        self._lost = None
        await self.link.open(on_trip=self._on_trip, on_lost=self._on_lost)
        try:
            await self.link.wait_state(self.settings.connect_timeout)
        except BaseException:
            await self.link.close()
            raise
        self._estopped = self.link.damping_on_attach
        self._connected = True

    async def close(self) -> None:
        """Stop (StopMove, zero Move), release the link. Idempotent."""
        self._interrupt.set()
        self._connected = False
        await self.link.close()

    async def __aenter__(self) -> Go2Driver:
        await self.connect()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    # motion --------------------------------------------------------------------------------
    async def execute(self, command: SkillCommand) -> ExecutionResult:
        """Run one skill as Move for its duration, then StopMove; cancellation stops at once."""
        self._require_ready()
        applied, clamped = clamp_skill(command, self.settings.limits)
        if clamped:
            changes = ", ".join(
                f"{name} {getattr(command, name):g}->{getattr(applied, name):g}" for name in clamped
            )
            log.warning(
                "go2: %s %s clamped to limits: %s",
                command.skill.value,
                command.magnitude.value,
                changes,
            )
        before = self.pose()
        self._interrupt = asyncio.Event()
        self._trip = None
        start = self._clock()
        self.link.set_motion(applied.vx, applied.vy, applied.yaw_speed, start + applied.duration)
        self.link.send_now()
        try:
            await asyncio.wait_for(self._interrupt.wait(), applied.duration)
        except TimeoutError:
            pass
        except asyncio.CancelledError:
            self._halt()
            raise
        end = self._clock()
        stopped = self._interrupt.is_set()
        if stopped:
            self._halt()
        if self._lost is not None:
            raise self._lost
        trip = self._trip
        if trip is WatchdogTrip.STATE_SILENT:
            raise LinkLostError(
                f"Go2 state silent for more than {self.settings.state_timeout:g} s; stopped"
            )
        after = await self._fresh_pose()
        return ExecutionResult(
            applied=applied,
            seconds=min(end - start, applied.duration),
            pose_before=before,
            pose_after=after,
            stopped=stopped,
            moved=_moved(before, after),
            clamped=clamped,
            info={"watchdog": trip.value} if trip else {},
        )

    async def stop(self) -> None:
        """StopMove and zero Move now. Safe before connect and after close."""
        self._interrupt.set()
        self._halt()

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

    # views ---------------------------------------------------------------------------------
    @property
    def estopped(self) -> bool:
        return self._estopped

    @property
    def moving(self) -> bool:
        return self.link.moving

    def pose(self) -> Pose | None:
        state = self.link.state
        return None if state is None else pose_of(state)

    def health(self) -> Go2LinkHealth:
        return self.link.health()

    # internals -----------------------------------------------------------------------------
    def _require_ready(self) -> None:
        if self._lost is not None:
            raise self._lost
        if not self.connected:
            raise NotConnectedError("Go2 driver is not connected")
        if self._estopped:
            raise EstopActiveError("e-stop is active; call release_estop() first")

    def _halt(self) -> None:
        self.link.clear_motion()
        self.link.send_now()

    def _on_trip(self, trip: WatchdogTrip) -> None:
        self._trip = trip
        self._interrupt.set()

    def _on_lost(self, error: LinkLostError) -> None:
        self._lost = error
        self._interrupt.set()
        for listener in list(self._fault_listeners):
            listener(error)

    def add_fault_listener(self, listener: Callable[[RobotError], None]) -> None:
        self._fault_listeners.append(listener)

    async def _fresh_pose(self) -> Pose | None:
        try:
            return pose_of(await self.link.wait_state(POSE_AFTER_WAIT))
        except LinkLostError:
            return self.pose()


def _moved(before: Pose | None, after: Pose | None) -> bool | None:
    if before is None or after is None:
        return None
    return (
        before.distance_to(after) > MOVED_DISTANCE or abs(before.yaw_change_to(after)) > MOVED_YAW
    )
