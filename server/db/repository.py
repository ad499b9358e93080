"""Repository functions: each takes an AsyncSession and never commits (the caller does).

The runner's unit of work is one step: it adds the step, its model calls and the episode's new
totals, then commits, before the next skill starts.
"""

from __future__ import annotations

from collections.abc import Sequence
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import select, update
from sqlalchemy.dialects.postgresql import insert as pg_insert
from sqlalchemy.dialects.sqlite import insert as sqlite_insert
from sqlalchemy.ext.asyncio import AsyncSession
from sqlalchemy.orm import selectinload

from server.db.frames import StoredFrame
from server.db.models import Episode, Frame, ModelCall, Step
from server.state import OPEN_STATES, EpisodeState


def utcnow() -> datetime:
    return datetime.now(UTC)


async def add_episode(session: AsyncSession, episode: Episode) -> Episode:
    session.add(episode)
    await session.flush()
    return episode


async def get_episode(
    session: AsyncSession, episode_id: str, *, with_steps: bool = False
) -> Episode | None:
    query = select(Episode).where(Episode.id == episode_id)
    if with_steps:
        steps = selectinload(Episode.steps)
        query = query.options(steps.selectinload(Step.frame), steps.selectinload(Step.depth_frame))
    return (await session.execute(query)).scalar_one_or_none()


async def list_episodes(
    session: AsyncSession,
    *,
    state: str | None = None,
    method: str | None = None,
    course: str | None = None,
    backend: str | None = None,
    robot: str | None = None,
    limit: int = 50,
    offset: int = 0,
) -> Sequence[Episode]:
    query = select(Episode)
    for column, value in (
        (Episode.state, state),
        (Episode.method, method),
        (Episode.course, course),
        (Episode.backend, backend),
        (Episode.robot, robot),
    ):
        if value is not None:
            query = query.where(column == value)
    query = query.order_by(Episode.created_at.desc(), Episode.id).limit(limit).offset(offset)
    return (await session.execute(query)).scalars().all()


async def update_episode(session: AsyncSession, episode_id: str, **values: Any) -> None:
    await session.execute(update(Episode).where(Episode.id == episode_id).values(**values))


async def frame_id(session: AsyncSession, stored: StoredFrame) -> int:
    """The id of the frames row for a stored file, created on first sight of its hash.

    One `INSERT … ON CONFLICT DO NOTHING RETURNING id` (SQLite and PostgreSQL), so it can run
    inside the step's transaction: another episode storing the same picture at the same time
    makes it wait or do nothing, never fail (the id is then read by hash).
    """
    values = {
        "sha256": stored.sha256,
        "path": stored.path,
        "width": stored.width,
        "height": stored.height,
        "size": stored.size,
        "created_at": utcnow(),
    }
    insert = sqlite_insert if session.get_bind().dialect.name == "sqlite" else pg_insert
    statement = insert(Frame).values(**values).on_conflict_do_nothing(index_elements=["sha256"])
    created = (await session.execute(statement.returning(Frame.id))).scalar_one_or_none()
    if created is not None:
        return created
    existing = select(Frame.id).where(Frame.sha256 == stored.sha256)
    return (await session.execute(existing)).scalar_one()


async def add_step(session: AsyncSession, step: Step, calls: Sequence[ModelCall]) -> Step:
    session.add(step)
    await session.flush()
    for call in calls:
        call.step_id = step.id
        session.add(call)
    await session.flush()
    return step


async def get_step(session: AsyncSession, episode_id: str, index: int) -> Step | None:
    query = (
        select(Step)
        .where(Step.episode_id == episode_id, Step.index == index)
        .options(selectinload(Step.frame), selectinload(Step.model_calls))
    )
    return (await session.execute(query)).scalar_one_or_none()


async def mark_interrupted(session: AsyncSession, reason: str) -> list[str]:
    """Episodes a crash left open become interrupted; their steps stay as they were."""
    open_states = [s.value for s in OPEN_STATES]
    ids = list(
        (await session.execute(select(Episode.id).where(Episode.state.in_(open_states))))
        .scalars()
        .all()
    )
    if ids:
        await session.execute(
            update(Episode)
            .where(Episode.id.in_(ids))
            .values(state=EpisodeState.INTERRUPTED.value, end_reason=reason, ended_at=utcnow())
        )
    return ids
