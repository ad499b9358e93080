"""A sweep's episodes read back from the database as plain records for reports and plots.

Everything a report shows comes from the database (the manifest only names the episodes), so
a report can be made again at any time, on any machine that reaches the database.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import dataclass, field
from typing import Any

from sqlalchemy import select
from sqlalchemy.ext.asyncio import AsyncSession, async_sessionmaker
from sqlalchemy.orm import selectinload

from server.db.engine import make_engine, make_sessionmaker
from server.db.models import Episode, ModelCall, Step
from server.eval.plan import Trial
from server.settings import Settings

#: latencies are kept to 0.1 ms from the start, so statistics made from the database and from
#: results.json (`vlmpc eval report`) come from the same numbers and print the same digits
LATENCY_DIGITS = 4
USAGE_FIELDS = (
    "prompt_tokens",
    "completion_tokens",
    "cached_tokens",
    "image_tokens",
    "images_sent",
    "estimated_image_tokens",
    "calls",
)


@asynccontextmanager
async def open_sessions(settings: Settings) -> AsyncIterator[async_sessionmaker[AsyncSession]]:
    """A session factory on the settings' database, disposed afterwards (no schema changes)."""
    engine = make_engine(settings.resolved_database_url)
    try:
        yield make_sessionmaker(engine)
    finally:
        await engine.dispose()


@dataclass(slots=True)
class StepPoint:
    """One step as a trajectory map draws it."""

    index: int
    skill: str | None
    magnitude: str | None
    progress: bool | None
    before: dict[str, float] | None
    after: dict[str, float] | None
    error: str | None

    def to_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "skill": self.skill,
            "magnitude": self.magnitude,
            "progress": self.progress,
            "pose_before": self.before,
            "pose_after": self.after,
            "error": self.error,
        }


@dataclass(slots=True)
class TrialRecord:
    trial: Trial
    episode_id: str
    state: str
    success: bool
    skill_seconds: float
    wall_seconds: float
    model_seconds: float
    steps: int
    end_reason: str | None
    #: the robot it ran on (a named robot's name, else its backend's)
    robot: str = ""
    usage: dict[str, int] = field(default_factory=dict)
    decide_seconds: list[float] = field(default_factory=list)
    call_latencies: list[float] = field(default_factory=list)
    path: list[StepPoint] = field(default_factory=list)

    @classmethod
    def of_episode(cls, trial: Trial, episode: Episode, **details: Any) -> TrialRecord:
        """The record of a finished episode; `details` are the optional per-step figures."""
        return cls(
            trial=trial,
            episode_id=episode.id,
            state=episode.state,
            success=episode.success,
            skill_seconds=episode.skill_seconds,
            wall_seconds=episode.wall_seconds,
            model_seconds=episode.model_seconds,
            steps=episode.step_count,
            end_reason=episode.end_reason,
            robot=episode.robot,
            **details,
        )

    @property
    def time_s(self) -> float:
        """The paper's time: executed skill seconds on success, the budget on failure."""
        return self.skill_seconds if self.success else self.trial.budget_s

    def to_dict(self) -> dict[str, Any]:
        return {
            **self.trial.to_dict(),
            "label": self.trial.arm.label,
            "episode_id": self.episode_id,
            "state": self.state,
            "success": self.success,
            "time_s": round(self.time_s, 3),
            "skill_seconds": round(self.skill_seconds, 3),
            "wall_seconds": round(self.wall_seconds, 3),
            "model_seconds": round(self.model_seconds, 3),
            "steps": self.steps,
            "end_reason": self.end_reason,
            "robot": self.robot,
            "usage": dict(self.usage),
            "decide_seconds": [round(x, LATENCY_DIGITS) for x in self.decide_seconds],
            "call_latencies": [round(x, LATENCY_DIGITS) for x in self.call_latencies],
            "path": [p.to_dict() for p in self.path],
        }


def usage_of(step: Step) -> dict[str, int]:
    usage = step.usage or {}
    return {name: int(usage.get(name) or 0) for name in USAGE_FIELDS}


async def load_records(
    sessions: async_sessionmaker[AsyncSession], trials: list[Trial], ids: dict[str, str]
) -> list[TrialRecord]:
    """Records for the trials that have an episode id, in the trials' order."""
    wanted = [t for t in trials if t.key in ids]
    episode_ids = [ids[t.key] for t in wanted]
    if not episode_ids:
        return []
    async with sessions() as session:
        episodes = {
            e.id: e
            for e in (
                await session.execute(
                    select(Episode)
                    .where(Episode.id.in_(episode_ids))
                    .options(selectinload(Episode.steps))
                )
            )
            .scalars()
            .all()
        }
        calls = (
            await session.execute(
                select(ModelCall.episode_id, ModelCall.latency_s).where(
                    ModelCall.episode_id.in_(episode_ids)
                )
            )
        ).all()
    latencies: dict[str, list[float]] = {}
    for episode_id, latency in calls:
        latencies.setdefault(episode_id, []).append(float(latency))
    records = []
    for trial in wanted:
        episode = episodes.get(ids[trial.key])
        if episode is not None:
            records.append(_record(trial, episode, latencies.get(episode.id, [])))
    return records


def _record(trial: Trial, episode: Episode, latencies: list[float]) -> TrialRecord:
    usage = dict.fromkeys(USAGE_FIELDS, 0)
    decide: list[float] = []
    path: list[StepPoint] = []
    for step in episode.steps:
        for name, value in usage_of(step).items():
            usage[name] += value
        if step.raw_reply or step.proposed_skill or step.error:  # the planner decided here
            decide.append(round(step.decide_seconds, LATENCY_DIGITS))
        path.append(
            StepPoint(
                step.index,
                step.skill,
                step.magnitude,
                step.progress,
                step.pose_before,
                step.pose_after,
                step.error,
            )
        )
    return TrialRecord.of_episode(
        trial,
        episode,
        usage=usage,
        decide_seconds=decide,
        call_latencies=[round(x, LATENCY_DIGITS) for x in latencies] if episode.model else [],
        path=path,
    )


async def existing_states(
    sessions: async_sessionmaker[AsyncSession], episode_ids: list[str]
) -> dict[str, str]:
    """Episode id -> state for the ids that exist."""
    if not episode_ids:
        return {}
    async with sessions() as session:
        rows = (
            await session.execute(
                select(Episode.id, Episode.state).where(Episode.id.in_(episode_ids))
            )
        ).all()
    return {episode_id: state for episode_id, state in rows}
