"""`GET /api/episodes/{id}/chase`: a third-person picture of a live sim episode (JPEG).

The sim renders on its own worker thread (`SimRobot.render("chase")`) and the JPEG is encoded
in a thread, so the event loop never waits on either. Renders are rate-limited per episode:
within `1 / max_fps` seconds of the last render every viewer gets the cached picture, and
viewers that ask while a render runs share it, so many dashboards cost the sim at most
`max_fps` renders a second. The cache of an episode is dropped once it no longer runs here.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt
from fastapi import APIRouter, Depends, Path, Request, Response

from robot_driver.errors import RobotError
from server.api.deps import services
from server.api.services import Services
from server.db import repository as repo
from server.db.frames import encode_jpeg
from server.errors import ConflictError, NotFoundError
from server.schemas import ErrorBody

DEFAULT_MAX_FPS = 2.0  # a chase render costs the sim thread 40-120 ms (llvmpipe)
CHASE_JPEG_QUALITY = 80

router = APIRouter(prefix="/api/episodes", tags=["episodes"])
EpisodeId = Annotated[str, Path(min_length=1, max_length=64, description="Episode id.")]
Svc = Annotated[Services, Depends(services)]


@runtime_checkable
class ChaseRenderer(Protocol):
    """A robot that can draw itself from behind (the sim)."""

    async def render(self, view: Any) -> npt.NDArray[np.uint8]: ...


@dataclass(frozen=True, slots=True)
class Shot:
    jpeg: bytes
    rendered_at: float  # time.monotonic()
    rendered_ts: float  # time.time()


class ChaseCameras:
    """Per-episode cache and single-flight renders of the chase view."""

    def __init__(self, max_fps: float = DEFAULT_MAX_FPS) -> None:
        self.min_interval_s = 1.0 / max_fps
        self.renders = 0
        self._shots: dict[str, Shot] = {}
        self._rendering: dict[str, asyncio.Future[Shot]] = {}

    async def shot(self, episode_id: str, robot: ChaseRenderer) -> Shot:
        """The cached picture while fresh, else the render in progress, else a new one."""
        cached = self._shots.get(episode_id)
        if cached is not None and time.monotonic() - cached.rendered_at < self.min_interval_s:
            return cached
        pending = self._rendering.get(episode_id)
        if pending is None:
            pending = asyncio.ensure_future(self._render(episode_id, robot))
            self._rendering[episode_id] = pending
            pending.add_done_callback(lambda done: self._finished(episode_id, done))
        # A viewer that goes away does not cancel the render the others wait on.
        return await asyncio.shield(pending)

    async def _render(self, episode_id: str, robot: ChaseRenderer) -> Shot:
        rgb = await robot.render("chase")
        jpeg = await asyncio.to_thread(encode_jpeg, rgb, CHASE_JPEG_QUALITY)
        self.renders += 1
        shot = Shot(jpeg, time.monotonic(), time.time())
        self._shots[episode_id] = shot
        return shot

    def _finished(self, episode_id: str, done: asyncio.Future[Shot]) -> None:
        if self._rendering.get(episode_id) is done:
            del self._rendering[episode_id]
        if not done.cancelled():
            done.exception()  # retrieved here, so an unawaited failure is never logged twice

    def forget_ended(self, running: Callable[[str], bool]) -> None:
        """Drop the pictures of episodes that no longer run."""
        for episode_id in [e for e in self._shots if not running(e)]:
            del self._shots[episode_id]


def cameras(request: Request) -> ChaseCameras:
    """The app's chase cache, made on first use."""
    state = request.app.state
    if getattr(state, "chase", None) is None:
        state.chase = ChaseCameras()
    result: ChaseCameras = state.chase
    return result


@router.get(
    "/{episode_id}/chase",
    response_class=Response,
    responses={
        200: {"content": {"image/jpeg": {}}, "description": "The chase view now (JPEG)."},
        404: {
            "model": ErrorBody,
            "description": "Unknown episode, or its backend has no chase view.",
        },
        409: {
            "model": ErrorBody,
            "description": "The episode is not running here, or its sim is not rendering (yet).",
        },
    },
    summary="Chase camera of a live sim episode (rate-limited, cached)",
)
async def chase(
    episode_id: EpisodeId, svc: Svc, chase_cameras: Annotated[ChaseCameras, Depends(cameras)]
) -> Response:
    chase_cameras.forget_ended(lambda e: svc.manager.runner(e) is not None)
    runner = svc.manager.runner(episode_id)
    if runner is None:
        async with svc.sessions() as session:
            episode = await repo.get_episode(session, episode_id)
        if episode is None:
            raise NotFoundError(f"no episode {episode_id!r}")
        raise ConflictError(
            f"episode {episode_id} is {episode.state}: the chase camera exists only while a "
            "sim episode runs"
        )
    robot = runner.robot
    if not isinstance(robot, ChaseRenderer):
        raise NotFoundError(f"the {runner.config.backend} backend has no chase camera")
    try:
        shot = await chase_cameras.shot(episode_id, robot)
    except RobotError as exc:
        raise ConflictError(f"the sim of episode {episode_id} is not rendering: {exc}") from exc
    age = max(0.0, time.monotonic() - shot.rendered_at)
    return Response(
        shot.jpeg,
        media_type="image/jpeg",
        headers={"Cache-Control": "no-store", "X-Frame-Age-Ms": str(round(age * 1000))},
    )
