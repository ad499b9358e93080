"""What can be chosen (backends, courses, methods, models), health and metrics."""

from __future__ import annotations

import asyncio
import logging
from importlib.metadata import PackageNotFoundError, version
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Path, Query, Response
from fastapi.responses import JSONResponse
from sqlalchemy import text
from sqlalchemy.engine import make_url
from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.ext.asyncio import AsyncEngine

from server.api.deps import services
from server.api.services import Services
from server.errors import NotFoundError
from server.metrics import CONTENT_TYPE_LATEST
from server.schemas import (
    BackendInfo,
    CourseInfo,
    CourseMap,
    ErrorBody,
    Health,
    MethodInfo,
    ModelInfo,
)

log = logging.getLogger(__name__)
router = APIRouter(tags=["meta"])
HEALTH_TIMEOUT_S = 2.0
LOOKUP_503 = (
    "Reading the courses took over courses.lookup_timeout_s (it goes on; Retry-After says when "
    "to ask again)."
)
Svc = Annotated[Services, Depends(services)]


def _version() -> str:
    try:
        return version("vlmpc")
    except PackageNotFoundError:
        return "0+unknown"


@router.get(
    "/api/backends",
    response_model=list[BackendInfo],
    responses={503: {"model": ErrorBody, "description": LOOKUP_503}},
    summary="Robots: the shipped backends and the robots file's named robots",
)
async def list_backends(svc: Svc) -> list[dict[str, Any]]:
    return await svc.course_work.lookups.run(
        "backends", "listing the backends", lambda: _backends(svc)
    )


def _backends(svc: Services) -> list[dict[str, Any]]:
    return [
        BackendInfo(
            name=e.name,
            kind=e.kind,
            physical=e.physical,
            description=e.description,
            available=e.available(),
            courses=e.courses(),
        ).model_dump()
        for e in svc.backends.entries()
    ]


@router.get(
    "/api/courses",
    response_model=list[CourseInfo],
    responses={503: {"model": ErrorBody, "description": LOOKUP_503}},
    summary="Simulated courses",
)
async def list_courses(svc: Svc) -> list[dict[str, Any]]:
    """Each course with the title and description its course file gives."""
    return await svc.course_work.lookups.run(
        "courses", "listing the courses", lambda: _courses(svc)
    )


def _courses(svc: Services) -> list[dict[str, Any]]:
    """Every backend's course list, read once each (in a lookup thread)."""
    out = []
    for e in svc.backends.entries():
        if e.course_list is None:
            continue
        for info in e.course_list():
            fields = {k: info.get(k) for k in ("setting", "source", "origin")}
            out.append(
                CourseInfo(
                    name=info["name"],
                    backend=e.name,
                    title=str(info.get("title") or info["name"]),
                    description=str(info.get("description") or ""),
                    **fields,
                ).model_dump()
            )
    return out


@router.get(
    "/api/courses/{name}",
    response_model=CourseMap,
    responses={
        404: {
            "model": ErrorBody,
            "description": "Unknown course, or a course folder file that is not a valid course "
            "(the reason names the field and the rule).",
        },
        503: {"model": ErrorBody, "description": LOOKUP_503},
    },
    summary="A course: description, origin, start, goal and obstacle footprints (metres)",
)
async def course_map(
    svc: Svc,
    name: Annotated[str, Path(min_length=1, max_length=64)],
    seed: Annotated[int | None, Query(ge=0, le=2**31 - 1)] = None,
) -> dict[str, Any]:
    return await svc.course_work.lookups.run(
        ("course", name, seed), f"reading course {name!r}", lambda: _course_map(svc, name, seed)
    )


def _course_map(svc: Services, name: str, seed: int | None) -> dict[str, Any]:
    reason = f"no course {name!r}"
    for entry in svc.backends.entries():
        if entry.course_map is None:
            continue
        try:
            return {"name": name, "data": entry.course_map(name, seed)}
        except NotFoundError as exc:  # the sim's says why a folder file is not offered
            reason = exc.reason
    raise NotFoundError(reason)


@router.get("/api/methods", response_model=list[MethodInfo], summary="Planner methods")
async def list_methods(svc: Svc) -> list[dict[str, Any]]:
    default = svc.planners.default_method(svc.settings)
    return [
        MethodInfo(
            name=e.name,
            uses_model=e.uses_model,
            description=e.description,
            default=e.name == default,
        ).model_dump()
        for e in svc.planners.entries()
    ]


@router.get("/api/models", response_model=list[ModelInfo], summary="Configured model specs")
async def list_models(svc: Svc) -> list[dict[str, Any]]:
    specs = list(svc.settings.models.specs)
    default = svc.settings.defaults.model
    if default and default not in specs:
        specs.insert(0, default)
    return [ModelInfo(spec=s, default=s == default).model_dump() for s in specs]


@router.get(
    "/healthz",
    response_model=Health,
    responses={503: {"model": Health, "description": "The database does not answer."}},
    summary="Liveness, database reachability and revision",
)
async def healthz(svc: Svc) -> JSONResponse:
    healthy = await database_answers(svc.engine)
    body = Health(
        status="ok" if healthy else "unhealthy",
        version=_version(),
        database=make_url(svc.settings.resolved_database_url).get_backend_name(),
        revision=svc.revision,
        active_episodes=svc.manager.active_count(),
    ).model_dump()
    return JSONResponse(body, status_code=200 if healthy else 503)


async def database_answers(engine: AsyncEngine) -> bool:
    """`SELECT 1` within HEALTH_TIMEOUT_S: a stopped database makes the service unhealthy."""
    try:
        async with asyncio.timeout(HEALTH_TIMEOUT_S), engine.connect() as conn:
            await conn.execute(text("SELECT 1"))
    except (TimeoutError, OSError, SQLAlchemyError) as exc:
        log.warning("health: the database does not answer: %s", exc)
        return False
    return True


@router.get(
    "/metrics",
    response_class=Response,
    responses={200: {"content": {"text/plain": {}}, "description": "Prometheus text format."}},
    summary="Prometheus metrics",
)
async def metrics(svc: Svc) -> Response:
    return Response(svc.metrics.render(), media_type=CONTENT_TYPE_LATEST)
