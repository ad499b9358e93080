"""One render worker process seen from the service: started on first use, one job at a time,
killed when a job runs over its time limit, closed when idle or after MAX_JOBS renders.

Why a process and not a thread: a thread cannot be stopped, so a render that takes too long
would keep its thread (and its GL context) busy until it ends, however long; MuJoCo's model
compile holds the GIL for seconds on a large course, which stalls the event loop (and
`/healthz`) although the render runs in a thread; and the memory a render leaves behind (GL
contexts, Mesa's caches, a fragmented heap: 226 -> 363 MB for one 200-log map, kept) is given
back only when the process that used it exits. A killed or crashed worker is replaced by a
fresh one at the next job.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import sys
from pathlib import Path
from typing import Any

from server.coursework import wire
from server.coursework.job import RenderJob
from server.errors import ServiceError, TooSlowError

log = logging.getLogger(__name__)
START_TIMEOUT_S = 60.0  # importing MuJoCo and OpenCV: about a second, far more on a busy box
CLOSE_TIMEOUT_S = 5.0
MAX_JOBS = 50  # renders per worker before it is replaced (bounds what a long life collects)
ROOT = Path(__file__).resolve().parents[2]  # the folder holding the `server` package


class WorkerError(ServiceError):
    """The worker failed to start, died during a job, or the render raised (500, reason)."""


class WorkerProcess:
    """`python -m server.coursework.worker` as a child process; not safe for concurrent jobs
    (the lane that owns it holds a lock around `render`)."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.jobs = 0
        self._proc: asyncio.subprocess.Process | None = None
        #: set while a job is with the worker, and while no worker runs (what tests and
        #: benchmarks wait on instead of guessing with a sleep)
        self.rendering = asyncio.Event()
        self.stopped = asyncio.Event()
        self.stopped.set()

    @property
    def pid(self) -> int | None:
        return self._proc.pid if self._proc is not None else None

    @property
    def alive(self) -> bool:
        return self._proc is not None and self._proc.returncode is None

    async def _start(self) -> asyncio.subprocess.Process:
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(_python_path())}
        proc = await asyncio.create_subprocess_exec(
            sys.executable,
            "-m",
            "server.coursework.worker",
            stdin=asyncio.subprocess.PIPE,
            stdout=asyncio.subprocess.PIPE,
            env=env,
            start_new_session=True,  # a Ctrl-C in the terminal is the service's to handle
        )
        self._proc, self.jobs = proc, 0
        self.stopped.clear()
        assert proc.stdout is not None
        try:
            async with asyncio.timeout(START_TIMEOUT_S):
                hello = await wire.read_async(proc.stdout)
        except (TimeoutError, asyncio.IncompleteReadError, wire.WireError) as exc:
            code = await self.kill()
            raise WorkerError(f"the {self.name} map renderer did not start (exit {code})") from exc
        if not (isinstance(hello, tuple) and hello[:1] == ("ready",)):
            await self.kill()
            raise WorkerError(f"the {self.name} map renderer said {hello!r} at start")
        log.info("map renderer %s started (pid %s)", self.name, proc.pid)
        return proc

    async def render(self, job: RenderJob, timeout_s: float) -> bytes:
        """The PNG for `job`; TooSlowError after `timeout_s` (the worker is killed)."""
        if self._proc is not None and not self.alive:
            await self.kill()  # died between jobs: reap it, then start afresh
        proc = self._proc or await self._start()
        assert proc.stdin is not None and proc.stdout is not None
        try:
            proc.stdin.write(wire.encode(job))
            await proc.stdin.drain()
            self.rendering.set()
            async with asyncio.timeout(timeout_s):
                reply: Any = await wire.read_async(proc.stdout)
        except TimeoutError:
            await self.kill()
            raise TooSlowError(
                f"the map of {job.spec.name!r} took over {timeout_s:g} s to render; the render "
                "was stopped"
            ) from None
        except (asyncio.IncompleteReadError, ConnectionError, wire.WireError) as exc:
            code = await self.kill()
            raise WorkerError(
                f"the map renderer exited (code {code}) while rendering {job.spec.name!r}"
            ) from exc
        except BaseException:  # cancelled mid-job: the reply would arrive out of turn
            await asyncio.shield(self.kill())
            raise
        finally:
            self.rendering.clear()
        self.jobs += 1
        if self.jobs >= MAX_JOBS:
            await self.close()
        kind, value = reply
        if kind != "ok":
            raise WorkerError(f"rendering the map of {job.spec.name!r} failed: {value}")
        return bytes(value)

    async def kill(self) -> int | None:
        """Kill the worker (also a stopped one) and reap it; its exit code."""
        proc, self._proc = self._proc, None
        if proc is None:
            return None
        with contextlib.suppress(ProcessLookupError):
            proc.kill()
        code = await proc.wait()
        self.stopped.set()
        log.info("map renderer %s (pid %s) killed: exit %s", self.name, proc.pid, code)
        return code

    async def close(self) -> None:
        """Let the worker exit (end of its stdin), killing it if it does not within 5 s."""
        proc = self._proc
        if proc is None:
            return
        if proc.stdin is not None:
            proc.stdin.close()
        try:
            async with asyncio.timeout(CLOSE_TIMEOUT_S):
                await proc.wait()
        except TimeoutError:
            await self.kill()
            return
        self._proc = None
        self.stopped.set()
        log.info("map renderer %s (pid %s) exited", self.name, proc.pid)


def _python_path() -> list[str]:
    """The child finds this checkout's packages first, whatever put them on our path."""
    extra = os.environ.get("PYTHONPATH", "")
    return [str(ROOT), *(p for p in extra.split(os.pathsep) if p)]
