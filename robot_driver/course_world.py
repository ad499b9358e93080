"""`CourseWorld`: what every course emulator runs beside its robot protocol.

A `SimRobot` on a course, `SimMotion` moving it under the protocol's commands (obstacles stop
it), a `SimCamera` on its head, the `CourseReferee` and one HTTP server for the head stream and
`GET /referee`. A subclass adds the protocol as `emulator` (the Go1's UDP HighCmd/HighState,
the Go2's DDS sport service) and says what it serves in `describe`; starting and stopping, in
that order and undone in reverse, are the same for all.
"""

from __future__ import annotations

import abc
import contextlib
import logging
from contextlib import AbstractAsyncContextManager
from typing import Any, Generic, Self, TypeVar

from robot_driver.cameras.mjpeg import MjpegServer
from robot_driver.cameras.sim import SimCamera
from robot_driver.go1.referee import REFEREE_PATH, CourseReferee
from robot_driver.go1.sim_motion import SimMotion
from robot_driver.sim import SimRobot

log = logging.getLogger(__name__)

#: the robot protocol a course world serves
ServedProtocol = TypeVar("ServedProtocol", bound=AbstractAsyncContextManager[Any])


class CourseWorld(abc.ABC, Generic[ServedProtocol]):
    """`sim` with its motion, camera (`fps`, `depth`), referee and HTTP on (host, http_port)."""

    #: the robot protocol, served from `motion` (the subclass builds it)
    emulator: ServedProtocol

    def __init__(
        self, sim: SimRobot, *, fps: float, depth: bool, host: str, http_port: int
    ) -> None:
        self.sim = sim
        self.motion = SimMotion(sim)
        self.camera = SimCamera(sim, fps=fps, depth=depth)
        self.http = MjpegServer(self.camera, host, http_port)
        self.referee = CourseReferee(sim, self.motion)
        self.http.routes[REFEREE_PATH] = self.referee.route
        self._stack: contextlib.AsyncExitStack | None = None

    @property
    def base_url(self) -> str:
        """The HTTP root: the head stream and `/referee` (and, for a depth camera, more)."""
        return f"http://{self.http.host}:{self.http.port}"

    @property
    def referee_url(self) -> str:
        """`GET` it for the verdict: reached, when, distance to the toy (evaluation only)."""
        return self.base_url + REFEREE_PATH.decode()

    @property
    def stream_url(self) -> str:
        """The head camera as MJPEG."""
        return self.http.url

    @abc.abstractmethod
    def describe(self) -> str:
        """Where the protocol is served, for the log line once started."""

    async def start(self) -> None:
        """Build the course, start camera, motion, referee, HTTP and the protocol; undone on
        failure."""
        if self._stack is not None:
            return
        async with contextlib.AsyncExitStack() as stack:
            await self.sim.connect()
            stack.push_async_callback(self.sim.close)
            # The first head render compiles shaders (up to seconds): before motion starts.
            await stack.enter_async_context(self.camera)
            await stack.enter_async_context(self.motion)
            await self.referee.start()
            stack.push_async_callback(self.referee.close)
            await self.http.start()
            stack.push_async_callback(self.http.close)
            await stack.enter_async_context(self.emulator)
            self._stack = stack.pop_all()
        log.info(
            "%s in course %s (seed %d): %s",
            type(self).__name__,
            self.sim.course.name,
            self.sim.seed,
            self.describe(),
        )

    async def close(self) -> None:
        """Stop the protocol first (no more states or replies), then HTTP, referee, motion,
        camera and sim."""
        stack, self._stack = self._stack, None
        if stack is not None:
            await stack.aclose()

    async def __aenter__(self) -> Self:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()
