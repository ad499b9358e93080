"""The live Foxglove view: a Foxglove WebSocket server beside the service (`vlmpc serve
--foxglove-port N`), streaming every episode as it runs on the topics of the MCAP export.

Fed like a viewer, off the critical path: one bus subscription to every episode (bounded; a
slow view loses frames, never stalls the runner or a stop) and one task that turns events into
Foxglove messages (`server.foxglove.messages`, the export's builders). A topic nobody is
subscribed to costs nothing: its message is not even built (`Channel.has_sinks()`). The
SDK's server runs on its own threads and drops the oldest messages for a client that falls
behind. Health reports come from the health monitor as a watcher, as on the robot channel.

Several episodes at once share the topics; each message that can names its episode
(`/events`, `/decision`, `/budget`), and `/scene` shows the last started episode's course.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from collections import deque
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from typing import Any

import foxglove

from server.api.services import Services
from server.db import repository as repo
from server.events import (
    ApprovalRequestEvent,
    BudgetEvent,
    DecisionEvent,
    EpisodeStateEvent,
    ErrorEvent,
    Event,
    FrameEvent,
    GoalAnswerEvent,
    GoalProposalEvent,
    ModelReplyEvent,
    PoseEvent,
    RobotAlertEvent,
    SkillFinishedEvent,
    SkillStartedEvent,
    StepRecordedEvent,
    SubscriberOverflowError,
)
from server.foxglove import messages as fox
from server.foxglove.course import placed_course
from server.foxglove.schemas import RECORDED_ONLY, SCHEMAS, TOPICS
from server.state import EpisodeState

log = logging.getLogger(__name__)
#: Events a view may hold before frames are dropped (a view is one reader, kept cheap).
QUEUE = 256
ENDED_KEPT = 256
LIVE_TOPICS = {t: s for t, s in TOPICS.items() if t not in RECORDED_ONLY}


@dataclass
class _Episode:
    """What the view remembers of one running episode between its events."""

    reply: dict[str, Any] = field(default_factory=dict)
    tokens: tuple[int, int] = (0, 0)
    announced: bool = False


class FoxgloveView:
    """The Foxglove server on `host:port` (0: any free port) and the task feeding it."""

    def __init__(self, services: Services, host: str, port: int) -> None:
        self.services = services
        self.context = foxglove.Context()
        self.channels = {
            topic: foxglove.Channel(
                topic,
                schema=foxglove.Schema(
                    name=name, encoding="jsonschema", data=json.dumps(SCHEMAS[name]).encode()
                ),
                message_encoding="json",
                context=self.context,
            )
            for topic, name in LIVE_TOPICS.items()
        }
        self.server = foxglove.start_server(
            name="vlmpc", host=host, port=port, context=self.context
        )
        self.episodes: dict[str, _Episode] = {}
        self.ended: deque[str] = deque(maxlen=ENDED_KEPT)
        self.tasks: set[asyncio.Task[None]] = set()
        self.fed = 0

    @property
    def port(self) -> int:
        return int(self.server.port)

    def start(self) -> None:
        self._spawn(self._pump(), "foxglove-events")
        self._spawn(self._health(), "foxglove-health")

    async def close(self) -> None:
        for task in list(self.tasks):
            task.cancel()
        for task in list(self.tasks):
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        self.server.stop()
        for channel in self.channels.values():
            channel.close()

    def _spawn(self, work: Any, name: str) -> None:
        task = asyncio.get_running_loop().create_task(work, name=name)
        self.tasks.add(task)
        task.add_done_callback(self.tasks.discard)

    async def _pump(self) -> None:
        """Every episode's events into the channels; a lost subscription is renewed."""
        while True:
            subscription = self.services.bus.subscribe(None, maxsize=QUEUE)
            try:
                async for event in subscription:
                    try:
                        self.feed(event)
                    except Exception:  # a bug here must not end the view; the runner is apart
                        log.exception("foxglove view: event %s not shown", event.type)
                return  # the bus closed: the service is stopping
            except SubscriberOverflowError:
                log.warning("foxglove view fell behind the events; resubscribing")
            finally:
                subscription.close()

    async def _health(self) -> None:
        monitor = self.services.manager.health
        with monitor.watch(None, frozenset()) as watcher:
            self._log_health(await monitor.current(None))
            while True:
                if await watcher.queue.get() is None:  # a new sample (else an alert)
                    self._log_health([monitor.report(e, None) for e in monitor.backends.entries()])

    def _log_health(self, reports: list[dict[str, Any]]) -> None:
        channel = self.channels["/health"]
        if channel.has_sinks():
            for report in reports:
                channel.log(fox.health(report))

    def _send(self, topic: str, build: Callable[[], dict[str, Any]], ns: int) -> None:
        channel = self.channels[topic]
        if channel.has_sinks():
            channel.log(build(), log_time=ns)

    def feed(self, event: Event) -> None:
        """One bus event as the messages of its topics."""
        self.fed += 1
        ns = int(event.ts * 1e9)
        episode_id = event.episode_id
        state = self.episodes.setdefault(episode_id, _Episode())
        if not state.announced and episode_id not in self.ended:
            state.announced = True
            self._spawn(self._announce(episode_id, ns), f"foxglove-scene-{episode_id}")
        if isinstance(event, FrameEvent):
            channel = self.channels["/head/image"]
            if channel.has_sinks():
                channel.log(fox.image_json(ns, event.jpeg), log_time=ns)
            if event.pose is not None:
                self._pose(ns, event.pose)
        elif isinstance(event, PoseEvent):
            self._pose(ns, {"x": event.x, "y": event.y, "yaw": event.yaw})
        elif isinstance(event, ModelReplyEvent):
            state.reply = {
                "reasoning": event.reasoning,
                "plan": event.plan,
                "usage": event.usage,
                "decide_seconds": event.latency_s,
            }
        elif isinstance(event, DecisionEvent):
            fields = {**state.reply, **event.model_dump(include=_DECISION_FIELDS)}
            self._send("/decision", lambda: fox.decision(episode_id, event.step, fields), ns)
            level = fox.LOG_WARNING if event.error else fox.LOG_INFO
            self._log(ns, level, fox.decision_line(fields), "decision")
        elif isinstance(event, StepRecordedEvent):
            usage = event.data.get("usage") or {}
            prompt, completion = state.tokens
            state.tokens = (
                prompt + int(usage.get("prompt_tokens") or 0),
                completion + int(usage.get("completion_tokens") or 0),
            )
        elif isinstance(event, BudgetEvent):
            tokens = state.tokens
            self._send(
                "/budget",
                lambda: fox.budget(
                    episode_id, event.steps, event.skill_seconds, event.budget_s, tokens
                ),
                ns,
            )
        else:
            self._other(event, ns)

    def _other(self, event: Event, ns: int) -> None:
        episode_id = event.episode_id
        if isinstance(event, SkillStartedEvent):
            detail: dict[str, Any] = {"skill": event.skill, "magnitude": event.magnitude}
            self._event(ns, "skill_started", episode_id, event.step, detail)
        elif isinstance(event, SkillFinishedEvent):
            detail = event.model_dump(include={"seconds", "moved", "stopped", "goal_reached"})
            self._event(ns, "skill_finished", episode_id, event.step, detail)
        elif isinstance(event, EpisodeStateEvent):
            if EpisodeState(event.state).terminal:
                detail = {"state": event.state, "success": event.success, "reason": event.reason}
                self._event(ns, "episode_ended", episode_id, None, detail)
                self.episodes.pop(episode_id, None)
                self.ended.append(episode_id)  # a late event of it announces nothing again
            line = f"episode {episode_id} {event.state}" + (
                f": {event.reason}" if event.reason else ""
            )
            self._log(ns, fox.LOG_INFO, line, "episode")
        elif isinstance(event, ApprovalRequestEvent):
            line = f"step {event.step}: waiting for the operator: {event.skill} {event.magnitude}"
            self._log(ns, fox.LOG_INFO, line, "operator")
        elif isinstance(event, ErrorEvent):
            level = fox.LOG_ERROR if event.fatal else fox.LOG_WARNING
            self._log(ns, level, event.message, "error")
        elif isinstance(event, RobotAlertEvent):
            line = f"{event.check} {event.action}: {event.message}"
            self._log(ns, fox.LOG_WARNING, line, "health")
        elif isinstance(event, GoalProposalEvent | GoalAnswerEvent):
            detail = event.model_dump(include={"reached", "distance_m", "reason"})
            self._event(ns, event.type, episode_id, event.step, detail)

    def _pose(self, ns: int, pose: dict[str, float]) -> None:
        self._send("/robot/pose", lambda: fox.pose_in_frame(ns, pose), ns)
        self._send("/tf", lambda: fox.transforms(ns, pose), ns)

    def _log(self, ns: int, level: int, message: str, name: str) -> None:
        self._send("/log", lambda: fox.log(ns, level, message, name), ns)

    def _event(
        self, ns: int, kind: str, episode_id: str, step: int | None, detail: dict[str, Any]
    ) -> None:
        self._send("/events", lambda: fox.event(kind, episode_id, step, **detail), ns)

    async def _announce(self, episode_id: str, ns: int) -> None:
        """`episode_started` with its course and method, and the course as the scene."""
        async with self.services.sessions() as session:
            episode = await repo.get_episode(session, episode_id)
        if episode is None:
            return
        detail = {"course": episode.course, "method": episode.method}
        self._event(ns, "episode_started", episode_id, None, detail)
        if episode.backend != "sim":
            return
        settings = self.services.settings
        course = await asyncio.to_thread(placed_course, episode.course, episode.seed, settings)
        if course is not None:
            self._send("/scene", lambda: fox.scene(ns, course), ns)


_DECISION_FIELDS = {"step", "skill", "magnitude", "progress", "source", "error"}


@contextlib.asynccontextmanager
async def foxglove_view(services: Services) -> AsyncIterator[FoxgloveView | None]:
    """The live view while the service runs, when `server.foxglove_port` is set."""
    port = services.settings.server.foxglove_port
    if port is None:
        yield None
        return
    view = FoxgloveView(services, services.settings.server.host, port)
    view.start()
    log.info("foxglove live view: ws://%s:%d", services.settings.server.host, view.port)
    try:
        yield view
    finally:
        await view.close()
