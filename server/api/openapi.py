"""The OpenAPI document names what the server accepts: the names that come from registries.

Methods, backends, skill tables and courses are not fixed in code: the planner and backend
registries are built at start-up, and the sim's courses change while the service runs (an
upload adds one, a delete removes it). FastAPI would document them as free strings, so a client
(or schemathesis) could send a schema-valid name that the server then refuses. This module
patches the generated document with the current names as `enum`s — `GET /api/robots?method=`
and `POST /api/episodes`'s `method`, `robot` (`backend`), `course`, `skill_table` (the history
policy's grammar is a `pattern` of the model itself, `server.schemas.HISTORY_PATTERN`). The document
is rebuilt when the names change (an upload), and served from a cache otherwise.

`POST /api/courses` takes a course file as text: no JSON Schema says which strings are valid
TOML course files, so a schema-valid body may still be refused with 422 naming the field.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from fastapi import FastAPI

from planner.skills import PRESETS


@dataclass(frozen=True, slots=True)
class Names:
    """The registry names the document offers, at one moment."""

    methods: tuple[str, ...]
    backends: tuple[str, ...]
    courses: tuple[str, ...]
    skill_tables: tuple[str, ...] = PRESETS


def current_names(app: FastAPI) -> Names | None:
    """The names from the running service (None before the lifespan has opened it)."""
    svc = getattr(app.state, "services", None)
    if svc is None:
        return None
    courses: list[str] = []
    for entry in svc.backends.entries():
        if entry.needs_course:
            courses.extend(c for c in entry.courses() if c not in courses)
    return Names(tuple(svc.planners.names()), tuple(svc.backends.names()), tuple(courses))


def _enum_branch(prop: dict[str, Any], values: tuple[str, ...]) -> None:
    """Replace the string branch of an optional string (`anyOf: [string, null]`) by an enum."""
    for branch in prop.get("anyOf", [prop]):
        if branch.get("type") == "string":
            branch["enum"] = list(values)


def patch(document: dict[str, Any], names: Names) -> dict[str, Any]:
    """A copy of `document` whose registry-named fields are enums of `names`."""
    out = copy.deepcopy(document)
    create = out["components"]["schemas"]["EpisodeCreate"]["properties"]
    _enum_branch(create["method"], names.methods)
    _enum_branch(create["backend"], names.backends)
    _enum_branch(create["robot"], names.backends)
    _enum_branch(create["course"], names.courses)
    _enum_branch(create["skill_table"], names.skill_tables)
    for parameter in out["paths"]["/api/robots"]["get"].get("parameters", []):
        if parameter["name"] == "method":
            _enum_branch(parameter["schema"], names.methods)
    return out


def install(app: FastAPI) -> None:
    """Serve the patched document from `app.openapi()` (and so `/openapi.json`)."""
    generate: Callable[[], dict[str, Any]] = app.openapi
    cache: dict[Names, dict[str, Any]] = {}

    def openapi() -> dict[str, Any]:
        document = generate()
        names = current_names(app)
        if names is None:
            return document
        if names not in cache:
            cache.clear()
            cache[names] = patch(document, names)
        return cache[names]

    app.openapi = openapi  # type: ignore[method-assign]
