"""One step of an episode: observe -> decide -> choose -> execute -> record.

A `StepRun` owns its draft and publishes its events as it goes; it keeps the `model_reply`
and `decision` events it published, so a watcher who joins mid-step gets them as they were
(`server.runner.inflight`). The listeners hear when the planner has decided and when the
step is recorded. A stop cancels the step; `cut_short` / `salvage` then record what it did.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from dataclasses import asdict

from planner.base import Decision
from planner.errors import PlannerError
from planner.goal_detector import GoalVerdict
from robot_driver.robot import Robot
from server.db.models import Step
from server.db.repository import utcnow
from server.events import (
    BudgetEvent,
    DecisionEvent,
    ErrorEvent,
    Event,
    ModelReplyEvent,
    ModelRequestEvent,
    SkillFinishedEvent,
    SkillStartedEvent,
    StepRecordedEvent,
)
from server.runner.context import StepParts
from server.runner.draft import StepDraft
from server.runner.goal import GoalHook
from server.runner.reasons import FATAL_PLANNER_ERRORS, describe
from server.runner.totals import DecisionCost
from server.schemas import StepOut
from server.state import EpisodeState
from vlmpc_types import ExecutionResult, Magnitude, Observation, Skill, SkillCommand

log = logging.getLogger(__name__)


async def race_goal(robot: Robot, command: SkillCommand, goal: GoalHook) -> ExecutionResult:
    """Run the skill while the detector watches the camera; cancelling the skill stops the
    robot (the `Robot` contract), so a "reached" leaves it standing where it saw the toy."""
    skill = asyncio.create_task(robot.execute(command), name="skill")
    watch = asyncio.create_task(goal.watch_polling(robot.observe), name="goal-watch")
    t0 = time.monotonic()
    try:
        done, _ = await asyncio.wait({skill, watch}, return_when=asyncio.FIRST_COMPLETED)
        if skill in done:
            return skill.result()
        if watch.exception() is not None:
            log.warning("goal watch failed, the skill runs on: %s", watch.exception())
            return await skill
        skill.cancel()
        await asyncio.gather(skill, return_exceptions=True)
        return ExecutionResult(
            applied=command,
            seconds=round(time.monotonic() - t0, 6),
            stopped=True,
            info={"goal_seen": True},
        )
    finally:
        for task in (skill, watch):
            task.cancel()
        await asyncio.gather(skill, watch, return_exceptions=True)


class StepRun:
    def __init__(self, index: int, parts: StepParts) -> None:
        self.parts = parts
        self.id = parts.config.id
        self.draft = StepDraft(index=index, started_at=utcnow(), t0=time.monotonic())
        self.reply: ModelReplyEvent | None = None
        self.decision: DecisionEvent | None = None
        self.recorded = False

    @property
    def index(self) -> int:
        return self.draft.index

    async def run(self) -> None:
        """The whole step; it ends early (unrecorded) when the episode is ending."""
        parts = self.parts
        observation, judging = await self._observe()
        goal = parts.goal
        if goal is not None and await goal.after_observe(
            parts.control, observation, self.index, judging
        ):
            return
        decision = await self._decide(observation)
        if decision is None:
            return
        await self._choose(decision)
        if (chosen := self.draft.chosen) is not None:
            await self._execute(*chosen)
        await self.record()

    def publish(self, event: Event) -> None:
        self.parts.bus.publish(event)

    # ----------------------------------------------------------------- the phases
    async def _observe(self) -> tuple[Observation, asyncio.Future[GoalVerdict] | None]:
        """The observation, stored and published, and the goal detector's verdict on it in
        the making: the detector's thread and the frame's run side by side (the verdict is
        still published after the frame)."""
        parts, draft = self.parts, self.draft
        observation = await parts.robot.observe()
        draft.pose_before = observation.pose
        judging = parts.goal.judge(observation) if parts.goal is not None else None
        try:
            draft.frame = await parts.live.frames.publish(
                observation, step=self.index, live=False, store=True
            )
            if parts.settings.keeps_depth(parts.config.backend):
                draft.depth, draft.intrinsics = await parts.recorder.store_depth(observation)
        except BaseException:
            if judging is not None:
                judging.cancel()
                await asyncio.gather(judging, return_exceptions=True)
            raise
        return observation, judging

    async def _decide(self, observation: Observation) -> Decision | None:
        parts, config = self.parts, self.parts.config
        if parts.planner.uses_model:
            self.publish(
                ModelRequestEvent(
                    episode_id=self.id, step=self.index, method=config.method, model=config.model
                )
            )
        t0 = time.monotonic()
        try:
            decision = await parts.planner.decide(observation)
        except FATAL_PLANNER_ERRORS as exc:
            parts.end(EpisodeState.FAILED, describe(exc))
            self.publish(ErrorEvent(episode_id=self.id, message=describe(exc), step=self.index))
            return None
        except PlannerError as exc:
            decision = Decision(skill=None, magnitude=None, error=describe(exc))
        if parts.goal is not None:
            decision = parts.goal.annotate(observation, decision)
        cost = DecisionCost.of(decision, time.monotonic() - t0)
        failed = decision.error is not None and not decision.is_motion
        if failed:
            self.draft.error = decision.error
        self.draft.decision, self.draft.cost = decision, cost
        parts.ledger.decided(cost, failed=failed)
        for listener in parts.listeners:
            listener.decided(self.draft)
        self.reply = ModelReplyEvent(
            episode_id=self.id,
            step=self.index,
            reasoning=decision.reasoning,
            plan=[[s.value, m.value] for s, m in decision.plan],
            raw=list(decision.raw),
            latency_s=cost.seconds,
            usage=asdict(cost.usage),
            error=decision.error,
        )
        self.publish(self.reply)
        return decision

    async def _choose(self, decision: Decision) -> None:
        """The planner's skill, or in override mode the operator's answer to it."""
        draft = self.draft
        if self.parts.operator.override:
            chosen = await self.parts.operator.ask(decision, self.index)
            draft.source, draft.skill, draft.magnitude = chosen
        elif decision.is_motion:
            draft.skill, draft.magnitude = decision.skill, decision.magnitude
        self.decision = DecisionEvent(
            episode_id=self.id,
            step=self.index,
            skill=draft.skill.value if draft.skill else None,
            magnitude=draft.magnitude.value if draft.magnitude else None,
            progress=decision.progress,
            source=draft.source,
            error=draft.error,
        )
        self.publish(self.decision)

    async def _execute(self, skill: Skill, magnitude: Magnitude) -> None:
        parts, draft = self.parts, self.draft
        command = parts.skills.command(skill, magnitude)
        remaining = parts.config.budget_s - parts.ledger.totals.skill_seconds
        if command.duration > remaining:
            command = command.with_changes(duration=remaining)
        draft.command = command
        self.publish(
            SkillStartedEvent(
                episode_id=self.id,
                step=self.index,
                skill=command.skill.value,
                magnitude=command.magnitude.value,
                duration=command.duration,
            )
        )
        draft.skill_t0 = time.monotonic()
        parts.live.start(self.index, parts.robot.observe)
        try:
            result = await self._run_skill(command)
        finally:
            parts.live.stop()
        draft.result = result
        parts.planner.observe_result(result)
        self.publish(
            SkillFinishedEvent(
                episode_id=self.id,
                step=self.index,
                skill=command.skill.value,
                magnitude=command.magnitude.value,
                seconds=result.seconds,
                stopped=result.stopped,
                moved=result.moved,
                goal_reached=result.goal_reached,
                goal_seen=bool(result.info.get("goal_seen")),
            )
        )
        if result.pose_after is not None:
            parts.live.frames.publish_pose(result.pose_after, live=False)
        if parts.goal is not None:
            parts.goal.after_skill(parts.control, self.index, f"{skill.value} {magnitude.value}")

    async def _run_skill(self, command: SkillCommand) -> ExecutionResult:
        """The skill; when the goal hook watches skills, the detector judges its frames and a
        "reached" cuts it short where the robot is (the backend's own frames if it judges
        them, else the camera polled beside the skill)."""
        robot, goal = self.parts.robot, self.parts.goal
        if goal is None or not goal.watches_skills:
            return await robot.execute(command)
        if robot.judge_goal_during_skills(goal.judge_live):
            try:
                return await robot.execute(command)
            finally:
                robot.judge_goal_during_skills(None)
        return await race_goal(robot, command, goal)

    # ----------------------------------------------------------------- recording
    async def record(self) -> Step:
        """Count the step, write its row (shielded: a stop does not lose it) and announce it."""
        parts, draft = self.parts, self.draft
        if draft.result is None and draft.command is not None:
            draft.error = draft.error or "stopped during the skill"
        totals = parts.ledger.stepped(draft.result.seconds if draft.result is not None else 0.0)
        draft.recording = asyncio.ensure_future(
            parts.recorder.record_step(
                self.id,
                draft,
                ended_at=utcnow(),
                wall_seconds=time.monotonic() - draft.t0,
                model=parts.config.model,
                totals=totals,
            )
        )
        row = await asyncio.shield(draft.recording)
        self.recorded = True
        for listener in parts.listeners:
            listener.recorded(draft)
        self.publish(
            StepRecordedEvent(
                episode_id=self.id, step=self.index, data=StepOut.of(row).model_dump(mode="json")
            )
        )
        self.publish(
            BudgetEvent(
                episode_id=self.id,
                skill_seconds=totals.skill_seconds,
                budget_s=parts.config.budget_s,
                wall_seconds=totals.wall_seconds,
                model_seconds=totals.model_seconds,
                steps=totals.step_count,
            )
        )
        return row

    async def cut_short(self) -> None:
        """Cancelled (a stop): let a recording in flight finish, or record a started skill."""
        draft = self.draft
        if draft.recording is not None:
            with contextlib.suppress(Exception):
                await draft.recording
        elif draft.command is not None:
            await self.record()

    async def salvage(self, reason: str) -> None:
        """Failed (a skill cut short by a robot fault): still a step, recorded with the reason,
        unless recording is what failed."""
        draft = self.draft
        if draft.decision is not None and draft.recording is None:
            draft.error = draft.error or reason
            with contextlib.suppress(Exception):
                await self.record()
