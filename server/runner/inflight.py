"""The step in flight, as a watcher who joins mid-step needs it at once.

The snapshot a watcher gets holds the recorded steps only; what the runner is doing right now
(asking the model, waiting for the operator, executing a skill) would otherwise only show with
the next events. `in_flight()` reads it from the runner's draft of the current step: the
model's reply, the decision, the skill with its start and duration, the pending proposal. It
is computed on the event loop, between the runner's awaits, so it is consistent with the bus's
sequence number read at the same moment.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, Field

from server.schemas import EpisodeDetail, Proposal, UtcDatetime

if TYPE_CHECKING:
    from server.runner.episode import EpisodeRunner

Phase = Literal["deciding", "awaiting_operator", "executing", "recording"]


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


class EpisodeNow(EpisodeDetail):
    """An episode with its steps and, while it runs here, the step in flight."""

    current: InFlight | None = None


def in_flight(runner: EpisodeRunner) -> InFlight | None:
    """The runner's current step, or None between steps (and once the episode has ended)."""
    draft = runner._draft
    if draft is None or runner.done:
        return None
    decision = draft.decision
    pending = runner.pending
    reply = None
    if decision is not None:
        reply = ReplyNow(
            reasoning=decision.reasoning,
            plan=[[s.value, m.value] for s, m in decision.plan],
            raw=list(decision.raw),
            latency_s=draft.decide_seconds,
            usage=decision.to_dict()["usage"],
            error=decision.error,
        )
    decided = None
    if decision is not None and pending is None:
        decided = DecisionNow(
            skill=draft.skill,
            magnitude=draft.magnitude,
            progress=decision.progress,
            source=draft.source,
            error=draft.error,
        )
    skill = None
    if draft.command is not None and draft.skill_t0 is not None:
        elapsed = time.monotonic() - draft.skill_t0
        result = draft.result
        skill = SkillNow(
            skill=draft.command.skill.value,
            magnitude=draft.command.magnitude.value,
            duration=draft.command.duration,
            started_ts=time.time() - elapsed,
            elapsed_s=round(elapsed, 3),
            finished=result is not None,
            seconds=result.seconds if result is not None else None,
        )
    phase: Phase
    if decision is None:
        phase = "deciding"
    elif pending is not None:
        phase = "awaiting_operator"
    elif skill is not None and not skill.finished:
        phase = "executing"
    else:
        phase = "recording"
    return InFlight(
        step=draft.index,
        phase=phase,
        started_at=draft.started_at,
        method=runner.config.method,
        model=runner.config.model,
        reply=reply,
        decision=decided,
        skill=skill,
        pending=pending,
    )
