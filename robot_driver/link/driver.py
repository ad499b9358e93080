"""What a driver over a link process is, whatever the robot: connecting and closing, the
watchdog's trips and a lost link, e-stop state, the pose before and after a skill.

`Go1Driver` and `Go2Driver` add what their robots say differently: how a skill becomes
commands, what stopping sends, and how a state gives a pose. A lost link process
(`LinkLostError`) fails the skill in flight and is passed to the fault listeners at once.
"""

from __future__ import annotations

import abc
import asyncio
import time
from collections.abc import Callable, Sequence
from typing import Any, Generic, Self, TypeVar

from robot_driver.errors import LinkLostError, NotConnectedError, RobotError
from robot_driver.link.client import LinkClient
from robot_driver.link.end import WatchdogTrip
from vlmpc_types import ExecutionResult, Pose, SkillCommand

#: Movement below these is "did not move" in ExecutionResult.moved (odometry noise level).
MOVED_DISTANCE = 0.05
MOVED_YAW = 0.05
#: How long to wait for a fresh state after a skill, for the pose after it.
POSE_AFTER_WAIT = 0.1

T = TypeVar("T")
H = TypeVar("H")


class EstopActiveError(RobotError):
    """The driver is in e-stop (damping); motion needs `release_estop()` first."""


class LinkDriver(abc.ABC, Generic[T, H]):
    """A robot driven through its link process. `async with` connects and leaves it still."""

    #: the robot's name in messages ("Go1")
    robot: str

    def __init__(
        self, settings: Any, link: LinkClient[T, H], clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.settings = settings
        self._clock = clock
        self.link = link
        self._connected = False
        self._estopped = False
        self._interrupt = asyncio.Event()
        self._trip: WatchdogTrip | None = None
        self._lost: LinkLostError | None = None
        self._fault_listeners: list[Callable[[RobotError], None]] = []

    # what the robot says -------------------------------------------------------------------
    @staticmethod
    @abc.abstractmethod
    def pose_of(state: T) -> Pose:
        """The odometry pose a state gives."""

    @abc.abstractmethod
    def _halt(self) -> None:
        """Stand still now (the skill in flight is over)."""

    # lifecycle ---------------------------------------------------------------------------
    @property
    def connected(self) -> bool:
        return self._connected and self.link.is_open

    async def connect(self) -> None:
        """Open the link and wait for the first valid state (LinkLostError if none)."""
        if self._connected and self._lost is None:
            return
        if self._lost is not None:  # a lost link: attach anew (to a new link process)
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
        """Stop, stand still once more, release the link. Idempotent."""
        self._interrupt.set()
        self._connected = False
        await self.link.close()

    async def __aenter__(self) -> Self:
        await self.connect()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def stop(self) -> None:
        """Zero velocity now. Safe before connect and after close."""
        self._interrupt.set()
        self._halt()

    # views ---------------------------------------------------------------------------------
    @property
    def estopped(self) -> bool:
        return self._estopped

    @property
    def moving(self) -> bool:
        return self.link.moving

    def pose(self) -> Pose | None:
        state = self.link.state
        return None if state is None else self.pose_of(state)

    def health(self) -> H:
        return self.link.health()

    def add_fault_listener(self, listener: Callable[[RobotError], None]) -> None:
        """Call `listener` when the link is lost between calls (see Robot.add_fault_listener)."""
        self._fault_listeners.append(listener)

    # for the subclasses' skills ------------------------------------------------------------
    def _require_ready(self) -> None:
        if self._lost is not None:
            raise self._lost
        if not self.connected:
            raise NotConnectedError(f"{self.robot} driver is not connected")
        if self._estopped:
            raise EstopActiveError("e-stop is active; call release_estop() first")

    def _log_clamps(
        self, command: SkillCommand, applied: SkillCommand, clamped: Sequence[str], log: Any
    ) -> None:
        """Every clamp to the limits, logged with what it changed."""
        if not clamped:
            return
        changes = ", ".join(
            f"{name} {getattr(command, name):g}->{getattr(applied, name):g}" for name in clamped
        )
        log.warning(
            "%s: %s %s clamped to limits: %s",
            self.robot.lower(),
            command.skill.value,
            command.magnitude.value,
            changes,
        )

    def _on_trip(self, trip: WatchdogTrip) -> None:
        self._trip = trip
        self._interrupt.set()

    def _on_lost(self, error: LinkLostError) -> None:
        """The link process died, stopped answering or took control back: no more commands
        reach the robot from here; the skill in flight and every listener hear of it now."""
        self._lost = error
        self._interrupt.set()
        for listener in list(self._fault_listeners):
            listener(error)

    async def _skill_runs(
        self, applied: SkillCommand, clamped: tuple[str, ...], before: Pose | None, start: float
    ) -> ExecutionResult:
        """Wait out a started skill (the link ends it at its deadline), or its stop, trip or
        lost link; cancellation stops the robot at once."""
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
                f"{self.robot} state silent for more than {self.settings.state_timeout:g} s; "
                "stopped"
            )
        after = await self._fresh_pose()
        return ExecutionResult(
            applied=applied,
            seconds=min(end - start, applied.duration),
            pose_before=before,
            pose_after=after,
            stopped=stopped,
            moved=moved(before, after),
            clamped=clamped,
            info={"watchdog": trip.value} if trip else {},
        )

    async def _fresh_pose(self) -> Pose | None:
        try:
            return self.pose_of(await self.link.wait_state(POSE_AFTER_WAIT))
        except LinkLostError:
            return self.pose()


def moved(before: Pose | None, after: Pose | None) -> bool | None:
    """Did the body move or turn more than odometry noise (None: no pose to tell)?"""
    if before is None or after is None:
        return None
    return (
        before.distance_to(after) > MOVED_DISTANCE or abs(before.yaw_change_to(after)) > MOVED_YAW
    )
