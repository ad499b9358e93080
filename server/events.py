"""Typed events the runner publishes, and the in-process bus that fans them out.

Every event names its episode and gets a per-episode sequence number from the bus, so a watcher
can tell order and gaps. `FrameEvent` carries JPEG bytes (sent as a binary WebSocket message
right after its JSON header); every other event is JSON only.

Encoded once: `Event.encoded()` serialises an event on its first call and hands every later
caller the same `Encoded` objects, so N viewers (and any other transport) send the bytes of
one encode, not N. The bus stamps `seq` before any subscriber sees the event; nothing changes
an event after it is published.

Back-pressure: each subscriber has a bounded queue. `publish()` never waits. A full queue drops
frames first (a frame is only queued while the queue is under half full, and queued frames are
evicted to make room for other events); if a subscriber is so far behind that only non-frame
events fill its queue, it is marked overflowed and closed (`lost()` returns), and its reader
reconnects to get a fresh snapshot. The runner is never slowed by a watcher.
"""

from __future__ import annotations

import asyncio
import time
from collections import deque
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr


@dataclass(frozen=True, slots=True)
class Encoded:
    """One event as every viewer gets it; the same objects go to every socket.

    `json` is the event's UTF-8 JSON, for a transport that sends bytes; `text` is that JSON as
    a str, for ASGI's `websocket.send`, which takes text as str; `binary` is a frame's JPEG (the
    bytes object the runner published), the binary message after the header, else None.
    """

    json: bytes
    text: str
    binary: bytes | None = None


class Event(BaseModel):
    """Common fields: which episode, the bus-assigned sequence number, wall-clock time."""

    model_config = ConfigDict(frozen=False)

    type: str
    episode_id: str
    seq: int = 0
    ts: float = Field(default_factory=time.time)
    _encoded: Encoded | None = PrivateAttr(default=None)

    def encoded(self) -> Encoded:
        """The event on the wire: encoded on the first call, shared by every later one."""
        # Straight from pydantic's dict of private attributes: the attribute path (`self.
        # _encoded`) costs microseconds, and this runs once per event per viewer.
        private = self.__pydantic_private__
        assert private is not None
        cached: Encoded | None = private["_encoded"]
        if cached is None:
            cached = private["_encoded"] = encode_event(self)
        return cached

    def stamp(self, seq: int) -> None:
        """The bus's sequence number (an encoding made before it is dropped)."""
        self.seq = seq
        self._encoded = None


class EpisodeStateEvent(Event):
    type: Literal["episode_state"] = "episode_state"
    state: str
    reason: str | None = None
    success: bool = False


class FrameEvent(Event):
    """Header of a JPEG frame; `jpeg` goes out as the binary message that follows it."""

    type: Literal["frame"] = "frame"
    step: int
    live: bool
    width: int
    height: int
    size: int
    sha256: str | None = None
    pose: dict[str, float] | None = None
    jpeg: bytes = Field(default=b"", exclude=True, repr=False)


class ModelRequestEvent(Event):
    type: Literal["model_request"] = "model_request"
    step: int
    method: str
    model: str | None


class ModelReplyEvent(Event):
    type: Literal["model_reply"] = "model_reply"
    step: int
    reasoning: str
    plan: list[list[str]]
    raw: list[str]
    latency_s: float
    usage: dict[str, Any]
    error: str | None = None


class DecisionEvent(Event):
    type: Literal["decision"] = "decision"
    step: int
    skill: str | None
    magnitude: str | None
    progress: bool | None
    source: str
    error: str | None = None


class ApprovalRequestEvent(Event):
    """Override mode: the operator must approve, replace or skip this proposal."""

    type: Literal["approval_request"] = "approval_request"
    step: int
    skill: str | None
    magnitude: str | None


class SkillStartedEvent(Event):
    type: Literal["skill_started"] = "skill_started"
    step: int
    skill: str
    magnitude: str
    duration: float


class SkillFinishedEvent(Event):
    type: Literal["skill_finished"] = "skill_finished"
    step: int
    skill: str
    magnitude: str
    seconds: float
    stopped: bool
    moved: bool | None
    goal_reached: bool
    #: the goal detector cut the skill short: the robot stopped where it judged the toy
    goal_seen: bool = False


class PoseEvent(Event):
    type: Literal["pose"] = "pose"
    x: float
    y: float
    yaw: float
    live: bool = False


class BudgetEvent(Event):
    type: Literal["budget"] = "budget"
    skill_seconds: float
    budget_s: float
    wall_seconds: float
    model_seconds: float
    steps: int


class StepRecordedEvent(Event):
    """A step is committed to the database; `data` is the step as the REST API returns it."""

    type: Literal["step"] = "step"
    step: int
    data: dict[str, Any]


class ErrorEvent(Event):
    type: Literal["error"] = "error"
    message: str
    step: int | None = None
    fatal: bool = False


class RobotAlertEvent(Event):
    """A health check acted during a trial: `action` stop, estop, or watchdog (alert only)."""

    type: Literal["robot_alert"] = "robot_alert"
    #: the robot's name, as GET /api/robots lists it
    backend: str
    check: str
    action: str
    message: str


class GoalVerdictEvent(Event):
    """The goal detector's verdict on one observation (server/runner/goal.py)."""

    type: Literal["goal_verdict"] = "goal_verdict"
    step: int
    reached: bool
    distance_m: float | None
    source: str
    reason: str


class GoalProposalEvent(Event):
    """The detector says "reached" and the operator is asked (the robot stands still)."""

    type: Literal["goal_proposal"] = "goal_proposal"
    step: int
    distance_m: float | None
    source: str
    reason: str
    proposed_at: float


class GoalAnswerEvent(Event):
    """The operator answered a goal proposal: reached (the episode succeeds) or not yet."""

    type: Literal["goal_answer"] = "goal_answer"
    step: int
    reached: bool


def encode_event(event: Event) -> Encoded:
    """Serialise one event (what `Event.encoded()` calls once per event)."""
    data = event.__pydantic_serializer__.to_json(event)
    binary = event.jpeg if isinstance(event, FrameEvent) else None
    return Encoded(json=data, text=data.decode(), binary=binary)


class SubscriberOverflowError(Exception):
    """The subscriber fell so far behind that events other than frames were lost."""


class Subscription:
    """One watcher's bounded queue; iterate it (async) or call `get()`."""

    def __init__(self, bus: EventBus, episode_id: str | None, maxsize: int) -> None:
        self._bus = bus
        self.episode_id = episode_id
        self.maxsize = maxsize
        self._items: deque[Event] = deque()
        self._wakeup = asyncio.Event()
        self._lost = asyncio.Event()
        self.dropped_frames = 0
        self.overflowed = False
        self.closed = False

    def offer(self, event: Event) -> None:
        """Queue without waiting; frames are the first to go when the queue is full."""
        if self.closed:
            return
        if isinstance(event, FrameEvent):
            if len(self._items) >= self.maxsize // 2:
                self._drop_frame()
                return
        elif len(self._items) >= self.maxsize and not self._evict_frame():
            self.overflowed = True
            self._lost.set()
            self.close()
            self._bus.note_overflow()
            return
        self._items.append(event)
        self._wakeup.set()

    def _evict_frame(self) -> bool:
        for index, item in enumerate(self._items):
            if isinstance(item, FrameEvent):
                del self._items[index]
                self._drop_frame()
                return True
        return False

    def _drop_frame(self) -> None:
        self.dropped_frames += 1
        self._bus.note_dropped_frame()

    async def get(self) -> Event:
        """Next event; raises SubscriberOverflowError or StopAsyncIteration when closed."""
        while not self._items:
            if self.overflowed:
                raise SubscriberOverflowError("watcher fell behind; reconnect for a snapshot")
            if self.closed:
                raise StopAsyncIteration
            self._wakeup.clear()
            await self._wakeup.wait()
        return self._items.popleft()

    async def lost(self) -> None:
        """Returns once the subscriber has overflowed: its reader is too far behind to keep.

        A reader stuck sending to a peer that stopped reading never gets to `get()`'s error;
        whoever serves it waits on this instead and drops it.
        """
        await self._lost.wait()

    def __aiter__(self) -> AsyncIterator[Event]:
        return self

    async def __anext__(self) -> Event:
        return await self.get()

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._bus.unsubscribe(self)
        self._wakeup.set()

    def __len__(self) -> int:
        return len(self._items)


class EventBus:
    """Fan-out of events to subscribers (one episode's, or all). Loop-thread only.

    Subscribers are kept by the episode they follow (None: every episode), so publishing one
    episode's event touches only its own watchers.
    """

    def __init__(
        self,
        queue_size: int = 64,
        on_dropped_frame: Callable[[], None] | None = None,
        on_overflow: Callable[[], None] | None = None,
    ) -> None:
        self.queue_size = queue_size
        self._subscribers: dict[str | None, set[Subscription]] = {}
        self._seq: dict[str, int] = {}
        self._on_dropped_frame = on_dropped_frame
        self._on_overflow = on_overflow
        self.dropped_frames = 0
        self.overflowed = 0

    def subscribe(self, episode_id: str | None = None, maxsize: int | None = None) -> Subscription:
        sub = Subscription(self, episode_id, maxsize or self.queue_size)
        self._subscribers.setdefault(episode_id, set()).add(sub)
        return sub

    def unsubscribe(self, sub: Subscription) -> None:
        subs = self._subscribers.get(sub.episode_id)
        if subs is not None:
            subs.discard(sub)
            if not subs:
                del self._subscribers[sub.episode_id]

    def subscriptions(self, episode_id: str | None) -> list[Subscription]:
        """The open subscriptions to exactly `episode_id` (None: those to every episode)."""
        return list(self._subscribers.get(episode_id, ()))

    def has_subscribers(self, episode_id: str) -> bool:
        return episode_id in self._subscribers or None in self._subscribers

    def publish(self, event: Event) -> Event:
        """Stamp the event with its sequence number and offer it to every matching subscriber."""
        seq = self._seq.get(event.episode_id, 0) + 1
        self._seq[event.episode_id] = seq
        event.stamp(seq)
        for key in (event.episode_id, None):
            subs = self._subscribers.get(key)
            if subs:
                for sub in list(subs):
                    sub.offer(event)
        return event

    def last_seq(self, episode_id: str) -> int:
        return self._seq.get(episode_id, 0)

    def note_dropped_frame(self) -> None:
        self.dropped_frames += 1
        if self._on_dropped_frame is not None:
            self._on_dropped_frame()

    def note_overflow(self) -> None:
        self.overflowed += 1
        if self._on_overflow is not None:
            self._on_overflow()

    def close(self) -> None:
        for subs in list(self._subscribers.values()):
            for sub in list(subs):
                sub.close()
