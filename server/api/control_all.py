"""`POST /api/stop-all`: every episode running here stops at once (the dashboard's STOP when
no single episode is in view). Needs the token, like every control."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Request
from pydantic import BaseModel

from server.api.deps import require_token, services
from server.api.episodes import AUTH, episode_out
from server.api.services import Services
from server.db import repository as repo
from server.schemas import EpisodeOut

router = APIRouter(prefix="/api", tags=["episodes"])
Svc = Annotated[Services, Depends(services)]


class StoppedAll(BaseModel):
    stopped: list[EpisodeOut]


@router.post(
    "/stop-all",
    response_model=StoppedAll,
    dependencies=[Depends(require_token)],
    responses=AUTH,
    summary="Stop every running episode (robots still at once); the episodes it stopped",
)
async def stop_all(request: Request, svc: Svc) -> dict[str, Any]:
    # the episodes stop-first told (`server.api.stopfirst`) may have ended by now
    first = getattr(request.state, "halted_first", [])
    ids = list(dict.fromkeys([*first, *await svc.manager.stop_all()]))
    stopped = []
    async with svc.sessions() as session:
        for episode_id in ids:
            episode = await repo.get_episode(session, episode_id)
            if episode is not None:
                stopped.append(episode_out(svc, episode))
    return {"stopped": stopped}
