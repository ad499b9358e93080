"""The one seam every backend implements: sim, Go1 and emulator look alike to the runner."""

from __future__ import annotations

import abc
from collections.abc import Callable
from dataclasses import dataclass, field
from types import TracebackType
from typing import Any, Self

from robot_driver.errors import RobotError
from vlmpc_types import ExecutionResult, Observation, SkillCommand

#: Judges one observation during a skill: True when the goal is within reach (stop there).
GoalJudge = Callable[[Observation], bool]


@dataclass(frozen=True, slots=True)
class RobotState:
    """A health/state snapshot for dashboards and health checks."""

    connected: bool
    moving: bool
    detail: dict[str, Any] = field(default_factory=dict)


class Robot(abc.ABC):
    """An asynchronous robot backend.

    Contract:
    - `connect()` before use, `close()` after; both idempotent; `async with` does both.
    - `execute(command)` runs one skill for its duration and returns what was applied. If the
      awaiting task is cancelled the robot is stopped before the cancellation propagates.
    - `stop()` is always safe (also before connect or after close) and leaves the robot
      standing still; `estop()` goes further (damping on a real Go1).
    - `observe()` returns the current camera frame(s) and pose.
    """

    name: str = "robot"
    #: True for backends that move a physical robot (one active episode at a time).
    physical: bool = False

    @abc.abstractmethod
    async def connect(self) -> None: ...

    @abc.abstractmethod
    async def close(self) -> None: ...

    @abc.abstractmethod
    async def execute(self, command: SkillCommand) -> ExecutionResult: ...

    @abc.abstractmethod
    async def stop(self) -> None: ...

    async def estop(self) -> None:
        """Emergency stop; backends without damping treat it as stop()."""
        await self.stop()

    @abc.abstractmethod
    async def observe(self) -> Observation: ...

    @abc.abstractmethod
    def state(self) -> RobotState: ...

    def judge_goal_during_skills(self, judge: GoalJudge | None) -> bool:
        """Have the backend show `judge` its own camera frames while a skill runs and stop
        the skill where it says the goal is reached (`info["goal_seen"]` in the result).
        True when the backend does (the sim, at a fixed rate of sim time, so the result is the
        same on every run); False when it cannot, and the caller watches `observe()` itself.
        None stops the judging."""
        del judge
        return False

    def add_fault_listener(self, listener: Callable[[RobotError], None]) -> None:
        """Have `listener` called (in the event loop) with a fault the backend notices between
        calls — a Go1 whose link process died — so an episode can end at once, not at its
        next call. Backends that notice nothing on their own keep this default."""
        del listener

    async def __aenter__(self) -> Self:
        await self.connect()
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            await self.stop()
        finally:
            await self.close()
