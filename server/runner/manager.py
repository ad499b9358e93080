"""The episodes this process runs: creation (defaults, validation, single-life rule), control,
crash recovery at start and a clean stop of everything at shutdown.

One active episode per physical robot backend; simulated episodes up to `max_sim_episodes`.
A request beyond either limit is a ConflictError (HTTP 409). A physical robot first passes
its pre-flight (`server.health`: a red check is a 409 naming it), and a guard watches each of
its trials for a low battery or a fall.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import secrets
import uuid
from dataclasses import dataclass

from sqlalchemy.ext.asyncio import AsyncSession, async_sessionmaker

from planner.pricing import PriceTableError, load_price_table
from robot_driver.link.robot import LinkedRobot
from robot_driver.robot import Robot
from server.backends import BackendRegistry, BackendSpec
from server.db import repository as repo
from server.db.frames import FrameStore
from server.db.models import Episode
from server.errors import BadRequestError, ConflictError, NotFoundError
from server.events import EventBus
from server.health.guard import TrialGuard
from server.health.monitor import HealthMonitor
from server.health.reading import PreflightError, preflight
from server.metrics import Metrics
from server.planners import BuiltPlanner, PlannerRegistry, PlannerSpec
from server.runner.caps import CapMeter, Caps
from server.runner.context import EpisodeConfig
from server.runner.episode import EpisodeRunner
from server.runner.goal import effective_mode, goal_hook_for
from server.runner.live import FramePublisher, LiveFrames
from server.runner.operator import OperatorChoice
from server.runner.recorder import Recorder
from server.runner.tables import skill_table_for
from server.schemas import EpisodeCreate
from server.settings import Settings
from server.state import EpisodeState

log = logging.getLogger(__name__)

SHUTDOWN_REASON = "service shut down"
RECOVERY_REASON = "interrupted: the service stopped while the episode ran"


@dataclass(slots=True)
class Active:
    runner: EpisodeRunner
    task: asyncio.Task[None]
    built: BuiltPlanner
    physical: bool
    guard: asyncio.Task[None] | None = None


class EpisodeManager:
    def __init__(
        self,
        settings: Settings,
        sessions: async_sessionmaker[AsyncSession],
        bus: EventBus,
        frames: FrameStore,
        backends: BackendRegistry,
        planners: PlannerRegistry,
        metrics: Metrics | None = None,
    ) -> None:
        self.settings = settings
        self.sessions = sessions
        self.bus = bus
        self.frames = frames
        self.backends = backends
        self.planners = planners
        self.metrics = metrics
        self.recorder = Recorder(sessions, frames)
        self._active: dict[str, Active] = {}
        self._lock = asyncio.Lock()
        self.health = HealthMonitor(
            settings,
            backends,
            (metrics or Metrics()).registry,
            self._robot_in_use,
            lambda: self.planners.default_method(self.settings),
            lambda: sum(1 for a in self._active.values() if not a.physical),
        )

    # ----------------------------------------------------------------- lifecycle
    async def recover(self) -> list[str]:
        """Mark episodes a crash left open as interrupted; their steps stay readable."""
        async with self.sessions() as session:
            ids = await repo.mark_interrupted(session, RECOVERY_REASON)
            await session.commit()
        if ids:
            log.warning("marked %d episode(s) interrupted: %s", len(ids), ", ".join(ids))
        return ids

    async def shutdown(self) -> None:
        """Stop every running episode (robots still, ends recorded) before the engine goes."""
        active = list(self._active.values())
        await asyncio.gather(
            *(a.runner.stop(reason=SHUTDOWN_REASON) for a in active), return_exceptions=True
        )
        for a in active:
            with contextlib.suppress(BaseException):
                await asyncio.wait_for(a.task, 5)
        await self.health.close()

    # ----------------------------------------------------------------- creation
    async def create(self, request: EpisodeCreate) -> Episode:
        d = self.settings.defaults
        robot_name = request.robot_name() or d.backend
        entry = self.backends.get(robot_name)
        backend_name = entry.kind
        course: str | None = request.course
        if entry.needs_course and course is None:
            course = d.course
        self.backends.validate_course(entry, course)
        method = request.method or self.planners.default_method(self.settings)
        method_entry = self.planners.get(method)
        model = request.model or (d.model if method_entry.uses_model else None)
        skills = skill_table_for(request.skill_table, entry, d.skill_table, method_entry)
        caps = self._caps(request, model if method_entry.uses_model else None)
        task_text = request.task or d.task
        budget = request.budget_s or self.settings.runner.budget_s
        episode_id = uuid.uuid4().hex
        seed = request.seed if request.seed is not None else secrets.randbelow(2**31)
        live = LiveFrames(
            FramePublisher(self.bus, self.recorder, episode_id), self.settings.runner.live_fps
        )
        success = effective_mode(request.success or self.settings.runner.success, backend_name)

        async with self._lock, self._held(robot_name, entry.physical):
            self._check_capacity(robot_name, entry.physical)
            built = self.planners.build(
                PlannerSpec(
                    method=method,
                    model=model,
                    history=request.history or d.history,
                    seed=seed if request.planner_seed is None else request.planner_seed,
                    task=task_text,
                    skill_table=skills,
                    settings=self.settings,
                    max_images=caps.caps.max_images_per_request,
                )
            )
            robot: Robot | None = None
            try:
                spec = BackendSpec(
                    course=course,
                    location=request.location,
                    seed=seed,
                    realtime=request.realtime,
                    settings=self.settings,  # the entry's factory applies the robot's own
                    on_frame=live.offer,
                    success=success,
                )
                live.pushed = entry.pushes_frames(spec)
                robot = entry.factory(spec)
                await self._preflight(robot, robot_name, entry.physical, method)
                episode = Episode(
                    id=episode_id,
                    created_at=repo.utcnow(),
                    state=EpisodeState.CREATED.value,
                    backend=backend_name,
                    robot=robot_name,
                    course=course,
                    location=request.location,
                    method=method,
                    model=model,
                    history=request.history or d.history if method_entry.uses_model else None,
                    skill_table=skills.name,
                    task=task_text,
                    budget_s=budget,
                    seed=seed,
                    realtime=request.realtime,
                    override=request.override,
                    success=False,
                    skill_seconds=0.0,
                    wall_seconds=0.0,
                    model_seconds=0.0,
                    step_count=0,
                    prompt_tokens=0,
                    completion_tokens=0,
                )
                async with self.sessions() as session:
                    await repo.add_episode(session, episode)
                    await session.commit()
            except BaseException:
                if built.aclose is not None:
                    await built.aclose()
                if robot is not None:
                    with contextlib.suppress(Exception):
                        await robot.close()
                raise
            assert robot is not None
            runner = EpisodeRunner(
                EpisodeConfig(
                    id=episode_id,
                    backend=backend_name,
                    method=method,
                    model=model,
                    budget_s=budget,
                    override=request.override,
                    physical=entry.physical,
                    robot=robot_name,
                ),
                robot,
                built.planner,
                skills,
                self.bus,
                self.recorder,
                self.settings.runner,
                self.metrics,
                live,
                caps,
                goal_hook_for(success, backend_name, entry.settings_for(self.settings)),
            )
            task = asyncio.create_task(self._drive(runner, built), name=f"episode-{episode_id}")
            self._active[episode_id] = Active(runner, task, built, entry.physical)
            self._active[episode_id].guard = self._guard(runner, robot)
            if self.metrics is not None:
                self.metrics.active.set(len(self._active))
        return episode

    def _held(self, backend: str, physical: bool) -> contextlib.AbstractAsyncContextManager[None]:
        """A physical robot's link is the new episode's: the health probe lets go of it."""
        return self.health.hold(backend) if physical else contextlib.nullcontext()

    async def _preflight(self, robot: Robot, backend: str, physical: bool, method: str) -> None:
        if not physical:
            return
        try:
            await preflight(robot, backend, self.settings.health, method)
        except PreflightError as exc:
            self.health.refused(backend, exc.failed)
            raise

    def _guard(self, runner: EpisodeRunner, robot: Robot) -> asyncio.Task[None] | None:
        if not (runner.config.physical and isinstance(robot, LinkedRobot)):
            return None
        guard = TrialGuard(runner, robot, self.settings.health, self.bus, self.health.alert)
        self.health.ensure_running()
        return asyncio.create_task(guard.run(), name=f"episode-{runner.id}-guard")

    def _robot_in_use(self, robot: str) -> tuple[str, Robot] | None:
        for episode_id, active in self._active.items():
            if active.physical and active.runner.config.robot_name == robot:
                return episode_id, active.runner.robot
        return None

    def _caps(self, request: EpisodeCreate, model: str | None) -> CapMeter:
        """The episode's caps (the request's, else the settings'), priced for its model."""
        r = self.settings.runner
        caps = Caps(
            max_tokens=request.max_tokens or r.max_tokens,
            max_cost_usd=request.max_cost_usd or r.max_cost_usd,
            max_images_per_request=request.max_images_per_request or r.max_images_per_request,
        )
        price = None
        if model is not None and caps.max_cost_usd is not None:
            try:
                price = load_price_table(self.settings.models.price_table).lookup(model)
            except PriceTableError as exc:
                raise BadRequestError(str(exc), field="max_cost_usd") from exc
            if price is None:
                raise BadRequestError(
                    f"max_cost_usd needs the price of {model!r}: it is not in the price table "
                    "(add it to the file VLMPC_MODELS__PRICE_TABLE names)",
                    field="max_cost_usd",
                )
        return CapMeter(caps, price)

    def _check_capacity(self, robot: str, physical: bool) -> None:
        if physical:
            if (in_use := self._robot_in_use(robot)) is not None:
                raise ConflictError(
                    f"the {robot} robot is busy with episode {in_use[0]} (single life)"
                )
            return
        simulated = sum(1 for a in self._active.values() if not a.physical)
        if simulated >= self.settings.runner.max_sim_episodes:
            raise ConflictError(
                f"{simulated} simulated episodes are running; the cap is "
                f"{self.settings.runner.max_sim_episodes}"
            )

    async def _drive(self, runner: EpisodeRunner, built: BuiltPlanner) -> None:
        try:
            await runner.run()
        finally:
            if built.aclose is not None:
                with contextlib.suppress(Exception):
                    await built.aclose()
            active = self._active.pop(runner.id, None)
            if active is not None and active.guard is not None:
                active.guard.cancel()
            if self.metrics is not None:
                self.metrics.active.set(len(self._active))

    # ----------------------------------------------------------------- control
    def runner(self, episode_id: str) -> EpisodeRunner | None:
        active = self._active.get(episode_id)
        return active.runner if active else None

    def active_count(self) -> int:
        return len(self._active)

    def active_ids(self) -> list[str]:
        """Ids of the episodes running here, oldest first."""
        return list(self._active)

    async def stop_all(self) -> list[str]:
        """Stop every running episode at once; the ids that were stopped."""
        ids = self.active_ids()
        outcomes = await asyncio.gather(*(self.stop(i) for i in ids), return_exceptions=True)
        for episode_id, outcome in zip(ids, outcomes, strict=True):
            if isinstance(outcome, BaseException):
                log.error("stop-all: episode %s did not stop cleanly: %s", episode_id, outcome)
        return ids

    async def _live_runner(self, episode_id: str) -> EpisodeRunner:
        runner = self.runner(episode_id)
        if runner is not None:
            return runner
        async with self.sessions() as session:
            episode = await repo.get_episode(session, episode_id)
        if episode is None:
            raise NotFoundError(f"no episode {episode_id!r}")
        raise ConflictError(f"episode {episode_id} is {episode.state}; it is not running")

    async def halt_first(self, episode_id: str | None, *, estop: bool = False) -> list[str]:
        """Tell the robot of `episode_id` (None: of every running episode) at once, before the
        stop request goes on to `stop()` / `stop_all()`, which record the end; the ids told."""
        ids = self.active_ids() if episode_id is None else [episode_id]
        for runner in filter(None, map(self.runner, ids)):
            await runner.halt_first(estop=estop)
        return ids

    async def stop(self, episode_id: str, *, estop: bool = False) -> None:
        runner = self.runner(episode_id)
        if runner is None:
            await self._require(episode_id)
            return
        if estop and runner.config.physical:
            self.health.note_estop(runner.config.robot_name)
        await runner.stop(estop=estop)

    async def mark_success(self, episode_id: str) -> None:
        await (await self._live_runner(episode_id)).mark_success()

    async def pause(self, episode_id: str) -> None:
        (await self._live_runner(episode_id)).pause()

    async def resume(self, episode_id: str) -> None:
        (await self._live_runner(episode_id)).resume()

    async def set_override(self, episode_id: str, enabled: bool) -> None:
        (await self._live_runner(episode_id)).set_override(enabled)
        async with self.sessions() as session:
            await repo.update_episode(session, episode_id, override=enabled)
            await session.commit()

    async def choose(self, episode_id: str, choice: OperatorChoice) -> None:
        (await self._live_runner(episode_id)).choose(choice)

    async def answer_goal(self, episode_id: str, reached: bool) -> None:
        """The operator's answer to a goal proposal (ConflictError when none waits)."""
        runner = await self._live_runner(episode_id)
        if runner.goal is None:
            raise ConflictError("this episode has no goal detector")
        runner.goal.answer(reached)

    async def _require(self, episode_id: str) -> Episode:
        async with self.sessions() as session:
            episode = await repo.get_episode(session, episode_id)
        if episode is None:
            raise NotFoundError(f"no episode {episode_id!r}")
        return episode

    async def wait(self, episode_id: str) -> None:
        """Wait until a running episode has ended (returns at once if it is not running)."""
        active = self._active.get(episode_id)
        if active is not None:
            await asyncio.shield(active.task)
