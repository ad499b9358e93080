"""Course files over REST: an overhead map picture, uploads into the course folder, and
deleting an uploaded course again.

`GET /api/courses` and `GET /api/courses/{name}` (the list and the map data) live in
`server.api.meta`. Only names from the catalog are ever opened (`server.courses`): no request
can name a path.
"""

from __future__ import annotations

import asyncio
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Path, Query, Request, Response

from robot_driver.sim.course import CourseFile
from server.api.deps import require_token, services
from server.api.services import Services
from server.courses import CourseCatalog, CourseEntry
from server.coursework.renders import course_digest
from server.errors import BadRequestError, PayloadTooLargeError
from server.schemas import CourseInfo, ErrorBody
from server.settings import Settings

router = APIRouter(tags=["meta"])
Svc = Annotated[Services, Depends(services)]


@router.get(
    "/api/courses/{name}/map.png",
    response_class=Response,
    responses={
        200: {"content": {"image/png": {}}, "description": "The overhead map."},
        404: {"model": ErrorBody, "description": "Unknown course."},
        500: {"model": ErrorBody, "description": "The render failed (the reason says how)."},
        503: {
            "model": ErrorBody,
            "description": "Every renderer for a course of this size is busy (Retry-After).",
        },
        504: {
            "model": ErrorBody,
            "description": "The render ran over courses.render_timeout_s and was stopped.",
        },
    },
    summary="A course's overhead map (start arrow, toy with its success ring, obstacles)",
)
async def course_map_png(
    svc: Svc,
    name: Annotated[str, Path(min_length=1, max_length=64)],
    seed: Annotated[int | None, Query(ge=0, le=2**31 - 1)] = None,
    width: Annotated[int, Query(ge=64, le=1280)] = 480,
) -> Response:
    """Rendered in a worker process (server.coursework.renders), cached by content."""

    def find() -> tuple[CourseFile, str]:
        entry = CourseCatalog.from_settings(svc.settings).get(name)
        return entry.spec, course_digest(entry.spec)

    work = svc.course_work
    spec, digest = await work.lookups.run(("map", name), f"reading course {name!r}", find)
    png = await work.maps.png(spec, digest, seed, width)
    return Response(png, media_type="image/png", headers={"Cache-Control": "no-cache"})


@router.post(
    "/api/courses",
    status_code=201,
    response_model=CourseInfo,
    dependencies=[Depends(require_token)],
    responses={
        401: {"model": ErrorBody, "description": "No token."},
        409: {"model": ErrorBody, "description": "A course of that name exists."},
        413: {"model": ErrorBody, "description": "The file is over the size limit."},
        422: {"description": "Not a valid course file; the field at fault is named."},
    },
    openapi_extra={
        "requestBody": {
            "required": True,
            "description": "A course file: TOML text as docs/courses.md describes, sent as "
            "application/toml or text/plain (the text is checked, not the type).",
            "content": {
                "application/toml": {"schema": {"type": "string", "minLength": 1}},
                "text/plain": {"schema": {"type": "string", "minLength": 1}},
            },
        }
    },
    summary="Upload a course file into the course folder (listed at once)",
)
async def upload_course(svc: Svc, request: Request) -> dict[str, Any]:
    raw = await request.body()
    limit = svc.settings.courses.max_upload_bytes
    if len(raw) > limit:
        raise PayloadTooLargeError(f"course file over {limit} bytes")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise BadRequestError(f"not UTF-8 text: {exc}", field="body") from exc
    catalog = CourseCatalog.from_settings(svc.settings)
    entry = await asyncio.to_thread(catalog.store, text, limit)
    return CourseInfo(backend="sim", **_info(entry)).model_dump()


@router.delete(
    "/api/courses/{name}",
    status_code=204,
    response_class=Response,
    dependencies=[Depends(require_token)],
    responses={
        401: {"model": ErrorBody, "description": "No token."},
        404: {"model": ErrorBody, "description": "No such course in the course folder."},
        409: {
            "model": ErrorBody,
            "description": "A shipped course, a configured course file, or a course in another "
            "folder than the upload folder: not deleted, and the reason says which.",
        },
    },
    summary="Delete a course file from the course folder (uploaded or dropped in)",
)
async def delete_course(
    svc: Svc,
    name: Annotated[str, Path(min_length=1, max_length=64, pattern=r"^[a-z0-9][a-z0-9-]*$")],
) -> Response:
    await asyncio.to_thread(_delete, svc.settings, name)
    return Response(status_code=204)


def _delete(settings: Settings, name: str) -> None:
    CourseCatalog.from_settings(settings).delete(name)


def _info(entry: CourseEntry) -> dict[str, Any]:
    info = entry.info()
    return {k: info[k] for k in ("name", "title", "description", "setting", "source", "origin")}
