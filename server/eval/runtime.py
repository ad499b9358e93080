"""One process's share of a sweep: the service's episode manager without the HTTP part.

A worker (a local process or a Ray task's process) opens one `TrialRuntime` and runs trials
through `EpisodeManager.create` as `vlmpc run` does — same runner, same recorder, same database
— headless (`realtime=False`). Unlike the service's start-up it does not mark open episodes
interrupted: other workers' episodes are open in the same database at the same time.

A runtime given a named robot (`vlmpc eval --robots`) runs every trial on that robot: it
serves the trial's course emulator where the robots file says the robot is (its UDP and camera
ports, or its DDS domain and referee port) and starts the episode with `robot` = its name, so
the trial takes the service's path for that robot (its link, health, pre-flight and lock).

Cancelling `run()` (the sweep was interrupted) stops the robot and ends the episode as stopped,
so a resumed sweep runs that trial again.
"""

from __future__ import annotations

import asyncio
import os
import socket
import threading
from collections.abc import Callable, Coroutine
from types import TracebackType
from typing import Any, Self, TypeVar
from urllib.parse import urlsplit

from planner.clients.cache import MISS_PREFIX
from server.backends import default_backends
from server.db.engine import make_engine, make_sessionmaker
from server.db.frames import FrameStore
from server.errors import ServiceError
from server.eval.emulated import EmulatorSlot
from server.eval.emulated_go2 import Go2EmulatorSlot
from server.eval.plan import Trial, TrialOutcome
from server.events import EventBus
from server.planners import default_planners
from server.runner.manager import EpisodeManager
from server.schemas import EpisodeCreate
from server.settings import Settings

INTERRUPTED_REASON = "sweep interrupted"
T = TypeVar("T")


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


class TrialRuntime:
    """Engine, bus and manager for running sweep trials in this process (`async with`);
    with `robot`, every trial runs on that named robot."""

    def __init__(self, settings: Settings, robot: str | None = None) -> None:
        self.settings = settings
        self.robot = robot
        self._engine = make_engine(settings.resolved_database_url)
        sessions = make_sessionmaker(self._engine)
        self.bus = EventBus(settings.runner.subscriber_queue)
        self.manager = EpisodeManager(
            settings,
            sessions,
            self.bus,
            FrameStore(settings.data_dir),
            default_backends(settings),
            default_planners(),
        )
        self._slot: EmulatorSlot | None = None
        self._go2_slot: Go2EmulatorSlot | None = None
        #: the named robot's settings (its ports, domain, referee), read from the robots file
        self._robot_settings = (
            self.manager.backends.get(robot).settings_for(settings) if robot else None
        )

    async def __aenter__(self) -> Self:
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        await self.manager.shutdown()
        if self._go2_slot is not None:
            self._go2_slot.close()
        self.bus.close()
        await self._engine.dispose()

    async def run(
        self, trial: Trial, on_started: Callable[[str], None] | None = None
    ) -> TrialOutcome:
        """Run one trial to its end; a request the service refuses becomes an error outcome."""
        if trial.backend == "emulator":
            async with self._emulators().running(trial) as settings:
                self.manager.settings = settings
                return await self._run(trial, on_started)
        if trial.backend == "go2-emulator":
            async with self._go2_emulators().running(trial) as settings:
                self.manager.settings = settings
                return await self._run(trial, on_started)
        return await self._run(trial, on_started)

    def _emulators(self) -> EmulatorSlot:
        if self._slot is None:
            robot = self._robot_settings
            if robot is None:
                self._slot = EmulatorSlot(self.settings)
            else:
                camera = port_of(robot.camera.emulator_url)
                self._slot = EmulatorSlot(self.settings, robot.go1.robot_port, camera)
        return self._slot

    def _go2_emulators(self) -> Go2EmulatorSlot:
        if self._go2_slot is None:
            robot = self._robot_settings
            if robot is None:
                self._go2_slot = Go2EmulatorSlot(self.settings)
            else:
                emulator = robot.go2_emulator
                referee = port_of(emulator.referee_url)
                self._go2_slot = Go2EmulatorSlot(self.settings, emulator.domain, referee)
        return self._go2_slot

    async def _run(
        self, trial: Trial, on_started: Callable[[str], None] | None = None
    ) -> TrialOutcome:
        robot = self.robot or trial.backend
        request = EpisodeCreate(
            robot=robot,
            success="referee",
            course=trial.course,
            method=trial.arm.method,
            model=trial.arm.model,
            history=trial.arm.history,
            budget_s=trial.budget_s,
            seed=trial.seed,
            planner_seed=trial.planner_seed if trial.repeat else None,
            realtime=False,
        )
        try:
            episode = await self.manager.create(request)
        except ServiceError as exc:
            return TrialOutcome(
                trial.key, None, "error", reason=exc.reason, worker=worker_name(), robot=robot
            )
        runner = self.manager.runner(episode.id)
        if on_started is not None:
            on_started(episode.id)
        try:
            await self.manager.wait(episode.id)
        except asyncio.CancelledError:
            if runner is not None:
                await runner.stop(reason=INTERRUPTED_REASON)
            raise
        assert runner is not None
        # A replayed sweep that missed its cache did not run the trial: not a finished failure.
        missed = (runner.end_reason or "").startswith(MISS_PREFIX)
        return TrialOutcome(
            key=trial.key,
            episode_id=episode.id,
            state="error" if missed else runner.state.value,
            success=runner.success,
            skill_seconds=round(runner.totals.skill_seconds, 3),
            wall_seconds=round(runner.totals.wall_seconds, 3),
            steps=runner.totals.step_count,
            reason=runner.end_reason,
            worker=worker_name(),
            robot=robot,
        )


def port_of(url: str) -> int:
    """The port of a named emulator's camera or referee URL (the sweep serves it there)."""
    port = urlsplit(url).port
    if port is None:
        raise ValueError(f"{url!r} names no port")
    return port


class BlockingRuntime:
    """A `TrialRuntime` on its own event loop thread, for callers that are not async (Ray).

    The loop lives as long as the process (Ray keeps its worker processes), so the engine and
    the imported simulator are paid for once per process, not once per trial.
    """

    _instance: BlockingRuntime | None = None
    _lock = threading.Lock()

    def __init__(self, settings: Settings) -> None:
        self.loop = asyncio.new_event_loop()
        self._thread = threading.Thread(
            target=self.loop.run_forever, name="vlmpc-eval-loop", daemon=True
        )
        self._thread.start()
        self.runtime = self._wait(self._open(settings))

    @staticmethod
    async def _open(settings: Settings) -> TrialRuntime:
        return TrialRuntime(settings)

    def _wait(self, coroutine: Coroutine[Any, Any, T]) -> T:
        return asyncio.run_coroutine_threadsafe(coroutine, self.loop).result()

    @classmethod
    def shared(cls, settings: Settings) -> BlockingRuntime:
        with cls._lock:
            if cls._instance is None:
                cls._instance = cls(settings)
            return cls._instance

    def run(self, trial: Trial) -> TrialOutcome:
        return self._wait(self.runtime.run(trial))
