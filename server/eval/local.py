"""Trials in local worker processes: each process runs one episode at a time, many in a row.

Processes are spawned (a fork of a process with threads and GL contexts is not safe), open one
`TrialRuntime` each (the imports, the database engine and the first GL context are paid once per
worker, not per trial) and take trials over a pipe as they become free, so long and short
episodes balance out. The parent waits on the pipes, never on a timer: each message — ready,
started, finished — is one event for the progress view and the manifest.

Over named robots (`robots`) there is one worker per robot, and each runs its trials on its
robot only: one trial per robot at a time, as many at once as there are robots.

Ctrl-C reaches only the parent (workers ignore SIGINT): it tells busy workers to stop, and each
stops its robot, ends the episode as stopped and reports it before the worker quits.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import multiprocessing as mp
import os
import signal
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from typing import Any, Protocol

import cv2

from server.eval.plan import SweepError, Trial, TrialOutcome
from server.eval.runtime import INTERRUPTED_REASON, TrialRuntime, worker_name
from server.settings import Settings

log = logging.getLogger(__name__)

#: how long an interrupted sweep waits for busy workers to report their stopped episodes
STOP_GRACE_S = 15.0
JOIN_TIMEOUT_S = 10.0


class SweepObserver(Protocol):
    """What the pools tell the sweep as trials start and end."""

    refresh_s: float

    def started(self, trial: Trial, episode_id: str | None) -> None: ...

    def finished(self, trial: Trial, outcome: TrialOutcome) -> None: ...

    def tick(self) -> None: ...


# ------------------------------------------------------------------------------ worker side
def _worker_main(settings: Settings, conn: Connection, robot: str | None = None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # One episode per worker, one worker per core: Mesa's software rasterizer (llvmpipe) and
    # OpenCV would otherwise each start a thread per CPU in every worker, and N workers fight
    # over the same cores. Set before the first GL context exists; a user's choice wins.
    os.environ.setdefault("LP_NUM_THREADS", "1")
    cv2.setNumThreads(1)
    logging.basicConfig(level=logging.WARNING)
    asyncio.run(_serve(settings, conn, robot))


async def _serve(settings: Settings, conn: Connection, robot: str | None) -> None:
    loop = asyncio.get_running_loop()
    inbox: asyncio.Queue[tuple[Any, ...]] = asyncio.Queue()

    def readable() -> None:
        try:
            while conn.poll():
                inbox.put_nowait(conn.recv())
        except (EOFError, OSError):  # the parent is gone: finish what runs, then quit
            loop.remove_reader(conn.fileno())
            inbox.put_nowait(("quit",))

    loop.add_reader(conn.fileno(), readable)
    try:
        async with TrialRuntime(settings, robot) as runtime:
            conn.send(("ready", worker_name()))
            quitting = False
            while not quitting:
                message = await inbox.get()
                if message[0] == "quit":
                    break
                if message[0] == "trial":
                    quitting = await _run_one(runtime, message[1], inbox, conn)
    finally:
        loop.remove_reader(conn.fileno())
        conn.close()


async def _run_one(
    runtime: TrialRuntime,
    trial: Trial,
    inbox: asyncio.Queue[tuple[Any, ...]],
    conn: Connection,
) -> bool:
    """Run one trial, cancelling it on a stop or quit message; True when told to quit."""
    episode: list[str] = []

    def started(episode_id: str) -> None:
        episode.append(episode_id)
        conn.send(("started", trial.key, episode_id))

    task = asyncio.create_task(runtime.run(trial, on_started=started))
    quitting = False
    while not task.done():
        getter = asyncio.create_task(inbox.get())
        done, _ = await asyncio.wait({task, getter}, return_when=asyncio.FIRST_COMPLETED)
        if getter in done:
            kind = getter.result()[0]
            if kind in ("stop", "quit"):
                quitting = kind == "quit"
                task.cancel()
        else:
            getter.cancel()
    episode_id = episode[0] if episode else None
    try:
        outcome = await task
    except asyncio.CancelledError:
        outcome = TrialOutcome(trial.key, episode_id, "stopped", reason=INTERRUPTED_REASON)
    except Exception as exc:
        log.exception("trial %s failed", trial.key)
        outcome = TrialOutcome(
            trial.key, episode_id, "error", reason=f"{type(exc).__name__}: {exc}"
        )
    outcome.worker = worker_name()
    outcome.robot = outcome.robot or runtime.robot or trial.backend
    conn.send(("finished", trial.key, outcome))
    return quitting


# ------------------------------------------------------------------------------ parent side
@dataclass(slots=True)
class _Worker:
    process: BaseProcess
    conn: Connection
    ready: bool = False
    alive: bool = True
    trial: Trial | None = None


class LocalPool:
    """`workers` spawned processes running the trials (one per robot of `robots` when given);
    `run()` returns when all have ended."""

    def __init__(self, settings: Settings, workers: int, robots: tuple[str, ...] = ()) -> None:
        if workers < 1:
            raise SweepError("--workers must be at least 1")
        self.settings = settings
        self.robots: tuple[str | None, ...] = robots or (None,) * workers

    def run(self, trials: Iterable[Trial], observer: SweepObserver) -> list[TrialOutcome]:
        pending = deque(trials)
        if not pending:
            return []
        context = mp.get_context("spawn")
        pool: list[_Worker] = []
        for robot in self.robots[: len(pending)]:
            parent_end, child_end = context.Pipe()
            process = context.Process(
                target=_worker_main,
                args=(self.settings, child_end, robot),
                name=f"vlmpc-eval-{robot or 'worker'}",
            )
            process.start()
            child_end.close()
            pool.append(_Worker(process, parent_end))
        outcomes: list[TrialOutcome] = []
        try:
            while pending or any(w.trial is not None for w in pool):
                live = [w for w in pool if w.alive]
                if not live:
                    raise SweepError("every worker process exited; see the log above")
                ready = wait([w.conn for w in live], timeout=observer.refresh_s)
                if not ready:
                    observer.tick()
                for conn in ready:
                    worker = next(w for w in live if w.conn is conn)
                    self._handle(worker, pending, observer, outcomes)
        except KeyboardInterrupt:
            self._stop_busy(pool, observer, outcomes)
            raise
        finally:
            self._close(pool)
        return outcomes

    def _handle(
        self,
        worker: _Worker,
        pending: deque[Trial],
        observer: SweepObserver,
        outcomes: list[TrialOutcome],
    ) -> None:
        try:
            message = worker.conn.recv()
        except (EOFError, OSError):
            worker.alive = False
            if worker.trial is not None:
                outcome = TrialOutcome(worker.trial.key, None, "error", reason="worker exited")
                outcomes.append(outcome)
                observer.finished(worker.trial, outcome)
                worker.trial = None
            return
        kind = message[0]
        if kind == "started" and worker.trial is not None:
            observer.started(worker.trial, message[2])
            return
        if kind == "finished" and worker.trial is not None:
            outcomes.append(message[2])
            observer.finished(worker.trial, message[2])
            worker.trial = None
        elif kind == "ready":
            worker.ready = True
        if worker.trial is None and pending:
            worker.trial = pending.popleft()
            worker.conn.send(("trial", worker.trial))

    def _stop_busy(
        self, pool: list[_Worker], observer: SweepObserver, outcomes: list[TrialOutcome]
    ) -> None:
        busy = [w for w in pool if w.alive and w.trial is not None]
        for worker in busy:
            with contextlib.suppress(OSError):
                worker.conn.send(("stop",))
        empty: deque[Trial] = deque()
        while any(w.trial is not None and w.alive for w in busy):
            ready = wait([w.conn for w in busy if w.alive and w.trial], timeout=STOP_GRACE_S)
            if not ready:
                log.warning("workers did not report their stopped episodes in time")
                return
            for conn in ready:
                worker = next(w for w in busy if w.conn is conn)
                self._handle(worker, empty, observer, outcomes)

    @staticmethod
    def _close(pool: list[_Worker]) -> None:
        for worker in pool:
            with contextlib.suppress(OSError):
                worker.conn.send(("quit",))
        for worker in pool:
            worker.process.join(JOIN_TIMEOUT_S)
            if worker.process.is_alive():
                log.warning("worker %s did not quit; terminating it", worker.process.pid)
                worker.process.terminate()
                worker.process.join(JOIN_TIMEOUT_S)
            worker.conn.close()
