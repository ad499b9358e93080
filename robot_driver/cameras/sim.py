"""The sim's head camera behind the Camera seam: renders of a connected `SimRobot` at `fps`.

Why it exists next to `SimRobot.observe()`: a camera stream is pushed, not pulled. The Go1
emulator serves this camera over MJPEG (`MjpegServer` takes any `Camera`), so the real-robot
path — `Go1Robot` with an `OpenCVCamera` on the stream — sees the course; anything else that
wants live head frames with the latest-frame and max-age rules (a dashboard, a recorder) can
use it directly, with depth and intrinsics that the JPEG stream cannot carry.

Renders run on the robot's own worker thread (its GL context lives there), interleaved with
physics; this class only paces them from the event loop. A render that fails (the robot was
closed) ends the stream with an error event, like an unplugged camera.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from typing import TYPE_CHECKING

from robot_driver.cameras.base import Camera
from robot_driver.errors import CameraError, RobotError

if TYPE_CHECKING:
    from robot_driver.sim import SimRobot

log = logging.getLogger(__name__)

#: Default frame rate: a CPU renderer takes tens of ms per head frame, shared with physics.
DEFAULT_FPS = 10.0


class SimCamera(Camera):
    """Head frames of `robot` (connected before `start()`), RGB and optionally depth."""

    def __init__(self, robot: SimRobot, fps: float = DEFAULT_FPS, depth: bool = False) -> None:
        super().__init__()
        if fps <= 0:
            raise ValueError("fps must be positive")
        self.robot, self.fps, self.with_depth = robot, fps, depth
        self.name = f"sim:{robot.course.name}"
        self._task: asyncio.Task[None] | None = None

    async def start(self) -> None:
        """Render and publish the first frame (CameraError if the robot cannot), then stream."""
        if self._task is not None:
            return
        await self._capture()
        self._task = asyncio.create_task(self._pump(), name=f"camera-{self.name}")

    async def close(self) -> None:
        task, self._task = self._task, None
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task

    async def _capture(self) -> None:
        try:
            rgb, depth, intrinsics = await self.robot.head(self.with_depth)
        except (RobotError, RuntimeError) as exc:
            raise CameraError(f"{self.name}: cannot render: {exc}") from exc
        self._publish(rgb, depth, intrinsics)

    async def _pump(self) -> None:
        loop = asyncio.get_running_loop()
        period = 1.0 / self.fps
        next_at = loop.time() + period
        while True:
            # Pacing a producer to its frame rate, as a camera's shutter does.
            await asyncio.sleep(max(0.0, next_at - loop.time()))
            try:
                await self._capture()
            except CameraError as exc:
                self._fail(CameraError(f"{self.name}: lost: {exc.__cause__ or exc}"))
                return
            next_at = max(next_at + period, loop.time())
