"""One single-life episode: steps (`server.runner.step`) until it ends, under operator control.

The runner owns the episode's state (transitions checked against `server.state`) and decides
when it ends; each step observes, decides, executes and records itself before the next starts.

Stop wins: `stop()` tells the robot first (stop or e-stop), then cancels the step in flight —
also when it is waiting on a model — and the episode ends without waiting for the planner.
Whatever happens (a stop, a robot error, a bug), the `finally` leaves the robot still.

Failure rules: a decision without motion that carries an error (unparseable reply after the
planner's one re-ask, a model call that failed transiently) is recorded as a no-motion step;
`max_consecutive_failures` of them in a row end the episode as failed, with the last error as
the reason. Errors that will not go away (auth, unknown model, bad request) fail it at once.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Awaitable
from typing import Any, TypeVar

from planner.base import Planner
from planner.skills import SkillTable
from robot_driver.errors import RobotError
from robot_driver.robot import Robot
from server.db.repository import utcnow
from server.errors import ConflictError
from server.events import EpisodeStateEvent, ErrorEvent, EventBus
from server.logs import bind_episode, bind_step
from server.metrics import Metrics
from server.runner.caps import CapMeter
from server.runner.context import EpisodeConfig, StepParts
from server.runner.goal import GoalHook
from server.runner.listeners import CapsListener, MetricsListener, StepListener
from server.runner.live import FramePublisher, LiveFrames
from server.runner.operator import Operator, OperatorChoice
from server.runner.reasons import describe
from server.runner.recorder import Recorder
from server.runner.step import StepRun
from server.runner.totals import Ledger, Totals
from server.schemas import Proposal
from server.settings import RunnerSettings
from server.state import EpisodeState, check_transition

log = logging.getLogger(__name__)
T = TypeVar("T")

#: How long the final robot.stop() may take before we give up waiting on it.
FINAL_STOP_TIMEOUT_S = 2.0
BUDGET_EPSILON_S = 1e-6


class EpisodeRunner:
    def __init__(
        self,
        config: EpisodeConfig,
        robot: Robot,
        planner: Planner,
        skills: SkillTable,
        bus: EventBus,
        recorder: Recorder,
        settings: RunnerSettings,
        metrics: Metrics | None = None,
        live: LiveFrames | None = None,
        caps: CapMeter | None = None,
        goal: GoalHook | None = None,
    ) -> None:
        self.config = config
        self.id = config.id
        self.robot = robot
        self.planner = planner
        self.bus = bus
        self.recorder = recorder
        self.settings = settings
        self.metrics = metrics
        self.caps = caps
        #: who ends the episode as a success (server.runner.goal); None: the backend's check
        self.goal = goal
        self.state = EpisodeState.CREATED
        self.end_reason: str | None = None
        self.success = False
        self.pause_requested = False
        #: the step in flight (None between steps)
        self.current: StepRun | None = None
        self.live = live or LiveFrames(FramePublisher(bus, recorder, self.id), settings.live_fps)
        self.operator = Operator(bus, self.id, override=config.override)
        listeners: list[StepListener] = []
        if caps is not None:
            listeners.append(CapsListener(caps))
        if metrics is not None:
            listeners.append(MetricsListener(metrics, config.robot_name, config.method))
        self._parts = StepParts(
            config=config,
            settings=settings,
            robot=robot,
            planner=planner,
            skills=skills,
            bus=bus,
            recorder=recorder,
            live=self.live,
            operator=self.operator,
            ledger=Ledger(),
            listeners=listeners,
            goal=goal,
            control=self,
            end=self._request_end,
        )
        self._end: tuple[EpisodeState, str] | None = None
        self._end_event = asyncio.Event()
        self._resume_event = asyncio.Event()
        self._done = asyncio.Event()
        self._task: asyncio.Task[None] | None = None

    @property
    def totals(self) -> Totals:
        """What the episode has spent so far (skill, wall and model seconds, steps, tokens)."""
        return self._parts.ledger.totals

    @property
    def override(self) -> bool:
        return self.operator.override

    @property
    def pending(self) -> Proposal | None:
        """The proposal waiting for the operator in override mode."""
        return self.operator.pending

    # ----------------------------------------------------------------- operator control
    @property
    def done(self) -> bool:
        return self._done.is_set()

    async def wait_done(self, within: float | None = None) -> bool:
        """Wait up to `within` seconds for the end; True when it has ended."""
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(self._done.wait(), within)
        return self._done.is_set()

    async def stop(self, *, estop: bool = False, reason: str | None = None) -> None:
        """Robot first, then the step in flight; returns once the episode has ended."""
        self._request_end(EpisodeState.STOPPED, reason or ("e-stop" if estop else "operator stop"))
        await self._halt_robot(estop=estop)
        self._cancel_current()
        await self.wait_done(self.settings.stop_timeout_s * 20)

    async def halt_first(self, *, estop: bool = False) -> None:
        """A stop's first act, before its request has gone through the API (see
        `server.api.stopfirst`): the end is asked for and the robot told; `stop()` follows."""
        self._request_end(EpisodeState.STOPPED, "e-stop" if estop else "operator stop")
        await self._halt_robot(estop=estop)

    async def mark_success(self, reason: str = "operator marked success") -> None:
        """The operator saw the goal reached: the robot stops and the episode succeeds."""
        if self.state.terminal:
            raise ConflictError(f"episode is already {self.state.value}")
        self._request_end(EpisodeState.SUCCEEDED, reason)
        await self._halt_robot(estop=False)
        self._cancel_current()
        await self.wait_done(self.settings.stop_timeout_s * 20)

    def pause(self) -> None:
        if self.state not in (EpisodeState.CREATED, EpisodeState.RUNNING, EpisodeState.PAUSED):
            raise ConflictError(f"episode is {self.state.value}; cannot pause")
        self.pause_requested = True
        self._resume_event.clear()

    def resume(self) -> None:
        if not (self.pause_requested or self.state is EpisodeState.PAUSED):
            raise ConflictError(f"episode is {self.state.value}, not paused")
        self.pause_requested = False
        self._resume_event.set()

    def set_override(self, enabled: bool) -> None:
        if self.state.terminal:
            raise ConflictError(f"episode is already {self.state.value}")
        self.operator.set_override(enabled)

    def choose(self, choice: OperatorChoice) -> None:
        """Answer the pending proposal in override mode."""
        self.operator.choose(choice)

    # ----------------------------------------------------------------- for the goal hook
    @property
    def ending(self) -> bool:
        """An end has been asked for (or reached): nothing new should start."""
        return self._end is not None or self.state.terminal

    def request_success(self, reason: str) -> None:
        """End as a success after the current step (the first reason to end wins)."""
        self._request_end(EpisodeState.SUCCEEDED, reason)

    async def halt(self) -> None:
        """Leave the robot standing still (between steps; a stop failure is logged)."""
        await self._halt_robot(estop=False)

    async def until_end(self, waiting: asyncio.Future[T]) -> T | None:
        """`waiting`'s result, or None when the episode is asked to end first."""
        await self._first_of(asyncio.shield(waiting), self._end_event.wait())
        return waiting.result() if waiting.done() and self._end is None else None

    # ----------------------------------------------------------------- the loop
    async def run(self) -> None:
        """The whole episode; never raises (the outcome is in `state` and `end_reason`)."""
        bind_episode(self.id, self.config.robot_name)
        try:
            await self.robot.connect()
            self.robot.add_fault_listener(self._robot_fault)
            self._parts.ledger.start()
            await self._transition(EpisodeState.RUNNING, started_at=utcnow())
            while self._end is None:
                if self.pause_requested:
                    await self._pause_between_steps()
                elif (reason := self._limit_reached()) is not None:
                    self._request_end(*reason)
                else:
                    await self._run_step(StepRun(self.totals.step_count, self._parts))
        except Exception as exc:
            log.exception("episode %s failed", self.id)
            self._request_end(EpisodeState.FAILED, describe(exc))
            self.bus.publish(ErrorEvent(episode_id=self.id, message=describe(exc), fatal=True))
        finally:
            await self._finish()

    def _limit_reached(self) -> tuple[EpisodeState, str] | None:
        """The budget, the step cap or a model cap, checked before each step."""
        if self.totals.skill_seconds >= self.config.budget_s - BUDGET_EPSILON_S:
            return EpisodeState.TIMED_OUT, "skill-time budget used up"
        if self.totals.step_count >= self.settings.max_steps:
            return EpisodeState.FAILED, "step cap reached"
        if self.caps is not None and (capped := self.caps.exceeded()) is not None:
            return EpisodeState.FAILED, capped
        return None

    async def _run_step(self, step: StepRun) -> None:
        task = asyncio.create_task(self._step(step), name=f"episode-{self.id}-step-{step.index}")
        self.current, self._task = step, task
        try:
            await asyncio.wait({task})
        finally:
            self.current, self._task = None, None
            self.live.stop()
        if task.cancelled():
            await step.cut_short()
            return
        exc = task.exception()
        if exc is not None:
            await step.salvage(describe(exc))
            raise exc

    async def _step(self, step: StepRun) -> None:
        bind_step(step.index)
        await step.run()
        if not step.recorded:
            return
        draft, failures = step.draft, self._parts.ledger.failures
        trusted = self.goal is None or self.goal.trusts_backend_goal
        if draft.result is not None and draft.result.goal_reached and trusted:
            self._request_end(EpisodeState.SUCCEEDED, "goal reached")
        elif failures >= self.settings.max_consecutive_failures:
            self._request_end(
                EpisodeState.FAILED, f"{failures} failed decisions in a row; last: {draft.error}"
            )
        elif draft.result is not None and self.config.physical:
            await self._interruptible_wait(self.settings.min_query_interval_s)

    async def _pause_between_steps(self) -> None:
        await self._transition(EpisodeState.PAUSED)
        while self.pause_requested and self._end is None:
            await self._first_of(self._resume_event.wait(), self._end_event.wait())
        if self._end is None:
            await self._transition(EpisodeState.RUNNING)

    async def _interruptible_wait(self, seconds: float) -> None:
        if seconds > 0:
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._end_event.wait(), seconds)

    @staticmethod
    async def _first_of(*waits: Awaitable[Any]) -> None:
        tasks = [asyncio.ensure_future(w) for w in waits]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for task in tasks:
                task.cancel()

    # ----------------------------------------------------------------- ending
    def _robot_fault(self, error: RobotError) -> None:
        """The robot noticed a fault on its own (its link process died): end the episode now."""
        if self.state.terminal:
            return
        self._request_end(EpisodeState.FAILED, describe(error))
        self.bus.publish(ErrorEvent(episode_id=self.id, message=describe(error), fatal=True))
        self._cancel_current()

    def _request_end(self, state: EpisodeState, reason: str) -> None:
        """The first reason to end wins; later ones (a stop after success) are ignored."""
        if self._end is None and not self.state.terminal:
            self._end = (state, reason)
            self._end_event.set()

    def _cancel_current(self) -> None:
        if self._task is not None and not self._task.done():
            self._task.cancel()

    async def _halt_robot(self, *, estop: bool) -> None:
        # In this task, not one of its own: `wait_for` (Python 3.11) would start the robot's
        # stop as a new task, queued behind everything the loop has ready (frame sends, the
        # runner woken by the end event): measured 5 ms p50, 40 ms p99 under bench/stop_e2e.
        try:
            async with asyncio.timeout(FINAL_STOP_TIMEOUT_S):
                await (self.robot.estop() if estop else self.robot.stop())
        except (RobotError, TimeoutError) as exc:
            log.error("episode %s: robot %s failed: %s", self.id, "estop" if estop else "stop", exc)

    async def _finish(self) -> None:
        self.live.stop()
        self._cancel_current()
        if self.goal is not None:
            await self.goal.close()
        await self._halt_robot(estop=False)
        with contextlib.suppress(Exception):
            await asyncio.wait_for(self.robot.close(), FINAL_STOP_TIMEOUT_S)
        state, reason = self._end or (EpisodeState.FAILED, "ended without a reason")
        self.success = state is EpisodeState.SUCCEEDED
        self.end_reason = reason
        self._parts.ledger.clock()
        end = {"ended_at": utcnow(), "end_reason": reason, "success": self.success}
        recorded = True
        try:
            await self._transition(state, **end)
        except Exception:
            log.exception("episode %s: could not record its end; retrying", self.id)
            recorded = False
            self.state = state
            self.bus.publish(
                EpisodeStateEvent(
                    episode_id=self.id, state=state.value, reason=reason, success=self.success
                )
            )
        if self.metrics is not None:
            self.metrics.episodes.labels(self.config.robot_name, state.value).inc()
        self._done.set()
        if not recorded:
            await self.recorder.record_end_when_back(
                self.id, state=state.value, **self.totals.columns(), **end
            )

    async def _transition(self, target: EpisodeState, **values: Any) -> None:
        check_transition(self.state, target)
        await asyncio.shield(
            self.recorder.update_episode(
                self.id, state=target.value, **self.totals.columns(), **values
            )
        )
        self.state = target
        self.bus.publish(
            EpisodeStateEvent(
                episode_id=self.id,
                state=target.value,
                reason=values.get("end_reason"),
                success=self.success,
            )
        )
