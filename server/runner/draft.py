"""The draft of one step: what it saw, decided and did, recorded whole or partly (a stop can
cut it short). Skills stay enums here; they become text only in events and rows."""

from __future__ import annotations

import asyncio
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from planner.base import Decision
from server.db.frames import StoredFrame
from server.db.models import Step
from server.runner.totals import DecisionCost
from vlmpc_types import ExecutionResult, Magnitude, Pose, Skill, SkillCommand


@dataclass(slots=True)
class StepDraft:
    index: int
    started_at: datetime
    t0: float
    pose_before: Pose | None = None
    frame: StoredFrame | None = None
    depth: StoredFrame | None = None
    intrinsics: dict[str, Any] | None = None
    decision: Decision | None = None
    cost: DecisionCost | None = None
    source: str = "planner"
    skill: Skill | None = None
    magnitude: Magnitude | None = None
    command: SkillCommand | None = None
    skill_t0: float | None = None
    result: ExecutionResult | None = None
    error: str | None = None
    recording: asyncio.Future[Step] | None = None

    @property
    def decide_seconds(self) -> float:
        return self.cost.seconds if self.cost is not None else 0.0

    @property
    def chosen(self) -> tuple[Skill, Magnitude] | None:
        """The skill to execute, once the planner (or the operator) chose one."""
        if self.skill is None or self.magnitude is None:
            return None
        return self.skill, self.magnitude
