"""REST for episodes: create, list, get (with steps), control, step detail and step frames.

Reads are open (the server binds to loopback by default); anything that creates or controls an
episode needs the Bearer token.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Path, Query, Response
from fastapi.responses import JSONResponse
from fastapi.types import DecoratedCallable

from server.api.deps import require_token, services
from server.api.services import Services
from server.db import repository as repo
from server.db.models import Episode
from server.errors import NotFoundError
from server.runner.inflight import EpisodeNow, in_flight
from server.runner.operator import OperatorChoice
from server.schemas import (
    EpisodeCreate,
    EpisodeDetail,
    EpisodeList,
    EpisodeOut,
    ErrorBody,
    OperatorDecision,
    OverrideToggle,
    StepDetail,
)
from server.state import EpisodeState

router = APIRouter(prefix="/api/episodes", tags=["episodes"])

EpisodeId = Annotated[str, Path(min_length=1, max_length=64, description="Episode id.")]
StepIndex = Annotated[int, Path(ge=0, le=1_000_000, description="Step number, from 0.")]
Svc = Annotated[Services, Depends(services)]

AUTH: dict[int | str, dict[str, Any]] = {401: {"model": ErrorBody, "description": "No token."}}
NOT_FOUND: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorBody, "description": "Unknown id."}
}
CONFLICT: dict[int | str, dict[str, Any]] = {
    409: {"model": ErrorBody, "description": "Robot busy, or not in a state that allows it."}
}
BAD_BODY: dict[int | str, dict[str, Any]] = {
    400: {"model": ErrorBody, "description": "The body is not JSON."}
}
CONTROL = {**AUTH, **NOT_FOUND, **CONFLICT}


def episode_out(svc: Services, episode: Episode) -> dict[str, Any]:
    """The stored episode, overlaid with what its live runner knows (if it runs here)."""
    out = EpisodeOut.model_validate(episode)
    runner = svc.manager.runner(episode.id)
    if runner is not None:
        out.live = True
        out.pause_requested = runner.pause_requested
        out.pending = runner.pending
        out.override = runner.override
        if not EpisodeState(episode.state).terminal:
            out.state = runner.state.value
    return out.model_dump(mode="json")


async def load_detail(svc: Services, episode_id: str, since: int | None = None) -> dict[str, Any]:
    """The episode with its steps (only those after step `since` when given)."""
    async with svc.sessions() as session:
        episode = await repo.get_episode(session, episode_id, with_steps=True)
        if episode is None:
            raise NotFoundError(f"no episode {episode_id!r}")
        steps = [s for s in episode.steps if since is None or s.index > since]
        detail = EpisodeDetail.of(episode, steps).model_dump(mode="json")
    detail.update(episode_out(svc, episode))
    return detail


@router.post(
    "",
    status_code=201,
    response_model=EpisodeOut,
    dependencies=[Depends(require_token)],
    responses={**AUTH, **CONFLICT, **BAD_BODY},
    summary="Create and start an episode",
)
async def create_episode(body: EpisodeCreate, svc: Svc) -> JSONResponse:
    episode = await svc.manager.create(body)
    return JSONResponse(
        episode_out(svc, episode),
        status_code=201,
        headers={"Location": f"/api/episodes/{episode.id}"},
    )


@router.get("", response_model=EpisodeList, summary="List episodes, newest first")
async def list_episodes(
    svc: Svc,
    state: Annotated[EpisodeState | None, Query()] = None,
    method: Annotated[str | None, Query(max_length=32)] = None,
    course: Annotated[str | None, Query(max_length=64)] = None,
    backend: Annotated[str | None, Query(max_length=32, description="The robot's kind.")] = None,
    robot: Annotated[str | None, Query(max_length=32, description="The robot's name.")] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=1_000_000)] = 0,
) -> dict[str, Any]:
    async with svc.sessions() as session:
        rows = await repo.list_episodes(
            session,
            state=state.value if state else None,
            method=method,
            course=course,
            backend=backend,
            robot=robot,
            limit=limit,
            offset=offset,
        )
    return {"episodes": [episode_out(svc, e) for e in rows], "limit": limit, "offset": offset}


@router.get(
    "/{episode_id}",
    response_model=EpisodeNow,
    responses=NOT_FOUND,
    summary="One episode with its steps and the step in flight",
)
async def get_episode(
    episode_id: EpisodeId,
    svc: Svc,
    since: Annotated[
        int | None,
        Query(ge=-1, le=1_000_000, description="Only the steps after this one (-1: all)."),
    ] = None,
) -> dict[str, Any]:
    runner = svc.manager.runner(episode_id)
    current = in_flight(runner) if runner is not None else None
    detail = await load_detail(svc, episode_id, since)
    recorded = current is not None and current.step < detail["step_count"]
    detail["current"] = None if current is None or recorded else current.model_dump(mode="json")
    return detail


async def _after_control(svc: Services, episode_id: str) -> dict[str, Any]:
    async with svc.sessions() as session:
        episode = await repo.get_episode(session, episode_id)
    if episode is None:
        raise NotFoundError(f"no episode {episode_id!r}")
    return episode_out(svc, episode)


def control_route(
    action: str, summary: str, *, with_body: bool = False
) -> Callable[[DecoratedCallable], DecoratedCallable]:
    """`POST /api/episodes/{episode_id}/<action>`: token required, answers the episode as it is
    afterwards; every control shares the same responses (plus 400 when it takes a body)."""
    return router.post(
        f"/{{episode_id}}/{action}",
        response_model=EpisodeOut,
        dependencies=[Depends(require_token)],
        responses={**CONTROL, **BAD_BODY} if with_body else CONTROL,
        summary=summary,
    )


@control_route("stop", "Stop: the robot stands still at once; the episode ends as stopped")
async def stop_episode(episode_id: EpisodeId, svc: Svc) -> dict[str, Any]:
    await svc.manager.stop(episode_id)
    return await _after_control(svc, episode_id)


@control_route("estop", "Emergency stop (damping on a real Go1); the episode ends as stopped")
async def estop_episode(episode_id: EpisodeId, svc: Svc) -> dict[str, Any]:
    await svc.manager.stop(episode_id, estop=True)
    return await _after_control(svc, episode_id)


@control_route("pause", "Pause before the next step (the current skill finishes)")
async def pause_episode(episode_id: EpisodeId, svc: Svc) -> dict[str, Any]:
    await svc.manager.pause(episode_id)
    return await _after_control(svc, episode_id)


@control_route("resume", "Resume a paused episode")
async def resume_episode(episode_id: EpisodeId, svc: Svc) -> dict[str, Any]:
    await svc.manager.resume(episode_id)
    return await _after_control(svc, episode_id)


@control_route(
    "success", "Mark the goal reached (real robot): the robot stops, the episode succeeds"
)
async def succeed_episode(episode_id: EpisodeId, svc: Svc) -> dict[str, Any]:
    await svc.manager.mark_success(episode_id)
    return await _after_control(svc, episode_id)


@control_route(
    "override", "Turn override mode on or off (operator approves each skill)", with_body=True
)
async def toggle_override(episode_id: EpisodeId, body: OverrideToggle, svc: Svc) -> dict[str, Any]:
    await svc.manager.set_override(episode_id, body.enabled)
    return await _after_control(svc, episode_id)


@control_route(
    "decision", "Override mode: approve, replace or skip the proposed skill", with_body=True
)
async def decide(episode_id: EpisodeId, body: OperatorDecision, svc: Svc) -> dict[str, Any]:
    await svc.manager.choose(
        episode_id, OperatorChoice(body.action, skill=body.skill, magnitude=body.magnitude)
    )
    return await _after_control(svc, episode_id)


@router.get(
    "/{episode_id}/steps/{index}",
    response_model=StepDetail,
    responses=NOT_FOUND,
    summary="One step with the model's full replies",
)
async def get_step(episode_id: EpisodeId, index: StepIndex, svc: Svc) -> dict[str, Any]:
    async with svc.sessions() as session:
        step = await repo.get_step(session, episode_id, index)
        if step is None:
            raise NotFoundError(f"episode {episode_id!r} has no step {index}")
        return StepDetail.of_full(step).model_dump(mode="json")


@router.get(
    "/{episode_id}/steps/{index}/frame",
    response_class=Response,
    responses={
        200: {"content": {"image/jpeg": {}}, "description": "The decision frame (JPEG)."},
        **NOT_FOUND,
    },
    summary="The camera frame the planner saw at a step",
)
async def get_frame(episode_id: EpisodeId, index: StepIndex, svc: Svc) -> Response:
    async with svc.sessions() as session:
        step = await repo.get_step(session, episode_id, index)
        frame = step.frame if step is not None else None
    if frame is None:
        raise NotFoundError(f"episode {episode_id!r} has no frame for step {index}")
    try:
        data = await svc.manager.frames.read(frame.path)
    except FileNotFoundError as exc:
        raise NotFoundError(f"frame file {frame.sha256} is missing") from exc
    return Response(
        data,
        media_type="image/jpeg",
        headers={"ETag": f'"{frame.sha256}"', "Cache-Control": "public, max-age=31536000"},
    )
