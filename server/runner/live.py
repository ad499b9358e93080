"""Frames for watchers: the decision frame of each step, and live frames while a skill runs.

Live frames come one of two ways: a backend that renders during skills (the sim) is handed
`LiveFrames.offer` as its frame callback; for any other backend the runner polls `observe()`
at `live_fps`. Either way they are encoded in a thread only while someone watches, never
stored, and a frame that arrives while the previous one is still being encoded is dropped. A
failing live frame is logged and the live view pauses until the next skill; it never touches
the episode.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable

from robot_driver.errors import RobotError
from server.backends.spec import RenderedFrame
from server.db.frames import StoredFrame, encode_jpeg
from server.events import EventBus, FrameEvent, PoseEvent
from server.runner.recorder import Recorder, pose_dict
from vlmpc_types import Observation, Pose

log = logging.getLogger(__name__)


class FramePublisher:
    """Publishes one episode's frames and poses on the bus, storing the frames asked for."""

    def __init__(self, bus: EventBus, recorder: Recorder, episode_id: str) -> None:
        self.bus = bus
        self.recorder = recorder
        self.episode_id = episode_id

    @property
    def watched(self) -> bool:
        return self.bus.has_subscribers(self.episode_id)

    def publish_pose(self, pose: Pose, *, live: bool) -> None:
        self.bus.publish(
            PoseEvent(episode_id=self.episode_id, x=pose.x, y=pose.y, yaw=pose.yaw, live=live)
        )

    async def publish(
        self, observation: Observation, *, step: int, live: bool, store: bool
    ) -> StoredFrame | None:
        """Encode and optionally store (one trip to a thread), and publish one frame and the
        pose with it. A stored frame's row is written with its step (`Recorder.record_step`)."""
        watched = self.watched
        if observation.pose is not None:
            self.publish_pose(observation.pose, live=live)
        if not store and not watched:
            return None
        stored: StoredFrame | None = None
        if store:
            jpeg, stored = await self.recorder.frames.save_jpeg(observation.rgb)
        else:
            jpeg = await asyncio.to_thread(encode_jpeg, observation.rgb)
        height, width = observation.rgb.shape[:2]
        if watched:
            self.bus.publish(
                FrameEvent(
                    episode_id=self.episode_id,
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
        return stored


class LiveFrames:
    """The live view of one episode: frames a backend pushes, or a polling task per skill.

    `pushed` is set when the backend will push (then `offer` is its frame callback).
    """

    def __init__(self, frames: FramePublisher, fps: float, *, pushed: bool = False) -> None:
        self.frames = frames
        self.fps = fps
        self.pushed = pushed
        self._task: asyncio.Task[None] | None = None
        self._encoding: asyncio.Future[StoredFrame | None] | None = None
        self._step = 0

    def start(self, step: int, observe: Callable[[], Awaitable[Observation]]) -> None:
        """A skill starts: poll `observe` while it runs, unless the backend pushes frames."""
        self._step = step
        if self.pushed or self.fps <= 0 or self._task is not None:
            return
        self._task = asyncio.create_task(self._poll(observe, 1.0 / self.fps), name="live-frames")

    def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            self._task = None

    def offer(self, frame: RenderedFrame) -> None:
        """A pushed frame (on the event loop): published unless the previous one is still
        being encoded."""
        if frame.pose is not None:
            self.frames.publish_pose(frame.pose, live=True)
        if not self.frames.watched:
            return
        if self._encoding is not None and not self._encoding.done():
            return
        observation = Observation(rgb=frame.rgb, timestamp=time.time())
        self._encoding = asyncio.ensure_future(
            self.frames.publish(observation, step=self._step, live=True, store=False)
        )
        self._encoding.add_done_callback(self._log_failure)

    def _log_failure(self, task: asyncio.Future[StoredFrame | None]) -> None:
        if not task.cancelled() and task.exception() is not None:
            log.warning(
                "episode %s: live frame failed: %s", self.frames.episode_id, task.exception()
            )

    async def _poll(self, observe: Callable[[], Awaitable[Observation]], period: float) -> None:
        loop = asyncio.get_running_loop()
        next_at = loop.time()
        while True:
            next_at += period
            # Pacing the camera, not synchronising: the frame rate is the point.
            await asyncio.sleep(max(0.0, next_at - loop.time()))
            if not self.frames.watched:
                continue
            try:
                observation = await observe()
                await self.frames.publish(observation, step=self._step, live=True, store=False)
            except (RobotError, ValueError) as exc:
                log.warning("episode %s: live frame failed: %s", self.frames.episode_id, exc)
                return
