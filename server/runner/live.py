"""Frames for watchers: the decision frame of each step, and live frames while a skill runs.

Live frames are taken at `live_fps` only while someone watches (no watcher, no rendering or
encoding), encoded in a thread, and never stored. A failing live frame is logged and the live
view pauses until the next skill; it never touches the episode.
"""

from __future__ import annotations

import asyncio
import logging
from typing import TYPE_CHECKING

from robot_driver.errors import RobotError
from server.db.frames import StoredFrame, encode_jpeg
from server.events import FrameEvent, PoseEvent
from server.runner.recorder import pose_dict
from vlmpc_types import Observation, Pose

if TYPE_CHECKING:
    from server.runner.episode import EpisodeRunner

log = logging.getLogger(__name__)


async def publish_frame(
    runner: EpisodeRunner, observation: Observation, *, step: int, live: bool, store: bool
) -> tuple[StoredFrame | None, int | None]:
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


class LiveFrames:
    """The live-camera task of one runner, started for each skill."""

    def __init__(self, runner: EpisodeRunner) -> None:
        self.runner = runner
        self._task: asyncio.Task[None] | None = None

    def start(self, step: int) -> None:
        fps = self.runner.settings.live_fps
        if fps <= 0 or self._task is not None:
            return
        self._task = asyncio.create_task(self._loop(step, 1.0 / fps), name="live-frames")

    def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            self._task = None

    def publish_pose(self, pose: Pose, *, live: bool) -> None:
        self.runner.bus.publish(
            PoseEvent(episode_id=self.runner.id, x=pose.x, y=pose.y, yaw=pose.yaw, live=live)
        )

    async def _loop(self, step: int, period: float) -> None:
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
                await publish_frame(self.runner, observation, step=step, live=True, store=False)
            except (RobotError, ValueError) as exc:
                log.warning("episode %s: live frame failed: %s", self.runner.id, exc)
                return
