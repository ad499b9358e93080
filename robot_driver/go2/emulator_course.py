"""`Go2CourseEmulator`: the Go2 emulator inside a MuJoCo course, its head camera on videohub.

The course world is the Go1 course emulator's, part for part: a `SimRobot` on the course,
`SimMotion` moving it under the sport service's command (obstacles stop it), a `SimCamera` on
its head and `CourseReferee`. Only the front differs: DDS in a domain on `lo` (`Go2Emulator`)
instead of UDP HighCmd/HighState, and the camera as videohub GetImageSample JPEGs (colour only:
a Go2 has no depth camera at its head). For watching and for evaluation harnesses the same
HTTP server as the Go1's serves the head stream (`/stream.mjpg`) and `GET /referee`, which
says when the toy is reached; that is privileged knowledge of the world, never a planner's.
"""

from __future__ import annotations

import contextlib
import logging

from robot_driver.cameras.mjpeg import MjpegServer
from robot_driver.cameras.sim import DEFAULT_FPS, SimCamera
from robot_driver.go1.emulated_health import EmulatedHealth
from robot_driver.go1.referee import REFEREE_PATH, CourseReferee
from robot_driver.go1.settings import EMULATOR_HEAD_SIZE
from robot_driver.go1.sim_motion import SimMotion
from robot_driver.go2.emulator import (
    EMULATOR_DOMAIN,
    EMULATOR_HTTP_PORT,
    LOW_HZ,
    STATE_HZ,
    Go2Emulator,
)
from robot_driver.sim import SimRobot, robot_model

log = logging.getLogger(__name__)


class Go2CourseEmulator:
    """A Go2 on `course` in DDS `domain` on `interface`, HTTP on (host, http_port); 0: any."""

    def __init__(
        self,
        course: str,
        seed: int = 0,
        *,
        randomize: bool = True,
        domain: int = EMULATOR_DOMAIN,
        interface: str = "lo",
        host: str = "127.0.0.1",
        http_port: int = EMULATOR_HTTP_PORT,
        state_hz: float = STATE_HZ,
        low_hz: float = LOW_HZ,
        fps: float = DEFAULT_FPS,
        head_size: tuple[int, int] = EMULATOR_HEAD_SIZE,
        health: EmulatedHealth | None = None,
    ) -> None:
        # The Go2's walk steps onto curbs and planks: its course world walks with its gait.
        self.sim = SimRobot(
            course, seed, randomize=randomize, head_size=head_size, body=robot_model.GO2
        )
        self.motion = SimMotion(self.sim)
        self.camera = SimCamera(self.sim, fps=fps, depth=False)
        self.http = MjpegServer(self.camera, host, http_port)
        self.referee = CourseReferee(self.sim, self.motion)
        self.http.routes[REFEREE_PATH] = self.referee.route
        self.emulator = Go2Emulator(
            domain,
            interface,
            state_hz=state_hz,
            low_hz=low_hz,
            model=self.motion,
            health=health,
            camera=self.camera,
        )
        self._stack: contextlib.AsyncExitStack | None = None

    @property
    def base_url(self) -> str:
        return f"http://{self.http.host}:{self.http.port}"

    @property
    def referee_url(self) -> str:
        """`GET` it for the verdict: reached, when, distance to the toy (evaluation only)."""
        return self.base_url + REFEREE_PATH.decode()

    @property
    def stream_url(self) -> str:
        """The head camera as MJPEG, for a person watching (the robot path uses videohub)."""
        return self.http.url

    async def start(self) -> None:
        """Build the course, start camera, motion, referee, HTTP and DDS; undone on failure."""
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
            "go2 emulator in course %s (seed %d): DDS domain %d on %s, referee %s",
            self.sim.course.name,
            self.sim.seed,
            self.emulator.domain,
            self.emulator.interface,
            self.referee_url,
        )

    async def close(self) -> None:
        """Leave DDS first (no more states or replies), then HTTP, referee, motion, sim."""
        stack, self._stack = self._stack, None
        if stack is not None:
            await stack.aclose()

    async def __aenter__(self) -> Go2CourseEmulator:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()
