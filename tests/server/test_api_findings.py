"""Four findings of the hostile review (issue 31), each over a real uvicorn server: a query
parameter's 422 names the query, the course upload declares both text types it takes, the
episode schema refuses the empty course the server refuses, and a wrong Authorization header
closes a WebSocket as a wrong auth message does (4401) while a missing one still watches."""

from __future__ import annotations

import asyncio
import contextlib
import json
from collections.abc import AsyncIterator
from pathlib import Path

import pytest
from websockets.exceptions import ConnectionClosed

from tests.server.harness import TOKEN, LiveServer, live_server, make_settings
from tests.server.wsclient import connect

COURSE = """name = "{name}"
setting = "indoor"
bounds = [-1.0, 4.0, -1.5, 1.5]
[goal]
x = 2.5
y = 0.0
"""
WRONG_HEADERS = [{"Authorization": "Bearer wrong"}, {"Authorization": f"Basic {TOKEN}"}]


@pytest.fixture
async def live(tmp_path: Path) -> AsyncIterator[LiveServer]:
    async with live_server(make_settings(tmp_path)) as server:
        yield server


async def test_an_unknown_method_query_is_a_422_naming_the_query(live: LiveServer) -> None:
    response = await live.client.get("/api/robots", params={"method": "telepathy"})
    assert response.status_code == 422
    (error,) = response.json()["detail"]
    assert error["loc"] == ["query", "method"] and "telepathy" in error["msg"]
    assert (await live.client.get("/api/robots", params={"method": "random"})).status_code == 200


async def test_course_uploads_declare_and_take_toml_and_plain_text(live: LiveServer) -> None:
    schema = (await live.client.get("/openapi.json")).json()
    content = schema["paths"]["/api/courses"]["post"]["requestBody"]["content"]
    assert {"application/toml", "text/plain"} <= set(content)
    for kind, name in (("application/toml", "as-toml"), ("text/plain", "as-text")):
        headers = {**live.auth, "Content-Type": kind}
        response = await live.client.post(
            "/api/courses", content=COURSE.format(name=name), headers=headers
        )
        assert response.status_code == 201, (kind, response.text)
        assert response.json()["name"] == name


async def test_the_episode_schema_refuses_an_empty_course(live: LiveServer) -> None:
    schema = (await live.client.get("/openapi.json")).json()
    course = schema["components"]["schemas"]["EpisodeCreate"]["properties"]["course"]
    (text,) = (branch for branch in course["anyOf"] if branch.get("type") == "string")
    assert text["minLength"] == 1 and text["maxLength"] == 64
    response = await live.client.post(
        "/api/episodes", json={"backend": "sim", "course": ""}, headers=live.auth
    )
    assert response.status_code == 422
    assert response.json()["detail"][0]["loc"] == ["body", "course"]


async def _close_code(url: str, headers: dict[str, str]) -> tuple[int | None, list[str]]:
    """Connect with `headers`; what the server sent before closing, and its close code."""
    received: list[str] = []
    async with connect(url, additional_headers=headers, open_timeout=20) as ws:
        with contextlib.suppress(ConnectionClosed, TimeoutError):
            async with asyncio.timeout(20):
                async for message in ws:
                    received.append(json.loads(message)["type"])
    return ws.close_code, received


@pytest.mark.parametrize("headers", WRONG_HEADERS)
async def test_a_wrong_authorization_header_closes_the_episode_socket_4401(
    live: LiveServer, headers: dict[str, str]
) -> None:
    live.lab.time_scale = 1.0  # 3 s skills: the episode outlives the refused socket
    created = await live.create()
    url = f"{live.ws_url}/ws/episodes/{created['id']}"
    code, received = await _close_code(url, headers)
    assert code == 4401 and received == []  # not even the snapshot
    async with connect(url) as watcher:  # no header: watching is open, as before
        assert json.loads(await watcher.recv())["type"] == "snapshot"
    async with connect(url, additional_headers={"Authorization": f"Bearer {TOKEN}"}) as ws:
        assert json.loads(await ws.recv())["type"] == "snapshot"
        await ws.send(json.dumps({"type": "stop"}))
        async with asyncio.timeout(20):
            while json.loads(await ws.recv())["type"] != "ack":
                pass
    assert (await live.wait_ended(created["id"]))["state"] == "stopped"


@pytest.mark.parametrize("headers", WRONG_HEADERS)
async def test_a_wrong_authorization_header_closes_the_robot_channel_4401(
    live: LiveServer, headers: dict[str, str]
) -> None:
    code, received = await _close_code(f"{live.ws_url}/ws/robots", headers)
    assert code == 4401 and received == []
    async with connect(f"{live.ws_url}/ws/robots") as watcher:
        assert json.loads(await watcher.recv())["type"] == "robots"
