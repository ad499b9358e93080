"""The step in flight, as a watcher who joins mid-step needs it at once.

The snapshot a watcher gets holds the recorded steps only; what the runner is doing right now
(asking the model, waiting for the operator, executing a skill) would otherwise only show with
the next events. `in_flight()` reads it from the runner's current step: the `model_reply` and
`decision` events it published, the skill with its start and duration, the pending proposal.
It is computed on the event loop, between the runner's awaits, so it is consistent with the
bus's sequence number read at the same moment.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any, Literal, TypeVar

from pydantic import BaseModel, Field

from server.schemas import EpisodeDetail, Proposal, UtcDatetime

if TYPE_CHECKING:
    from server.runner.episode import EpisodeRunner
    from server.runner.step import StepRun

Phase = Literal["deciding", "awaiting_goal", "awaiting_operator", "executing", "recording"]
NowT = TypeVar("NowT", bound=BaseModel)


class ReplyNow(BaseModel):
    """The planner's answer for the step in flight (as the `model_reply` event carries it)."""

    reasoning: str
    plan: list[list[str]]
    raw: list[str]
    latency_s: float
    usage: dict[str, Any]
    error: str | None = None


class DecisionNow(BaseModel):
    """What will be executed (as the `decision` event carries it)."""

    skill: str | None
    magnitude: str | None
    progress: bool | None
    source: str
    error: str | None = None


class SkillNow(BaseModel):
    skill: str
    magnitude: str
    duration: float = Field(description="Seconds the skill is held (budget-capped).")
    started_ts: float = Field(description="Wall-clock start (epoch seconds, like event ts).")
    elapsed_s: float = Field(description="Seconds since it started, by the server's clock.")
    finished: bool = False
    seconds: float | None = Field(default=None, description="Executed seconds once finished.")


class GoalNow(BaseModel):
    """The goal detector's "reached", waiting for the operator's answer (operator success mode)."""

    step: int
    distance_m: float | None
    source: str
    reason: str
    proposed_at: float = Field(description="Wall-clock time of the proposal (epoch seconds).")


class InFlight(BaseModel):
    """The step the runner is on; None between steps."""

    step: int
    phase: Phase
    started_at: UtcDatetime
    method: str
    model: str | None
    reply: ReplyNow | None = None
    decision: DecisionNow | None = None
    skill: SkillNow | None = None
    pending: Proposal | None = None
    goal: GoalNow | None = Field(
        default=None, description="The goal proposal waiting for the operator, if one waits."
    )


class EpisodeNow(EpisodeDetail):
    """An episode with its steps and, while it runs here, the step in flight."""

    current: InFlight | None = None


def in_flight(runner: EpisodeRunner) -> InFlight | None:
    """The runner's current step, or None between steps (and once the episode has ended)."""
    step = runner.current
    if step is None or step.recorded or runner.done:
        return None
    pending = runner.pending
    reply = _as(ReplyNow, step.reply)
    decided = _as(DecisionNow, step.decision) if pending is None else None
    skill = _skill_now(step)
    goal = runner.goal.pending if runner.goal is not None else None
    phase: Phase
    if goal is not None:
        phase = "awaiting_goal"
    elif step.reply is None:
        phase = "deciding"
    elif pending is not None:
        phase = "awaiting_operator"
    elif skill is not None and not skill.finished:
        phase = "executing"
    else:
        phase = "recording"
    return InFlight(
        step=step.index,
        phase=phase,
        started_at=step.draft.started_at,
        method=runner.config.method,
        model=runner.config.model,
        reply=reply,
        decision=decided,
        skill=skill,
        pending=pending,
        goal=None if goal is None else GoalNow.model_validate(goal.to_dict()),
    )


def _as(model: type[NowT], event: BaseModel | None) -> NowT | None:
    """The fields of a published event that the in-flight view repeats."""
    if event is None:
        return None
    return model.model_validate(event.model_dump(include=set(model.model_fields)))


def _skill_now(step: StepRun) -> SkillNow | None:
    draft = step.draft
    if draft.command is None or draft.skill_t0 is None:
        return None
    elapsed = time.monotonic() - draft.skill_t0
    result = draft.result
    return SkillNow(
        skill=draft.command.skill.value,
        magnitude=draft.command.magnitude.value,
        duration=draft.command.duration,
        started_ts=time.time() - elapsed,
        elapsed_s=round(elapsed, 3),
        finished=result is not None,
        seconds=result.seconds if result is not None else None,
    )
