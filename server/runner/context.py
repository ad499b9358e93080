"""What one episode is (`EpisodeConfig`) and the parts each of its steps works with."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from planner.base import Planner
from planner.skills import SkillTable
from robot_driver.robot import Robot
from server.events import EventBus
from server.runner.goal import EpisodeControl, GoalHook
from server.runner.listeners import StepListener
from server.runner.live import LiveFrames
from server.runner.operator import Operator
from server.runner.recorder import Recorder
from server.runner.totals import Ledger
from server.settings import RunnerSettings
from server.state import EpisodeState


@dataclass(frozen=True, slots=True)
class EpisodeConfig:
    id: str
    #: the robot's kind (a shipped backend's name: sim, go1, emulator, go2, go2-emulator)
    backend: str
    method: str
    model: str | None
    budget_s: float
    override: bool
    physical: bool
    #: the robot's name (a robots file's, or its kind's for a shipped backend)
    robot: str = ""

    @property
    def robot_name(self) -> str:
        return self.robot or self.backend


@dataclass(frozen=True, slots=True)
class StepParts:
    """The episode's parts a step uses; `end` asks the episode to end (the first reason wins),
    `control` is what the goal hook may do to the episode."""

    config: EpisodeConfig
    settings: RunnerSettings
    robot: Robot
    planner: Planner
    skills: SkillTable
    bus: EventBus
    recorder: Recorder
    live: LiveFrames
    operator: Operator
    ledger: Ledger
    listeners: Sequence[StepListener]
    goal: GoalHook | None
    control: EpisodeControl
    end: Callable[[EpisodeState, str], None]
