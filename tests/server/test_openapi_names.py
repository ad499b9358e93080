"""The OpenAPI document names what the server accepts (issue 31): registry names are enums of
the running service, the course enum follows uploads, every name it offers is accepted, and a
name it does not offer is refused; integers written `7.0` are the integers JSON Schema says."""

from __future__ import annotations

import re
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import pytest

from planner.history import HistoryPolicy
from planner.skills import PRESETS
from server.schemas import HISTORY_PATTERN, EpisodeCreate
from tests.server.harness import LiveServer, live_server, make_settings

COURSE = """name = "fresh-upload"
setting = "indoor"
bounds = [-1.0, 4.0, -1.5, 1.5]
[goal]
x = 2.5
y = 0.0
"""


@pytest.fixture
async def live(tmp_path: Path) -> AsyncIterator[LiveServer]:
    async with live_server(make_settings(tmp_path)) as server:
        yield server


def _enum(prop: dict[str, Any]) -> list[str]:
    (text,) = (b for b in prop.get("anyOf", [prop]) if b.get("type") == "string")
    values: list[str] = text["enum"]
    return values


async def _document(live: LiveServer) -> dict[str, Any]:
    response = await live.client.get("/openapi.json")
    assert response.status_code == 200
    document: dict[str, Any] = response.json()
    return document


async def _courses(live: LiveServer) -> list[str]:
    document = await _document(live)
    return _enum(document["components"]["schemas"]["EpisodeCreate"]["properties"]["course"])


async def test_registry_names_are_enums_of_the_running_service(live: LiveServer) -> None:
    svc = live.app_state()
    document = await _document(live)
    create = document["components"]["schemas"]["EpisodeCreate"]["properties"]
    assert _enum(create["method"]) == svc.planners.names()
    assert _enum(create["backend"]) == svc.backends.names()
    assert _enum(create["skill_table"]) == list(PRESETS)
    assert set(_enum(create["course"])) == set(svc.backends.get("sim").courses())
    (method,) = (
        p for p in document["paths"]["/api/robots"]["get"]["parameters"] if p["name"] == "method"
    )
    assert _enum(method["schema"]) == svc.planners.names()
    for name in _enum(method["schema"]):
        response = await live.client.get("/api/robots", params={"method": name})
        assert response.status_code == 200, (name, response.text)


async def test_the_course_enum_follows_uploads_and_every_course_starts(live: LiveServer) -> None:
    before = await _courses(live)
    assert "fresh-upload" not in before
    upload = await live.client.post(
        "/api/courses", content=COURSE, headers={**live.auth, "Content-Type": "application/toml"}
    )
    assert upload.status_code == 201, upload.text
    after = await _courses(live)
    assert set(after) == set(before) | {"fresh-upload"}
    # A name the document offers is one the server takes...
    created = await live.create(backend="sim", course="fresh-upload", method="scripted")
    await live.control(created["id"], "stop")
    # ... and a name it does not offer is refused, naming the field.
    response = await live.client.post(
        "/api/episodes", json={"backend": "sim", "course": "nowhere"}, headers=live.auth
    )
    assert response.status_code == 422
    assert response.json()["detail"][0]["loc"] == ["body", "course"]


async def test_empty_names_and_unknown_histories_are_refused(live: LiveServer) -> None:
    for body in ({"method": ""}, {"backend": ""}, {"skill_table": ""}, {"history": "forever"}):
        response = await live.client.post("/api/episodes", json=body, headers=live.auth)
        assert response.status_code == 422, (body, response.text)
        assert response.json()["detail"][0]["loc"] == ["body", next(iter(body))]


def test_the_history_pattern_is_what_the_parser_reads() -> None:
    for text in ("full", "last-k", "last-5", "last-k:3", "budget", "budget:20000", "compact:4"):
        assert re.fullmatch(HISTORY_PATTERN.strip("^$"), text), text
        HistoryPolicy.parse(text)
    for text in ("last-0", "budget:0", "compact:0", "everything", "full "):
        assert not re.fullmatch(HISTORY_PATTERN.strip("^$"), text), text


def test_a_whole_float_is_the_integer_json_schema_says_it_is() -> None:
    assert EpisodeCreate.model_validate_json('{"seed": 7.0, "max_tokens": 1e3}').seed == 7
    for bad in ('{"seed": 7.5}', '{"seed": true}', '{"seed": "7"}', '{"max_tokens": 0.0}'):
        with pytest.raises(ValueError):
            EpisodeCreate.model_validate_json(bad)
