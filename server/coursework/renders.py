"""Map renders: two worker lanes, a time limit, a bounded PNG cache, one render per picture.

- **Lanes.** A course of more than HEAVY_GEOMS MuJoCo geoms (the shipped courses have at most
  331, kept generated ones at most 500; an upload may have 3000) is rendered by the `large`
  worker, every other course by the `small` one. So an indoor-1 map never waits behind a
  large map, and large maps take one core at most. Each lane renders one map at a time.
- **Limits.** A render running longer than `render_timeout_s` is a 504 and its worker is
  killed (the next job starts a fresh one). A request that finds MAX_WAITING others waiting
  for its lane, or waits longer than `render_timeout_s` for it, is a 503 with Retry-After.
- **Cache.** PNGs are kept by (the course's content hash, seed, width): the hash is the
  SHA-256 of the validated course, so a changed file is a new picture and a renamed or
  re-uploaded unchanged one is not. At most CACHE_ITEMS pictures and CACHE_BYTES in all; the
  least recently used goes first. Requests for a picture being rendered share that render.
- **Memory.** A worker idle for `render_idle_s` exits, so what rendering took (a big course's
  map: 100-300 MB) is given back; the service process itself never opens a GL context here.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import logging
from collections import OrderedDict
from collections.abc import Awaitable
from dataclasses import dataclass, field

from robot_driver.sim.course import CourseFile
from robot_driver.sim.obstacles import parts
from server.coursework.job import RenderJob
from server.coursework.process import WorkerProcess
from server.errors import BusyError

log = logging.getLogger(__name__)
HEAVY_GEOMS = 500
MAX_WAITING = 4  # requests waiting for one lane's worker (beyond the one rendering)
CACHE_ITEMS = 64
CACHE_BYTES = 32 * 1024 * 1024
Key = tuple[str, int | None, int]


def course_digest(spec: CourseFile) -> str:
    """SHA-256 of the course as validated: what the picture is drawn from."""
    return hashlib.sha256(spec.model_dump_json().encode()).hexdigest()


def geoms(spec: CourseFile) -> int:
    """The MuJoCo geoms the course's obstacles add (the rule that limits them to 3000)."""
    return sum(parts(ob.kind, ob.size, ob) for ob in spec.obstacles)


class PngCache:
    """Least-recently-used PNGs, bounded by count and by total bytes."""

    def __init__(self, max_items: int = CACHE_ITEMS, max_bytes: int = CACHE_BYTES) -> None:
        self.max_items, self.max_bytes = max_items, max_bytes
        self._items: OrderedDict[Key, bytes] = OrderedDict()
        self.bytes = 0

    def __len__(self) -> int:
        return len(self._items)

    def get(self, key: Key) -> bytes | None:
        png = self._items.get(key)
        if png is not None:
            self._items.move_to_end(key)
        return png

    def put(self, key: Key, png: bytes) -> None:
        if len(png) > self.max_bytes:
            return
        old = self._items.pop(key, None)
        self.bytes -= len(old) if old is not None else 0
        self._items[key] = png
        self.bytes += len(png)
        while len(self._items) > self.max_items or self.bytes > self.max_bytes:
            _, dropped = self._items.popitem(last=False)
            self.bytes -= len(dropped)


@dataclass
class Lane:
    """One worker process and the requests queued for it."""

    name: str
    worker: WorkerProcess
    lock: asyncio.Lock = field(default_factory=asyncio.Lock)
    waiting: int = 0
    idle_timer: asyncio.TimerHandle | None = None


class MapRenders:
    """The service's map renders (one per app; `close()` stops the workers)."""

    def __init__(self, timeout_s: float, idle_s: float) -> None:
        self.timeout_s, self.idle_s = timeout_s, idle_s
        self.small = Lane("small", WorkerProcess("small"))
        self.large = Lane("large", WorkerProcess("large"))
        self.cache = PngCache()
        self._inflight: dict[Key, asyncio.Task[bytes]] = {}
        self._retiring: set[asyncio.Task[None]] = set()

    def lane_for(self, spec: CourseFile) -> Lane:
        return self.large if geoms(spec) > HEAVY_GEOMS else self.small

    async def png(self, spec: CourseFile, digest: str, seed: int | None, width: int) -> bytes:
        """The map's PNG: from the cache, from a render of it already running, or rendered."""
        return await self.submit(spec, digest, seed, width)

    def submit(
        self, spec: CourseFile, digest: str, seed: int | None, width: int
    ) -> Awaitable[bytes]:
        """Admit a render now (BusyError when its lane's queue is full) and return what to
        await for the PNG; a cached picture or a running render of it is shared."""
        key = (digest, seed, width)
        cached = self.cache.get(key)
        if cached is not None:
            done: asyncio.Future[bytes] = asyncio.get_running_loop().create_future()
            done.set_result(cached)
            return done
        task = self._inflight.get(key)
        if task is None:
            lane = self.lane_for(spec)
            if lane.waiting >= MAX_WAITING:
                raise BusyError(
                    f"{lane.waiting} {lane.name}-course maps are waiting to be rendered; "
                    "try again in a few seconds"
                )
            lane.waiting += 1  # counted now: the task starts later
            task = asyncio.create_task(self._render(key, lane, RenderJob(spec, seed, width)))
            self._inflight[key] = task
            task.add_done_callback(lambda done: self._forget(key, done))
        return asyncio.shield(task)

    def _forget(self, key: Key, task: asyncio.Task[bytes]) -> None:
        if self._inflight.get(key) is task:
            del self._inflight[key]
        if not task.cancelled():
            task.exception()  # retrieved: every waiter got it already, or none waits

    async def _render(self, key: Key, lane: Lane, job: RenderJob) -> bytes:
        try:
            async with asyncio.timeout(self.timeout_s):
                await lane.lock.acquire()
        except TimeoutError:
            raise BusyError(
                f"the {lane.name}-course map renderer was busy for over {self.timeout_s:g} s; "
                "try again in a few seconds"
            ) from None
        finally:
            lane.waiting -= 1
        try:
            self._cancel_idle(lane)
            png = await lane.worker.render(job, self.timeout_s)
        finally:
            lane.lock.release()
            self._arm_idle(lane)
        self.cache.put(key, png)
        return png

    def _cancel_idle(self, lane: Lane) -> None:
        if lane.idle_timer is not None:
            lane.idle_timer.cancel()
            lane.idle_timer = None

    def _arm_idle(self, lane: Lane) -> None:
        self._cancel_idle(lane)
        if lane.worker.alive:
            loop = asyncio.get_running_loop()
            lane.idle_timer = loop.call_later(self.idle_s, self._retire_soon, lane)

    def _retire_soon(self, lane: Lane) -> None:
        lane.idle_timer = None
        task = asyncio.get_running_loop().create_task(self._retire(lane))
        self._retiring.add(task)
        task.add_done_callback(self._retiring.discard)

    async def _retire(self, lane: Lane) -> None:
        """Close an idle worker (unless a job came meanwhile): its memory goes back."""
        if lane.lock.locked() or lane.waiting:
            return
        async with lane.lock:
            log.info("map renderer %s idle for %g s: closing it", lane.name, self.idle_s)
            await lane.worker.close()

    async def close(self) -> None:
        """Stop every render and worker (the app's shutdown)."""
        for task in [*self._inflight.values(), *self._retiring]:
            task.cancel()
        for task in [*self._inflight.values(), *self._retiring]:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        for lane in (self.small, self.large):
            self._cancel_idle(lane)
            await lane.worker.kill()
