"""Writes what the runner does to the database: one unit of work per step, committed at once.

The runner awaits `record_step()` before the next skill starts, so a crash loses at most the
step in flight. A step's frames are files written as they are seen; their rows, content-
addressed (two episodes that see the same picture share one), are written in the step's own
transaction, so a step costs one commit. A frame file without a row is harmless. An episode's
end that finds the database down is written once it answers again (`record_end_when_back`).
"""

from __future__ import annotations

import asyncio
import logging
from dataclasses import asdict
from datetime import datetime
from typing import Any

from sqlalchemy import select
from sqlalchemy.ext.asyncio import AsyncSession, async_sessionmaker
from sqlalchemy.orm import selectinload

from server.db import repository as repo
from server.db.frames import FrameStore, StoredFrame, encode_depth_png
from server.db.models import ModelCall, Step
from server.runner.draft import StepDraft
from server.runner.totals import Totals
from vlmpc_types import Observation, Pose, SkillCommand

log = logging.getLogger(__name__)
#: Backoff while the database is down at the end of an episode.
END_RETRY_FIRST_S = 0.1
END_RETRY_MAX_S = 2.0


def pose_dict(pose: Pose | None) -> dict[str, float] | None:
    return None if pose is None else {"x": pose.x, "y": pose.y, "yaw": pose.yaw, "z": pose.z}


def command_dict(command: SkillCommand) -> dict[str, Any]:
    return {
        "skill": command.skill.value,
        "magnitude": command.magnitude.value,
        "vx": command.vx,
        "vy": command.vy,
        "yaw_speed": command.yaw_speed,
        "gait": int(command.gait),
        "body_height": command.body_height,
        "duration": command.duration,
    }


class Recorder:
    def __init__(self, sessions: async_sessionmaker[AsyncSession], frames: FrameStore) -> None:
        self.sessions = sessions
        self.frames = frames

    async def store_depth(
        self, observation: Observation
    ) -> tuple[StoredFrame | None, dict[str, Any] | None]:
        """Keep the observation's depth (PNG file, encoded in a thread) and its intrinsics."""
        intrinsics = asdict(observation.intrinsics) if observation.intrinsics else None
        if observation.depth is None:
            return None, intrinsics
        png = await asyncio.to_thread(encode_depth_png, observation.depth)
        height, width = observation.depth.shape[:2]
        return await self.frames.save(png, int(width), int(height), ".png"), intrinsics

    async def update_episode(self, episode_id: str, **values: Any) -> None:
        async with self.sessions() as session:
            await repo.update_episode(session, episode_id, **values)
            await session.commit()

    async def record_end_when_back(self, episode_id: str, **values: Any) -> None:
        """The database was down when the episode ended: write its end once it answers again
        (until then the API shows the live runner's state; a restart marks it interrupted)."""
        delay = END_RETRY_FIRST_S
        while True:
            # Backoff between attempts at an unreachable database, not synchronisation.
            await asyncio.sleep(delay)
            try:
                await self.update_episode(episode_id, **values)
            except Exception as exc:
                delay = min(delay * 2, END_RETRY_MAX_S)
                log.debug("episode %s: end still not recorded: %s", episode_id, exc)
                continue
            log.info("episode %s: end recorded after the database came back", episode_id)
            return

    async def record_step(
        self,
        episode_id: str,
        draft: StepDraft,
        *,
        ended_at: datetime,
        wall_seconds: float,
        model: str | None,
        totals: Totals,
    ) -> Step:
        decision, result = draft.decision, draft.result
        step = Step(
            episode_id=episode_id,
            index=draft.index,
            started_at=draft.started_at,
            ended_at=ended_at,
            source=draft.source,
            proposed_skill=decision.skill.value if decision and decision.skill else None,
            proposed_magnitude=(
                decision.magnitude.value if decision and decision.magnitude else None
            ),
            skill=draft.skill.value if draft.skill else None,
            magnitude=draft.magnitude.value if draft.magnitude else None,
            progress=decision.progress if decision else None,
            reasoning=decision.reasoning if decision else "",
            plan=[[s.value, m.value] for s, m in decision.plan] if decision else [],
            raw_reply=list(decision.raw) if decision else [],
            usage=asdict(decision.usage) if decision else {},
            error=draft.error,
            decide_seconds=draft.decide_seconds,
            skill_seconds=result.seconds if result else 0.0,
            wall_seconds=wall_seconds,
            applied=(
                command_dict(result.applied)
                if result
                else command_dict(draft.command)
                if draft.command
                else None
            ),
            pose_before=pose_dict(result.pose_before if result else draft.pose_before),
            pose_after=pose_dict(result.pose_after) if result else None,
            stopped=result.stopped if result else draft.command is not None,
            moved=result.moved if result else None,
            goal_reached=result.goal_reached if result else False,
            goal_seen=bool(result.info.get("goal_seen")) if result else False,
            intrinsics=draft.intrinsics,
        )
        calls = [
            ModelCall(
                episode_id=episode_id,
                attempt=attempt,
                model=model,
                reply=call.reply,
                latency_s=call.latency_s,
                usage=call.usage,
                error=call.error,
            )
            for attempt, call in enumerate(draft.cost.calls if draft.cost else ())
        ]
        async with self.sessions() as session:
            if draft.frame is not None:
                step.frame_id = await repo.frame_id(session, draft.frame)
            if draft.depth is not None:
                step.depth_frame_id = await repo.frame_id(session, draft.depth)
            await repo.add_step(session, step, calls)
            await repo.update_episode(session, episode_id, **totals.columns())
            await session.commit()
            loaded = (
                await session.execute(
                    select(Step).where(Step.id == step.id).options(selectinload(Step.frame))
                )
            ).scalar_one()
        return loaded
