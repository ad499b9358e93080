"""Frames for watchers: the decision frame of each step, and live frames while a skill runs.

Live frames come one of two ways: a backend that renders during skills (the sim) pushes them
into a `LiveSink`; for any other backend the runner polls `observe()` at `live_fps`. Either
way they are encoded in a thread only while someone watches, never stored, and a frame that
arrives while the previous one is still being encoded is dropped. A failing live frame is
logged and the live view pauses until the next skill; it never touches the episode.
"""

from __future__ import annotations

import asyncio
import logging
import time
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from robot_driver.errors import RobotError
from server.db.frames import StoredFrame, encode_jpeg
from server.events import FrameEvent, PoseEvent
from server.runner.recorder import pose_dict
from vlmpc_types import Observation, Pose

if TYPE_CHECKING:
    from server.runner.episode import EpisodeRunner

log = logging.getLogger(__name__)
FramePublished = tuple[StoredFrame | None, int | None]


async def publish_frame(
    runner: EpisodeRunner, observation: Observation, *, step: int, live: bool, store: bool
) -> FramePublished:
    """Encode (in a thread), optionally store, and publish one frame and the pose with it."""
    watched = runner.bus.has_subscribers(runner.id)
    if observation.pose is not None:
        runner.live.publish_pose(observation.pose, live=live)
    if not store and not watched:
        return None, None
    jpeg = await asyncio.to_thread(encode_jpeg, observation.rgb)
    height, width = observation.rgb.shape[:2]
    stored, frame_id = (
        await runner.recorder.store_frame(jpeg, width, height) if store else (None, None)
    )
    if watched:
        runner.bus.publish(
            FrameEvent(
                episode_id=runner.id,
                step=step,
                live=live,
                width=int(width),
                height=int(height),
                size=len(jpeg),
                sha256=stored.sha256 if stored else None,
                pose=pose_dict(observation.pose),
                jpeg=jpeg,
            )
        )
    return stored, frame_id


class LiveSink:
    """Where a backend that renders during skills pushes its live frames.

    Created with the robot (the backend factory sets `pushed` when it will push), attached to
    the runner when the episode starts.
    """

    def __init__(self) -> None:
        self.pushed = False
        self.fps = 0.0
        self._runner: EpisodeRunner | None = None

    def attach(self, runner: EpisodeRunner) -> None:
        self._runner = runner

    def emit(self, rgb: npt.NDArray[np.uint8], pose: Pose | None) -> None:
        """Called on the event loop by the backend with each live frame."""
        if self._runner is not None:
            self._runner.live.offer(rgb, pose)


class LiveFrames:
    """The live view of one runner: pushed frames, or a polling task during each skill."""

    def __init__(self, runner: EpisodeRunner) -> None:
        self.runner = runner
        self._task: asyncio.Task[None] | None = None
        self._encoding: asyncio.Future[FramePublished] | None = None
        self._step = 0
        self.pushed = False

    def start(self, step: int) -> None:
        self._step = step
        fps = self.runner.settings.live_fps
        if self.pushed or fps <= 0 or self._task is not None:
            return
        self._task = asyncio.create_task(self._poll(1.0 / fps), name="live-frames")

    def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            self._task = None

    def publish_pose(self, pose: Pose, *, live: bool) -> None:
        self.runner.bus.publish(
            PoseEvent(episode_id=self.runner.id, x=pose.x, y=pose.y, yaw=pose.yaw, live=live)
        )

    def offer(self, rgb: npt.NDArray[np.uint8], pose: Pose | None) -> None:
        """A pushed frame: published unless the previous one is still being encoded."""
        if pose is not None:
            self.publish_pose(pose, live=True)
        if not self.runner.bus.has_subscribers(self.runner.id):
            return
        if self._encoding is not None and not self._encoding.done():
            return
        observation = Observation(rgb=rgb, timestamp=time.time())
        self._encoding = asyncio.ensure_future(
            publish_frame(self.runner, observation, step=self._step, live=True, store=False)
        )
        self._encoding.add_done_callback(self._log_failure)

    def _log_failure(self, task: asyncio.Future[FramePublished]) -> None:
        if not task.cancelled() and task.exception() is not None:
            log.warning("episode %s: live frame failed: %s", self.runner.id, task.exception())

    async def _poll(self, period: float) -> None:
        loop = asyncio.get_running_loop()
        next_at = loop.time()
        while True:
            next_at += period
            # Pacing the camera, not synchronising: the frame rate is the point.
            await asyncio.sleep(max(0.0, next_at - loop.time()))
            if not self.runner.bus.has_subscribers(self.runner.id):
                continue
            try:
                observation = await self.runner.robot.observe()
                await publish_frame(
                    self.runner, observation, step=self._step, live=True, store=False
                )
            except (RobotError, ValueError) as exc:
                log.warning("episode %s: live frame failed: %s", self.runner.id, exc)
                return
