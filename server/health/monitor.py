"""The health of every configured backend, sampled while someone looks, pushed to watchers.

What is read, per physical backend:
- a trial runs on it: its episode's robot (the one the runner drives);
- no trial, `probe_when_idle`, and someone with the token asked for it (`GET /api/robots`
  asks for every backend; a robot-channel WebSocket for the backends in its `probe` list —
  the start page names the one chosen in its form): a *probe* robot built like an episode's
  and connected (idle command only, as `vlmpc go1 status`), closed `probe_linger_s` after the
  last ask; a probe that cannot connect is retried every `probe_retry_s`; none after an e-stop;
- otherwise nothing ("idle": not connected).
A trial's start first takes the backend with `hold()`: the probe is closed and stays closed,
so only one link ever talks to the robot. The simulated backend is ready when MuJoCo is there.

Every sample is numbered; the same sample sets the Prometheus gauges, so the API and the
metrics agree. Watchers get `{"type": "robots", ...}` after each sample and every alert.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import logging
import time
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass
from typing import Any

from prometheus_client import CollectorRegistry

from robot_driver.link.robot import LinkedRobot
from robot_driver.robot import Robot
from server.backends import BackendEntry, BackendRegistry, BackendSpec
from server.health.checks import Check, Status, blockers, worst
from server.health.metrics import RobotMetrics
from server.health.reading import Reading, has_health, open_and_read, read
from server.settings import Settings

log = logging.getLogger(__name__)

#: How long closing a probe may take.
CLOSE_TIMEOUT_S = 3.0
#: Messages queued per watcher; a slow one loses the oldest.
WATCHER_QUEUE = 16

#: backend name -> (episode id, robot) of the trial running on it, if any
InUse = Callable[[str], tuple[str, Robot] | None]


@dataclass(slots=True)
class _Seen:
    """What the last sample saw of one backend."""

    source: str  # episode | probe | idle | starting | error
    episode_id: str | None = None
    reading: Reading | None = None
    error: str | None = None


class Watcher:
    """One robot-channel subscriber: a bounded queue of messages (None: a new sample)."""

    def __init__(self, method: str | None, probe: frozenset[str]) -> None:
        self.method = method
        self.probe = probe
        self.queue: asyncio.Queue[dict[str, Any] | None] = asyncio.Queue(WATCHER_QUEUE)

    def offer(self, message: dict[str, Any] | None) -> None:
        if self.queue.full():
            with contextlib.suppress(asyncio.QueueEmpty):
                self.queue.get_nowait()
        self.queue.put_nowait(message)


class HealthMonitor:
    def __init__(
        self,
        settings: Settings,
        backends: BackendRegistry,
        registry: CollectorRegistry,
        in_use: InUse,
        default_method: Callable[[], str],
        sim_active: Callable[[], int],
    ) -> None:
        self.settings = settings
        self.health = settings.health
        self.backends = backends
        self.metrics = RobotMetrics(registry)
        self._in_use = in_use
        self._default_method = default_method
        self._sim_active = sim_active
        self._probes: dict[str, Robot] = {}
        self._retry_at: dict[str, float] = {}
        self._locks: collections.defaultdict[str, asyncio.Lock] = collections.defaultdict(
            asyncio.Lock
        )
        self._held: collections.Counter[str] = collections.Counter()
        #: backends e-stopped since their last trial start: not probed (see `note_estop`)
        self._suspended: set[str] = set()
        self._seen: dict[str, _Seen] = {}
        self._sample_lock = asyncio.Lock()
        self._sampled_at = 0.0
        self._sampled_wall: float | None = None
        #: bumped when what a sample reads changed: a sample begun before is not current
        self._changes, self._sampled_changes = 0, -1
        self.sample_no = 0
        self._watchers: set[Watcher] = set()
        self._touched: dict[str, float] = {}
        self._wake = asyncio.Event()
        self._task: asyncio.Task[None] | None = None
        self._closed = False

    # ----------------------------------------------------------------- readers
    def touch(self, probe: frozenset[str] = frozenset()) -> None:
        """Someone looked: keep sampling, and probing the backends in `probe`, a while."""
        now = time.monotonic()
        self._touched[""] = now
        for name in probe:
            self._touched[name] = now
            seen = self._seen.get(name)
            if seen is not None and seen.source == "idle":
                self._changes += 1  # newly asked for: probe it now, not a period later
        self.ensure_running()

    def ensure_running(self) -> None:
        if self._closed or (self._task is not None and not self._task.done()):
            return
        self._task = asyncio.create_task(self._run(), name="robot-health")

    @contextlib.contextmanager
    def watch(self, method: str | None, probe: frozenset[str]) -> Any:
        watcher = Watcher(method, probe)
        self._watchers.add(watcher)
        self.touch(probe)
        self._wake.set()
        try:
            yield watcher
        finally:
            self._watchers.discard(watcher)
            self.touch(probe)

    async def reports(self, method: str | None = None, probe: bool = False) -> list[dict[str, Any]]:
        """Every backend's report, from a sample at most `sample_period_s` old; with `probe`,
        asks for a probe of every idle physical backend."""
        names = (e.name for e in self.backends.entries() if e.physical and probe)
        self.touch(frozenset(names))
        return await self.current(method)

    def set_probe(self, watcher: Watcher, probe: frozenset[str]) -> None:
        """An authenticated watcher may now have its backends probed."""
        watcher.probe = probe
        self.touch(probe)
        self._wake.set()

    async def current(self, method: str | None = None) -> list[dict[str, Any]]:
        """Every backend's report from a fresh-enough sample, probing nothing new."""
        if self._stale():
            await self.sample()
        return [self.report(entry, method) for entry in self.backends.entries()]

    def _stale(self) -> bool:
        changed = self._sampled_changes != self._changes
        return changed or time.monotonic() - self._sampled_at > self.health.sample_period_s

    # ----------------------------------------------------------------- trials
    @contextlib.asynccontextmanager
    async def hold(self, backend: str) -> AsyncIterator[None]:
        """The backend's link is the caller's: its probe is closed and stays closed."""
        self._held[backend] += 1
        self._suspended.discard(backend)
        try:
            async with self._locks[backend]:
                await self._close_probe(backend)
            yield
        finally:
            self._held[backend] -= 1
            self._changes += 1  # the next reader sees the trial (or the idle robot) at once
            self._wake.set()

    def note_estop(self, backend: str) -> None:
        """No idle probe after an e-stop: a probe streams the idle command (mode 0), which may
        stand a damped robot up. Probing resumes when a trial start is attempted on it."""
        self._suspended.add(backend)

    def alert(self, message: dict[str, Any]) -> None:
        """Count a guard's alert and push it to every watcher."""
        self.metrics.alerts.labels(message["backend"], message["check"]).inc()
        if message["action"] == "estop":
            self.note_estop(message["backend"])
        for watcher in list(self._watchers):
            watcher.offer(message)

    def refused(self, backend: str, failed: list[Check]) -> None:
        for check in failed:
            self.metrics.refusals.labels(backend, check.name).inc()

    # ----------------------------------------------------------------- sampling
    async def sample(self) -> None:
        """Read every backend once, number the sample, set the gauges, tell the watchers."""
        async with self._sample_lock:
            if not self._stale():
                return
            physical = [e for e in self.backends.entries() if e.physical and e.available()]
            changes = self._changes
            await asyncio.gather(*(self._sample_backend(e) for e in physical))
            self.sample_no += 1
            self._sampled_changes = changes
            self._sampled_at = time.monotonic()
            self._sampled_wall = time.time()
            for entry in self.backends.entries():
                self.metrics.update(self.report(entry, self._default_method()))
        for watcher in list(self._watchers):
            watcher.offer(None)

    async def _sample_backend(self, entry: BackendEntry) -> None:
        name = entry.name
        async with self._locks[name]:
            use = self._in_use(name)
            if use is not None:
                await self._close_probe(name)
                episode_id, robot = use
                reading = read(robot) if isinstance(robot, LinkedRobot) else None
                self._seen[name] = _Seen("episode", episode_id, reading)
            elif name in self._suspended:
                await self._close_probe(name)
                self._seen[name] = _Seen("suspended")
            elif self._held[name]:
                last = self._seen.get(name)
                self._seen[name] = _Seen("starting", reading=last.reading if last else None)
            elif self.health.probe_when_idle and self._wants_probe(name):
                self._seen[name] = await self._probe(entry)
            else:
                await self._close_probe(name)
                self._seen[name] = _Seen("idle")

    async def _probe(self, entry: BackendEntry) -> _Seen:
        name = entry.name
        robot = self._probes.get(name)
        if robot is not None:
            assert isinstance(robot, LinkedRobot)
            reading = read(robot)
            if reading.link_error or reading.camera_error:
                await self._close_probe(name)
                self._retry_at[name] = time.monotonic() + self.health.probe_retry_s
            return _Seen("probe", reading=reading)
        last = self._seen.get(name)
        if time.monotonic() < self._retry_at.get(name, 0.0) and last is not None:
            return last
        try:
            built = entry.factory(
                BackendSpec(
                    course=None, location=None, seed=0, realtime=False, settings=self.settings
                )
            )
        except Exception as exc:
            self._retry_at[name] = time.monotonic() + self.health.probe_retry_s
            return _Seen("error", error=str(exc))
        if not has_health(built):
            with contextlib.suppress(Exception):
                await built.close()
            self._retry_at[name] = float("inf")
            return _Seen("idle")
        assert isinstance(built, LinkedRobot)
        reading = await open_and_read(built, self.health)
        if reading.link_error or reading.camera_error:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(built.close(), CLOSE_TIMEOUT_S)
            self._retry_at[name] = time.monotonic() + self.health.probe_retry_s
        else:
            self._probes[name] = built
        return _Seen("probe", reading=reading)

    async def _close_probe(self, name: str) -> None:
        robot = self._probes.pop(name, None)
        if robot is None:
            return
        try:
            await asyncio.wait_for(robot.close(), CLOSE_TIMEOUT_S)
        except Exception as exc:
            log.warning("closing the %s health probe: %s", name, exc)

    def _recent(self, name: str) -> bool:
        at = self._touched.get(name)
        return at is not None and time.monotonic() - at < self.health.probe_linger_s

    def _wants_probe(self, name: str) -> bool:
        return any(name in w.probe for w in self._watchers) or self._recent(name)

    def _watched(self) -> bool:
        return bool(self._watchers) or self._recent("")

    def _trial_running(self) -> bool:
        return any(self._in_use(e.name) is not None for e in self.backends.entries())

    async def _run(self) -> None:
        try:
            while not self._closed and (self._watched() or self._trial_running()):
                self._wake.clear()  # before, so a change during the sample wakes the next
                try:
                    await self.sample()
                except Exception:
                    log.exception("robot health sample failed")
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(self._wake.wait(), self.health.sample_period_s)
        finally:
            for name in list(self._probes):
                await self._close_probe(name)

    async def close(self) -> None:
        """Stop sampling and close every probe (service shutdown)."""
        self._closed = True
        task, self._task = self._task, None
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
        for name in list(self._probes):
            await self._close_probe(name)

    # ----------------------------------------------------------------- reports
    def report(self, entry: BackendEntry, method: str | None) -> dict[str, Any]:
        """One backend's health as the API, the robot channel and the metrics show it."""
        method = method or self._default_method()
        base: dict[str, Any] = {
            "name": entry.name,
            "backend": entry.kind,
            "physical": entry.physical,
            "description": entry.description,
            "available": entry.available(),
            "sample": self.sample_no,
            "sampled_at": self._sampled_wall,
            "method": method,
            "needs_depth": method in self.health.depth_methods,
        }
        if not entry.physical:
            available = base["available"]
            running = self._sim_active()
            cap = self.settings.runner.max_sim_episodes
            text = f"{running} of {cap} simulated episodes running"
            if not available:
                ready = Check("ready", Status.FAIL, "MuJoCo is not installed")
            elif running >= cap:
                ready = Check("ready", Status.WARN, f"{text}: at the cap")
            else:
                ready = Check("ready", Status.OK, text)
            return self._finish(base, "sim", "ready", None, [ready])
        seen = self._seen.get(entry.name) or _Seen("idle")
        base["episode_id"] = seen.episode_id
        if seen.error is not None:
            checks = [Check("link", Status.FAIL, seen.error)]
            return self._finish(base, "go1", seen.source, None, checks)
        reading = seen.reading
        if reading is None:
            what = "not connected (no trial; not probed)"
            if seen.source == "suspended":
                what = "not probed since an e-stop; a trial start checks it again"
            elif seen.source == "episode":
                what = "this backend's robot has no health view"
            checks = [Check("link", Status.UNKNOWN, what)]
            kind = "other" if seen.source == "episode" else "go1"
            return self._finish(base, kind, seen.source, None, checks)
        checks = reading.checks(self.health, method, in_trial=seen.source == "episode")
        return self._finish(base, "go1", seen.source, reading, checks)

    @staticmethod
    def _finish(
        base: dict[str, Any],
        kind: str,
        source: str,
        reading: Reading | None,
        checks: list[Check],
    ) -> dict[str, Any]:
        failed = blockers(checks)
        base.update(
            kind=kind,
            source=source,
            link=reading.figures.as_dict() if reading and reading.figures else None,
            camera=_camera_dict(reading),
            checks=[c.as_dict() for c in checks],
            status=worst(checks).value,
            ready=not failed and all(c.status is not Status.UNKNOWN for c in checks[:1]),
            blockers=[c.describe() for c in failed],
        )
        return base


def _camera_dict(reading: Reading | None) -> dict[str, Any] | None:
    if reading is None or reading.camera is None:
        return None
    cam = reading.camera
    return {
        "name": cam.name,
        "connected": cam.connected,
        "fps": cam.fps,
        "frame_age": cam.frame_age,
        "width": cam.width,
        "height": cam.height,
        "depth": cam.depth,
        "error": cam.error,
    }
