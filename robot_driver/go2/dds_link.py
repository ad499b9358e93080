"""The Go2's end of its link process: sport-mode Move streamed over DDS, the state readers and
the dead-man's switch.

Move is re-sent every 1/`rate_hz` (20 Hz) by a dedicated thread while a skill runs, since the
robot holds only the newest Move for about 1 s. When a motion ends — its deadline, a CLEAR, a
trip (heartbeat lost, state silent, not fed) — the thread sends StopMove at once and then
streams Move(0, 0, 0): zero velocity whatever became of the StopMove. The thread checks its
deadlines every 1/`watch_hz` (5 ms) and needs no event loop, so a stalled or dead service cannot
stretch a skill. Damping (the e-stop) sends Damp and then nothing; a lowered robot (StandDown
after a lost controller) gets nothing either, until a new controller has it stood up.

States: `rt/sportmodestate` (pose, rpy, mode) and `rt/lowstate` (battery) are read on the event
loop and forwarded to the controller as one JSON object per sport state (`Go2State`,
link_state.py). Operator calls (StandUp, BalanceStand, RecoveryStand, ...) wait for their reply
(rpc.py) and answer the controller with its code.
"""

from __future__ import annotations

import asyncio
import collections
import json
import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

from robot_driver.go2.dds import DdsNode
from robot_driver.go2.idl import (
    LOWSTATE_TOPIC,
    SPORT_SERVICE,
    SPORTMODESTATE_TOPIC,
    LowState_,
    SportApi,
    SportModeState_,
)
from robot_driver.go2.link_state import state_bytes
from robot_driver.go2.rpc import RpcClient
from robot_driver.go2.settings import Go2Settings
from robot_driver.link.end import StateCallback, WatchdogTrip
from robot_driver.link.frames import (
    Frame,
    FrameError,
    Kind,
    floats_frame,
    json_frame,
    parse_call,
    parse_flag,
    parse_motion,
)
from robot_driver.link.realtime import try_realtime

log = logging.getLogger(__name__)

#: Operator calls a controller may ask for, by name.
CALLS = {
    "StandUp": SportApi.STAND_UP,
    "StandDown": SportApi.STAND_DOWN,
    "BalanceStand": SportApi.BALANCE_STAND,
    "RecoveryStand": SportApi.RECOVERY_STAND,
    "StopMove": SportApi.STOP_MOVE,
    "Damp": SportApi.DAMP,
}
#: Period errors kept for benchmarks.
PERIOD_SAMPLES = 100_000
#: Send times kept for the rate figures (1 s window).
RATE_SAMPLES = 4000
ZERO = (0.0, 0.0, 0.0)


def move_parameter(vx: float, vy: float, vyaw: float) -> str:
    """Move's JSON parameter exactly as the SDK's `SportClient.Move` writes it. The link frames
    carry float32: rounded to 1e-6 so 0.3 is written `0.3`, as the SDK writes it."""
    return json.dumps({"x": _tidy(vx), "y": _tidy(vy), "z": _tidy(vyaw)})


def _tidy(value: float) -> float:
    return round(value, 6) + 0.0  # + 0.0: no "-0.0"


class DdsLink:
    """DDS participant, Move stream thread and latest state of one Go2."""

    def __init__(self, settings: Go2Settings, clock: Callable[[], float] = time.monotonic) -> None:
        self.settings = settings
        self._clock = clock
        self._period = 1.0 / settings.rate_hz
        self._watch = 1.0 / settings.watch_hz
        self._node: DdsNode | None = None
        self._rpc: RpcClient | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._closing = threading.Event()
        self._lock = threading.RLock()
        self._on_trip: Callable[[WatchdogTrip], None] | None = None
        self._on_state: StateCallback | None = None
        # What to send (guarded by _lock): the motion, until when, whether it must be fed.
        self._active: tuple[float, float, float] | None = None
        self._until = 0.0
        self._fed = False
        self._fed_at = 0.0
        self._stop_due = False
        self._damping = False
        self._quiet = False
        self._next_send = 0.0
        self._calls: set[asyncio.Task[None]] = set()
        self.heartbeat_at = -math.inf
        # State.
        self._low: LowState_ | None = None
        self._low_at: float | None = None
        self._state_at: float | None = None
        self.counts: collections.Counter[str] = collections.Counter()
        self.last_trip: str | None = None
        self.period_errors: collections.deque[float] = collections.deque(maxlen=PERIOD_SAMPLES)
        self._send_times: collections.deque[float] = collections.deque(maxlen=RATE_SAMPLES)
        self._recv_times: collections.deque[float] = collections.deque(maxlen=RATE_SAMPLES)

    # lifecycle ---------------------------------------------------------------------------------
    async def open(self, on_trip: Callable[[WatchdogTrip], None], on_state: StateCallback) -> None:
        if self._node is not None:
            return
        loop = self._loop = asyncio.get_running_loop()
        self._on_trip, self._on_state = on_trip, on_state
        node = self._node = DdsNode(self.settings.domain, self.settings.interface)
        try:
            self._rpc = RpcClient(node, SPORT_SERVICE, loop)
            node.reader(SPORTMODESTATE_TOPIC, SportModeState_, self._on_sport, loop, depth=1)
            node.reader(LOWSTATE_TOPIC, LowState_, self._on_lowstate, loop, depth=1)
        except BaseException:
            node.close()
            self._node = None
            raise
        self._next_send = self._clock()
        self._thread = threading.Thread(target=self._stream, name="go2-move-stream", daemon=True)
        self._thread.start()
        log.info(
            "go2 link: DDS domain %d on %s, Move at %.0f Hz",
            self.settings.domain,
            self.settings.interface,
            self.settings.rate_hz,
        )

    async def close(self) -> None:
        """StopMove and a last zero Move, then stop the thread and leave the domain."""
        if self._node is None:
            return
        self.clear_motion()
        self.send_now()
        self._closing.set()
        if self._thread is not None:
            await asyncio.to_thread(self._thread.join)
        node, self._node = self._node, None
        node.close()

    # what to send (loop side) ------------------------------------------------------------------
    def set_motion(self, move: tuple[float, float, float], until: float, fed: bool) -> None:
        clamped = self.settings.limits.clamp_move(*move)
        if clamped != move:
            log.warning("go2 link: Move clamped to its limits: %s -> %s", move, clamped)
        with self._lock:
            self._fed_at = self._clock()
            self._fed, self._until, self._active = fed, until, clamped
            self._stop_due = False
            self._quiet = False

    def clear_motion(self) -> None:
        with self._lock:
            if self._active is not None:
                self._active = None
                self._stop_due = True

    def feed(self) -> None:
        self._fed_at = self._clock()

    def set_damping(self, on: bool) -> None:
        with self._lock:
            was, self._damping = self._damping, on
            if on:
                self._active, self._stop_due = None, False
        if on and not was:
            self._send_api(SportApi.DAMP)
            log.warning("go2 link: e-stop, Damp")

    @property
    def damping(self) -> bool:
        return self._damping

    def count_stale(self) -> int:
        self.counts["stale_commands"] += 1
        return self.counts["stale_commands"]

    def send_now(self) -> None:
        """Send what is selected now (StopMove if due, else the Move), not at the next tick."""
        if self._node is not None:
            with self._lock:
                self._send(self._clock(), scheduled=False)

    def trip(self, trip: WatchdogTrip) -> None:
        with self._lock:
            if self._active is not None:
                self._trip(trip)

    def lower(self) -> None:
        """StandDown, then quiet (a Move to a lying robot could stand it up)."""
        with self._lock:
            self._active, self._stop_due = None, False
            self._quiet = True
        if not self._damping:
            self._send_api(SportApi.STOP_MOVE)
            self._send_api(SportApi.STAND_DOWN)

    async def stand_up(self) -> None:
        """StandUp, then BalanceStand (the gait takes Move only after it), then zero Move."""
        await self.call(SportApi.STAND_UP)
        await asyncio.sleep(self.settings.stand_up_seconds)  # the robot's own stand-up
        await self.call(SportApi.BALANCE_STAND)
        with self._lock:
            self._quiet = False

    async def call(self, api_id: int) -> int:
        """One sport call, waited for: its reply's code (3102 / 3104 when none came)."""
        if self._rpc is None:
            return 3102
        reply = await self._rpc.call(api_id, "{}", self.settings.call_timeout)
        code = int(reply.header.status.code)
        self.counts["calls"] += 1
        if code != 0:
            self.counts["call_errors"] += 1
        return code

    def _send_api(self, api_id: int) -> None:
        if self._rpc is not None:
            self._rpc.send(api_id)

    # the link server's view --------------------------------------------------------------------
    def apply(self, f: Frame, reply: Callable[[bytes], None]) -> None:
        match f.kind:
            case Kind.MOTION:
                values, until, fed = parse_motion(f)
                self.set_motion((values[3], values[4], values[5]), until, fed)
            case Kind.CLEAR:
                self.clear_motion()
            case Kind.DAMPING:
                self.set_damping(parse_flag(f))
            case Kind.FEED:
                self.feed()
            case Kind.SEND_NOW:
                self.send_now()
            case Kind.PERIODS:
                values_ = list(self.period_errors)
                if parse_flag(f):
                    self.period_errors.clear()
                reply(floats_frame(Kind.PERIODS_REPLY, values_))
            case Kind.CALL:
                seq, name = parse_call(f)
                self._start_call(seq, name, reply)
            case _:
                raise FrameError(f"{f.kind.name} is not a Go2 controller frame")

    def _start_call(self, seq: int, name: str, reply: Callable[[bytes], None]) -> None:
        api = CALLS.get(name)
        if api is None:
            reply(json_frame(Kind.CALL_REPLY, {"seq": seq, "code": -1, "error": f"no {name}"}))
            return
        if api is SportApi.DAMP:
            self.set_damping(True)
        elif api is SportApi.STOP_MOVE:
            self.clear_motion()
        loop = asyncio.get_running_loop()

        async def run() -> None:
            code = await self.call(api)
            reply(json_frame(Kind.CALL_REPLY, {"seq": seq, "code": code}))

        task = loop.create_task(run(), name=f"go2-call-{name}")
        self._calls.add(task)
        task.add_done_callback(self._calls.discard)

    def welcome_info(self) -> dict[str, Any]:
        return {
            "domain": self.settings.domain,
            "interface": self.settings.interface,
            "rate_hz": self.settings.rate_hz,
            "matched": 0 if self._rpc is None else self._rpc.matched,
            "limits": self.settings.limits.model_dump(mode="json"),
        }

    def health(self) -> dict[str, Any]:
        now = self._clock()
        rpc = self._rpc
        return {
            "moves_sent": self.counts["moves"],
            "stop_moves_sent": self.counts["stop_moves"],
            "received": self.counts["states"],
            "low_received": self.counts["low_states"],
            "send_rate_hz": _rate(self._send_times, now),
            "receive_rate_hz": _rate(self._recv_times, now),
            "state_age": None if self._state_at is None else now - self._state_at,
            "low_age": None if self._low_at is None else now - self._low_at,
            "watchdog_trips": self.counts["trips"],
            "last_trip": self.last_trip,
            "stale_commands": self.counts["stale_commands"],
            "calls": self.counts["calls"],
            "call_errors": self.counts["call_errors"],
            "send_errors": 0 if rpc is None else rpc.send_errors,
            "reply_errors": 0 if rpc is None else rpc.unanswered_errors,
            "sport_service": bool(rpc is not None and rpc.matched > 0),
            "quiet": self._quiet,
        }

    # state (loop side) -------------------------------------------------------------------------
    def _on_sport(self, sample: SportModeState_) -> None:
        now = self._clock()
        self._state_at = now
        self.counts["states"] += 1
        self._recv_times.append(now)
        if self._on_state is not None:
            self._on_state(state_bytes(sample, self._low, self._low_at, now), now)

    def _on_lowstate(self, sample: LowState_) -> None:
        self._low, self._low_at = sample, self._clock()
        self.counts["low_states"] += 1

    # thread side -------------------------------------------------------------------------------
    def _stream(self) -> None:
        try_realtime(self.settings.link_rt_priority)
        while not self._closing.is_set():
            now = self._clock()
            with self._lock:
                self._check(now)
                if now >= self._next_send:
                    self.period_errors.append(now - self._next_send)
                    self._send(now, scheduled=True)
                wait = min(self._next_send, now + self._watch) - self._clock()
            if wait > 0:
                self._closing.wait(wait)

    def _check(self, now: float) -> None:
        """End the motion at its deadline, or cut it short on a trip (with the lock held)."""
        if self._active is None:
            return
        if now >= self._until:
            self._active, self._stop_due = None, True
            self._send(now, scheduled=False)
            return
        state_age = None if self._state_at is None else now - self._state_at
        trip: WatchdogTrip | None = None
        if now - self.heartbeat_at > self.settings.heartbeat_timeout:
            trip = WatchdogTrip.HEARTBEAT_LOST
        elif state_age is None or state_age > self.settings.state_timeout:
            trip = WatchdogTrip.STATE_SILENT
        elif self._fed and now - self._fed_at > self.settings.feed_timeout:
            trip = WatchdogTrip.NOT_FED
        if trip is not None:
            self._trip(trip)
            self._send(now, scheduled=False)

    def _trip(self, trip: WatchdogTrip) -> None:
        self._active, self._stop_due = None, True
        self.counts["trips"] += 1
        self.last_trip = trip.value
        log.warning("go2 watchdog: %s; StopMove, zero Move", trip.value)
        loop, callback = self._loop, self._on_trip
        if loop is not None and callback is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(callback, trip)
            except RuntimeError:
                log.debug("go2 link: loop closed before the trip could be reported")

    def _send(self, now: float, scheduled: bool) -> None:
        """StopMove if one is due, then the Move (zeros when idle); nothing while damping or
        lowered (with the lock held). A scheduled send moves the schedule on."""
        rpc = self._rpc
        if scheduled:
            self._next_send += self._period
            if now - self._next_send > 5 * self._period:  # far behind: resynchronise
                self._next_send = now + self._period
        if rpc is None or self._damping or self._quiet:
            return
        if self._stop_due:
            self._stop_due = False
            rpc.send(SportApi.STOP_MOVE)
            self.counts["stop_moves"] += 1
        move = self._active or ZERO
        if rpc.send(SportApi.MOVE, move_parameter(*move), noreply=True):
            self.counts["moves"] += 1
            self._send_times.append(now)


def _rate(times: collections.deque[float], now: float) -> float:
    recent = [t for t in tuple(times) if now - t <= 1.0]
    return float(len(recent))
