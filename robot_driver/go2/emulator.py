"""A Go2 stand-in that speaks the robot's DDS interface on one network interface (loopback).

In one DDS domain (`EMULATOR_DOMAIN` by default, not the robot's 0 nor Unitree's simulator's 1)
on `lo` it serves the sport service (`rt/api/sport/request` -> `rt/api/sport/response`,
emulator_sport.py), publishes `rt/sportmodestate` at `state_hz` and `rt/lowstate` at
`low_hz` (emulator_state.py), and with a camera serves videohub GetImageSample
(emulator_video.py). The body is the Go1 emulator's motion model (`MotionModel`: kinematic by
default, `SimMotion` in a MuJoCo course, see emulator_course.py) driven by the sport service's
command, and battery drain and falls are the Go1 emulator's `EmulatedHealth`.

Everything runs on the event loop: DDS readers hand samples over from Cyclone's listener
thread (dds.py), a timer at `state_hz` steps the body and writes the state samples.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from cyclonedds.pub import DataWriter

from robot_driver.cameras.base import Camera
from robot_driver.go1.emulated_health import EmulatedHealth
from robot_driver.go1.emulator import KinematicModel, Kinematics, MotionModel, state_from
from robot_driver.go2.dds import DdsNode
from robot_driver.go2.emulator_sport import SportService
from robot_driver.go2.emulator_state import low_state, sport_mode_state
from robot_driver.go2.emulator_video import VideoHub
from robot_driver.go2.idl import (
    LOWSTATE_TOPIC,
    SPORT_SERVICE,
    SPORTMODESTATE_TOPIC,
    VIDEO_SERVICE,
    LowState_,
    Request_,
    Response_,
    SportApi,
    SportModeState_,
    request_topic,
    response_topic,
)

log = logging.getLogger(__name__)

#: The emulator's own DDS domain: not the robot's (0) nor Unitree's MuJoCo bridge's (1).
EMULATOR_DOMAIN = 42
#: `rt/sportmodestate` rate. The robot publishes at up to 500 Hz; in Python each sample costs
#: about 0.1 ms to serialise plus the write, so 200 Hz leaves the 2-core machine room for the
#: sim, the service and the driver (docs/go2.md has the figures).
STATE_HZ = 200.0
#: `rt/lowstate` rate (a LowState_ costs about 0.25 ms to serialise).
LOW_HZ = 100.0
#: The course emulator's HTTP port (head stream, referee); the Go1 emulator's is 8090.
EMULATOR_HTTP_PORT = 8091


@dataclass(frozen=True, slots=True)
class ReceivedRequest:
    """A sport request as it arrived: when (loop time), the api id and the JSON parameter."""

    at: float
    api_id: int
    parameter: str
    noreply: bool

    def move(self) -> tuple[float, float, float] | None:
        """(vx, vy, vyaw) of a well-formed Move, else None."""
        if self.api_id != SportApi.MOVE:
            return None
        try:
            args = json.loads(self.parameter)
            return float(args["x"]), float(args["y"]), float(args["z"])
        except (ValueError, TypeError, KeyError):
            return None

    def stops(self) -> bool:
        """A request that stops the body: StopMove, Damp, or a Move of zero velocity."""
        if self.api_id in (SportApi.STOP_MOVE, SportApi.DAMP):
            return True
        return self.move() == (0.0, 0.0, 0.0)


@dataclass
class _Waiter:
    predicate: Callable[[ReceivedRequest], bool]
    future: asyncio.Future[ReceivedRequest]


class Go2Emulator:
    """Serves the Go2's DDS interface in `domain` on `interface`; `async with` runs it."""

    def __init__(
        self,
        domain: int = EMULATOR_DOMAIN,
        interface: str = "lo",
        *,
        state_hz: float = STATE_HZ,
        low_hz: float = LOW_HZ,
        model: MotionModel | None = None,
        health: EmulatedHealth | None = None,
        camera: Camera | None = None,
    ) -> None:
        if state_hz <= 0 or low_hz <= 0:
            raise ValueError("state rates must be positive")
        self.domain, self.interface = domain, interface
        self.state_hz, self.low_hz = state_hz, low_hz
        self.model: MotionModel = model or KinematicModel()
        self.health = health
        self.sport = SportService()
        self.video = VideoHub(camera) if camera is not None else None
        self.body = Kinematics()
        self.counts: dict[str, int] = {}
        self.last_state: SportModeState_ | None = None
        self.last_low: LowState_ | None = None
        #: set after every rt/sportmodestate sample written
        self.state_sent = asyncio.Event()
        self._node: DdsNode | None = None
        self._writers: dict[str, DataWriter[Any]] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._timer: asyncio.TimerHandle | None = None
        self._waiters: list[_Waiter] = []
        self._video_tasks: set[asyncio.Task[None]] = set()
        self._last_step = 0.0
        self._tick = 0
        self._low_every = max(1, round(state_hz / low_hz))

    # lifecycle ---------------------------------------------------------------------------------
    async def start(self) -> None:
        """Join the domain, open the service and state topics, start the state timer."""
        if self._node is not None:
            return
        loop = self._loop = asyncio.get_running_loop()
        node = self._node = DdsNode(self.domain, self.interface)
        try:
            self._writers["state"] = node.writer(SPORTMODESTATE_TOPIC, SportModeState_)
            self._writers["low"] = node.writer(LOWSTATE_TOPIC, LowState_)
            self._writers["sport"] = node.writer(response_topic(SPORT_SERVICE), Response_)
            node.reader(request_topic(SPORT_SERVICE), Request_, self._on_sport, loop)
            if self.video is not None:
                self._writers["video"] = node.writer(response_topic(VIDEO_SERVICE), Response_)
                node.reader(request_topic(VIDEO_SERVICE), Request_, self._on_video, loop)
        except BaseException:
            await self.close()
            raise
        self._last_step = loop.time()
        self._timer = loop.call_at(self._last_step, self._on_tick)
        log.info(
            "go2 emulator in DDS domain %d on %s: rt/sportmodestate %.0f Hz, rt/lowstate %.0f Hz%s",
            self.domain,
            self.interface,
            self.state_hz,
            self.low_hz,
            ", videohub" if self.video is not None else "",
        )

    async def close(self) -> None:
        """Stop the timer and the service, then leave the domain."""
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        for task in list(self._video_tasks):
            task.cancel()
        for task in list(self._video_tasks):
            with contextlib.suppress(asyncio.CancelledError):
                await task
        node, self._node = self._node, None
        self._writers.clear()
        if node is not None:
            node.close()
        for waiter in self._waiters:
            waiter.future.cancel()
        self._waiters.clear()

    async def __aenter__(self) -> Go2Emulator:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    def _count(self, name: str) -> None:
        self.counts[name] = self.counts.get(name, 0) + 1

    # the sport service -------------------------------------------------------------------------
    def _on_sport(self, request: Request_) -> None:
        assert self._loop is not None
        now = self._loop.time()
        api_id = int(request.header.identity.api_id)
        fallen = self.health is not None and self.health.fallen(now)
        reply = self.sport.handle(request, now)
        handled = self.sport.handled[-1]
        self._count(f"sport_{handled.api_id}")
        if fallen and api_id == SportApi.RECOVERY_STAND and handled.code == 0:
            assert self.health is not None
            self.health.fall_after_s = None  # back on its feet; it does not fall again
            log.info("go2 emulator: recovered from the fall")
        if reply is not None and "sport" in self._writers:
            self._writers["sport"].write(reply)
        received = ReceivedRequest(now, api_id, request.parameter, handled.noreply)
        for waiter in list(self._waiters):
            if not waiter.future.done() and waiter.predicate(received):
                waiter.future.set_result(received)
                self._waiters.remove(waiter)

    async def wait_for_request(
        self, predicate: Callable[[ReceivedRequest], bool], within: float
    ) -> ReceivedRequest:
        """The first sport request from now on for which `predicate` is true."""
        assert self._loop is not None
        waiter = _Waiter(predicate, self._loop.create_future())
        self._waiters.append(waiter)
        try:
            return await asyncio.wait_for(waiter.future, within)
        finally:
            if waiter in self._waiters:
                self._waiters.remove(waiter)

    # videohub ----------------------------------------------------------------------------------
    def _on_video(self, request: Request_) -> None:
        task = asyncio.create_task(self._serve_video(request), name="go2-videohub")
        self._video_tasks.add(task)
        task.add_done_callback(self._video_tasks.discard)

    async def _serve_video(self, request: Request_) -> None:
        assert self.video is not None
        reply = await self.video.handle(request)
        self._count("video")
        writer = self._writers.get("video")
        if reply is not None and writer is not None:
            writer.write(reply)

    # the state streams -------------------------------------------------------------------------
    def _on_tick(self) -> None:
        assert self._loop is not None
        now = self._loop.time()
        cmd = self.sport.command(now)
        if self.health is not None:
            self.health.on_command(cmd, now)
        self.body = self.model.step(cmd, now - self._last_step)
        self._last_step = now
        self._tick += 1
        try:
            self._publish(now)
        except Exception:  # a DDS write failed: log it, keep the timer (the robot keeps going)
            log.exception("go2 emulator: state write failed")
            self._count("tx_error")
        interval = 1.0 / self.state_hz
        next_at = self._timer.when() + interval if self._timer else now + interval
        self._timer = self._loop.call_at(max(next_at, now), self._on_tick)

    def _publish(self, now: float) -> None:
        high = state_from(self.body, tick=self._tick)
        if self.health is not None:
            high = self.health.apply(high, now)
        mode, gait = self.sport.reported_mode(now), self.sport.reported_gait(now)
        state = sport_mode_state(high, int(mode), gait)
        self._writers["state"].write(state)
        self.last_state = state
        self._count("tx_state")
        if self._tick % self._low_every == 0:
            low = low_state(high, self._tick)
            self._writers["low"].write(low)
            self.last_low = low
            self._count("tx_low")
        self.state_sent.set()
