"""Bad input is refused and harms nothing: oversized bodies (413), path traversal on the frame
and static endpoints, malformed WebSocket messages, missing or wrong tokens on every control
path, malformed course and skill files (the field named)."""

from __future__ import annotations

import asyncio
import contextlib
import json
from collections.abc import AsyncIterator
from pathlib import Path

import pytest
from typer.testing import CliRunner
from websockets.exceptions import ConnectionClosed

from robot_driver.sim.course import CourseError, load_course_file
from server.cli.main import app as cli
from tests.faults.conftest import fault_settings
from tests.server.harness import TOKEN, Lab, LiveServer, live_server
from tests.server.wsclient import connect, watch

SECRET_FILE_TEXT = "root:x:0:0"


@pytest.fixture
async def server(tmp_path: Path) -> AsyncIterator[LiveServer]:
    lab = Lab(time_scale=0.02, goal_after=40)
    async with live_server(fault_settings(tmp_path / "data"), lab) as live:
        yield live


async def test_oversized_bodies_are_refused_with_413(server: LiveServer) -> None:
    big = {"backend": "fake", "task": "x" * (2 << 20)}
    response = await server.client.post("/api/episodes", json=big, headers=server.auth)
    assert response.status_code == 413, response.text

    async def chunks() -> AsyncIterator[bytes]:
        for _ in range(40):
            yield b"A" * 65536

    streamed = await server.client.post(
        "/api/episodes",
        content=chunks(),
        headers={**server.auth, "Content-Type": "application/json"},
    )
    assert streamed.status_code == 413
    upload = await server.client.post(
        "/api/episodes",
        files={"image": ("example.jpg", b"\xff\xd8" + b"\0" * (3 << 20), "image/jpeg")},
        headers=server.auth,
    )
    assert upload.status_code == 413
    assert (await server.client.get("/healthz")).status_code == 200
    assert (await server.create(seed=1))["state"] in ("created", "running")


@pytest.mark.parametrize(
    "path",
    [
        "/api/episodes/..%2F..%2F..%2Fetc%2Fpasswd/steps/0/frame",
        "/api/episodes/%2e%2e/steps/0/frame",
        "/api/episodes/x/steps/..%2F..%2Fetc%2Fpasswd/frame",
        "/api/episodes/x/steps/-1/frame",
        "/css/..%2F..%2F..%2F..%2Fetc%2Fpasswd",
        "/css/%2e%2e/%2e%2e/%2e%2e/%2e%2e/etc/passwd",
        "/js/../../server/settings.py",
        "/css/..\\..\\pyproject.toml",
    ],
)
async def test_path_traversal_is_refused(server: LiveServer, path: str) -> None:
    response = await server.client.get(path)
    assert response.status_code in (404, 422), (path, response.status_code)
    assert SECRET_FILE_TEXT not in response.text and "[project]" not in response.text


@pytest.mark.parametrize(
    "message",
    [b"\x00\x01binary", "not json {", "[1, 2, 3]", '"just a string"', json.dumps({"type": 7})],
)
async def test_a_malformed_ws_message_closes_that_socket_only(
    server: LiveServer, message: str | bytes
) -> None:
    created = await server.create(seed=2)
    url = f"{server.ws_url}/ws/episodes/{created['id']}"
    async with connect(url) as bystander, connect(url) as rogue:
        json.loads(await rogue.recv())
        await rogue.send(message)
        # The rogue socket is closed with a reason, or (a well-formed JSON object with a bad
        # command) told what was wrong; either way the episode and the other watcher go on.
        async with asyncio.timeout(10):
            with contextlib.suppress(ConnectionClosed):
                async for reply in rogue:
                    if isinstance(reply, str) and json.loads(reply)["type"] == "command_error":
                        assert json.loads(reply)["status"] in (401, 422)
                        break
        if rogue.close_code is not None:
            assert rogue.close_code in (1003, 1007), rogue.close_code
            assert rogue.close_reason
        watched = await watch(bystander)
    assert watched.close_code == 1000
    done = await server.wait_ended(created["id"])
    assert done["state"] == "timed_out", done["end_reason"]  # ran its whole budget


def control_paths(schema: dict) -> list[tuple[str, str]]:
    out = []
    for path, operations in schema["paths"].items():
        for method, operation in operations.items():
            if method in ("post", "put", "patch", "delete") or operation.get("security"):
                out.append((method, path.replace("{episode_id}", "e1").replace("{index}", "0")))
    return out


async def test_every_control_path_refuses_a_missing_or_wrong_token(server: LiveServer) -> None:
    schema = (await server.client.get("/openapi.json")).json()
    paths = control_paths(schema)
    assert len(paths) >= 8, paths
    server.lab.time_scale = 1.0  # 3 s skills: the episode outlives every refused request
    created = await server.create(seed=3)
    live = [(m, p.replace("/e1/", f"/{created['id']}/")) for m, p in paths]
    for method, path in paths + live:
        for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": f"Basic {TOKEN}"}):
            response = await server.client.request(method, path, headers=headers, json={})
            assert response.status_code == 401, (method, path, headers, response.text)
    url = f"{server.ws_url}/ws/episodes/{created['id']}"
    async with connect(url, additional_headers={"Authorization": "Bearer wrong"}) as ws:
        with contextlib.suppress(ConnectionClosed):
            async for _ in ws:
                pass
        assert ws.close_code == 4401  # a wrong header, as a wrong auth message
    async with connect(url) as ws:
        json.loads(await ws.recv())
        await ws.send(json.dumps({"type": "stop"}))
        reply = json.loads(await ws.recv())
        while reply["type"] != "command_error":
            reply = json.loads(await ws.recv())
        assert reply["status"] == 401
        await ws.send(json.dumps({"type": "auth", "token": "wrong"}))
        with contextlib.suppress(ConnectionClosed):
            async for _ in ws:
                pass
        assert ws.close_code == 4401
    assert (await server.get(created["id"]))["state"] == "running"
    await server.control(created["id"], "stop")


def test_a_malformed_skill_file_is_refused_naming_the_field(tmp_path: Path) -> None:
    bad = tmp_path / "skills.toml"
    bad.write_text(
        'name = "bad"\ndescription = "x"\n[skills.Walk]\nvx = 0.4\nduration = -3\n',
        encoding="utf-8",
    )
    result = CliRunner().invoke(cli, ["skills", "show", str(bad)])
    assert result.exit_code == 2
    assert "Walk" in result.stderr and "duration" in result.stderr, result.stderr


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ('name = "c"\n[start]\nx = "west"\n', "start"),
        ('name = "c"\ntitle = "t"\n[[obstacles]]\nkind = "box"\nsize = [1, 2]\n', "obstacles"),
        ("name = [\n", "TOML"),
    ],
)
def test_a_malformed_course_file_is_refused_naming_the_field(
    tmp_path: Path, text: str, field: str
) -> None:
    path = tmp_path / "course.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(CourseError, match=field):
        load_course_file(path)
    result = CliRunner().invoke(cli, ["courses", "show", str(path)])
    assert result.exit_code != 0 and field in (result.stderr + result.stdout)
