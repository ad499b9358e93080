"""Test doubles for the runner: a kinematic robot and a planner that follows a script.

The fake robot is a real `Robot`: execution takes `duration * time_scale` seconds of wall time
(so stops can land mid-skill), cancellation stops it, and every stop is timestamped so tests
can check that the robot was left still.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Iterable

import numpy as np

from planner.base import Decision, Planner
from robot_driver.errors import LinkLostError
from robot_driver.robot import Robot, RobotState
from vlmpc_types import ExecutionResult, Magnitude, Observation, Pose, Skill, SkillCommand


class FakeRobot(Robot):
    name = "fake"

    def __init__(
        self,
        *,
        physical: bool = False,
        time_scale: float = 0.0,
        goal_after: int | None = None,
        fail_after: int | None = None,
        frame_size: tuple[int, int] = (64, 48),
    ) -> None:
        self.physical = physical
        self.frame_size = frame_size
        self._rng = np.random.default_rng(7)
        self.time_scale = time_scale
        self.goal_after = goal_after
        self.fail_after = fail_after
        self.pose = Pose(0.0, 0.0, 0.0)
        self.connected = False
        self.moving = False
        self.executed: list[SkillCommand] = []
        self.stops: list[float] = []
        self.estops: list[float] = []
        self.started = asyncio.Event()

    async def connect(self) -> None:
        self.connected = True

    async def close(self) -> None:
        self.connected = False

    async def execute(self, command: SkillCommand) -> ExecutionResult:
        if self.fail_after is not None and len(self.executed) >= self.fail_after:
            raise LinkLostError("fake link lost")
        before = self.pose
        self.moving = True
        self.started.set()
        try:
            if self.time_scale > 0:
                await asyncio.sleep(command.duration * self.time_scale)
        except asyncio.CancelledError:
            self.moving = False
            self.stops.append(time.monotonic())
            raise
        finally:
            self.started.clear()
        self.moving = False
        self.executed.append(command)
        yaw = before.yaw + command.yaw_speed * command.duration
        dist = command.vx * command.duration
        self.pose = Pose(before.x + dist * math.cos(yaw), before.y + dist * math.sin(yaw), yaw)
        reached = self.goal_after is not None and len(self.executed) >= self.goal_after
        return ExecutionResult(
            applied=command,
            seconds=command.duration,
            pose_before=before,
            pose_after=self.pose,
            moved=True,
            goal_reached=reached,
        )

    async def stop(self) -> None:
        self.moving = False
        self.stops.append(time.monotonic())

    async def estop(self) -> None:
        self.moving = False
        self.estops.append(time.monotonic())

    async def observe(self) -> Observation:
        width, height = self.frame_size
        if width > 64:  # big noisy frames: hundreds of kB of JPEG each
            rgb = self._rng.integers(0, 255, (height, width, 3), dtype=np.uint8)
        else:
            rgb = np.zeros((height, width, 3), dtype=np.uint8)
            rgb[..., 0] = int(len(self.executed) * 37 % 255)
            rgb[10:20, 10:30, 1] = 200
        return Observation(rgb=rgb, timestamp=time.time(), pose=self.pose)

    def state(self) -> RobotState:
        return RobotState(connected=self.connected, moving=self.moving)


class ScriptedPlanner(Planner):
    """Plays decisions in order, then repeats the last; counts observe_result calls."""

    method = "scripted"

    def __init__(self, decisions: Iterable[Decision]) -> None:
        self.decisions = list(decisions)
        self.calls = 0
        self.results: list[ExecutionResult] = []

    async def decide(self, observation: Observation) -> Decision:
        decision = self.decisions[min(self.calls, len(self.decisions) - 1)]
        self.calls += 1
        return Decision(
            skill=decision.skill,
            magnitude=decision.magnitude,
            progress=decision.progress,
            reasoning=decision.reasoning,
            raw=list(decision.raw),
            error=decision.error,
        )

    def observe_result(self, result: ExecutionResult) -> None:
        self.results.append(result)


def walk(magnitude: Magnitude = Magnitude.SMALL, progress: bool | None = True) -> Decision:
    return Decision(
        skill=Skill.WALK,
        magnitude=magnitude,
        progress=progress,
        reasoning="path ahead is free",
        raw=[f"path ahead is free. yes Walk {magnitude.value}"],
    )


def garbled() -> Decision:
    return Decision(skill=None, magnitude=None, raw=["???", "???"], error="reply not parseable")
