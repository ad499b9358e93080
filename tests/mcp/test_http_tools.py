"""The MCP tools at `/mcp` (streamable HTTP) of a real service on loopback, driven by the MCP
SDK's own client: the token gate, the tool list, a sim episode followed to its end and its
frame decoded, a stop mid-skill, override decisions, and every refusal."""

from __future__ import annotations

import asyncio
import base64
import logging
import time
from collections.abc import AsyncIterator
from pathlib import Path

import cv2
import httpx
import numpy as np
import pytest
from mcp_types import ImageContent, TextContent

from server.events import ApprovalRequestEvent, SkillStartedEvent
from tests.mcp.peers import call, http_session, refused
from tests.server.harness import TOKEN, Lab, LiveServer, live_server, make_settings, next_event

TOOLS = {
    "list_courses",
    "robot_health",
    "start_episode",
    "get_episode",
    "get_frame",
    "stop_episode",
    "estop",
    "decide",
}
INITIALIZE = {
    "jsonrpc": "2.0",
    "id": 1,
    "method": "initialize",
    "params": {
        "protocolVersion": "2025-06-18",
        "capabilities": {},
        "clientInfo": {"name": "curl", "version": "0"},
    },
}
MCP_HEADERS = {"Accept": "application/json, text/event-stream"}


def leaves(group: BaseException) -> list[BaseException]:
    """Every exception inside nested exception groups (anyio's task groups wrap them)."""
    if isinstance(group, BaseExceptionGroup):
        return [leaf for inner in group.exceptions for leaf in leaves(inner)]
    return [group]


@pytest.fixture
def lab() -> Lab:
    return Lab()


@pytest.fixture
async def server(tmp_path: Path, lab: Lab) -> AsyncIterator[LiveServer]:
    async with live_server(make_settings(tmp_path), lab) as live:
        yield live


async def test_no_token_or_a_wrong_one_is_refused_and_never_logged(
    server: LiveServer, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.DEBUG)
    url = f"{server.url}/mcp"
    async with httpx.AsyncClient(timeout=10) as client:
        bare = await client.post(url, json=INITIALIZE, headers=MCP_HEADERS)
        wrong = await client.post(
            url, json=INITIALIZE, headers={**MCP_HEADERS, "Authorization": "Bearer not-it"}
        )
        authorised = {**MCP_HEADERS, "Authorization": f"Bearer {TOKEN}"}
        good = await client.post(url, json=INITIALIZE, headers=authorised)
        # bound to loopback: a page elsewhere cannot reach it through DNS rebinding
        rebound = await client.post(
            url, json=INITIALIZE, headers={**authorised, "Host": "evil.example:80"}
        )
        foreign = await client.post(
            url, json=INITIALIZE, headers={**authorised, "Origin": "http://evil.example"}
        )
    assert bare.status_code == wrong.status_code == 401
    assert bare.headers["WWW-Authenticate"] == "Bearer"
    assert "token" in bare.json()["error"]["message"]
    assert good.status_code == 200, good.text
    assert good.json()["result"]["serverInfo"]["name"] == "vlmpc"
    assert rebound.status_code == 421 and foreign.status_code == 403
    # the SDK's client sees the refusal too
    with pytest.raises(BaseExceptionGroup) as raised:
        async with http_session(server.url, None):
            pass
    assert "401 unauthorised" in " ".join(map(repr, leaves(raised.value)))
    assert TOKEN not in caplog.text
    assert server.lab.robots == []  # nothing was built, nothing moved


async def test_tools_are_listed_with_what_they_do_to_the_robot(server: LiveServer) -> None:
    async with http_session(server.url, TOKEN) as session:
        listed = (await session.list_tools()).tools
    tools = {t.name: t for t in listed}
    assert set(tools) == TOOLS
    assert "robot" in (tools["stop_episode"].description or "")
    assert "stands still" in (tools["stop_episode"].description or "")
    assert tools["get_episode"].annotations and tools["get_episode"].annotations.read_only_hint
    assert set(tools["start_episode"].input_schema["properties"]) >= {
        "course",
        "method",
        "model",
        "budget_s",
        "seed",
        "override",
        "max_tokens",
        "max_cost_usd",
    }
    assert tools["get_frame"].input_schema["required"] == ["episode_id"]


async def test_a_sim_episode_followed_to_its_end_and_its_frame_decoded(server: LiveServer) -> None:
    async with http_session(server.url, TOKEN) as session:
        listed = await call(session, "list_courses")
        assert "indoor-1" in {c["name"] for c in listed["courses"]}
        assert "offline" in {m["name"] for m in listed["methods"]}
        health = await call(session, "robot_health")
        sim = next(r for r in health if r["backend"] == "sim")
        assert sim["ready"] and sim["blockers"] == []
        started = await call(
            session,
            "start_episode",
            backend="sim",
            course="indoor-1",
            method="offline",
            seed=3,
            budget_s=6.0,
            realtime=False,
        )
        episode_id = started["id"]
        assert started["course"] == "indoor-1" and started["seed"] == 3
        async with asyncio.timeout(120):
            while not (episode := await call(session, "get_episode", episode_id=episode_id))[
                "ended"
            ]:
                await server.app_state().manager.wait(episode_id)
        assert episode["state"] in ("timed_out", "succeeded"), episode
        assert episode["totals"]["steps"] >= 1
        assert episode["totals"]["skill_seconds"] <= 6.0 + 1e-6
        last = episode["last_steps"][-1]
        assert last["skill"] and last["reasoning"]
        result = await session.call_tool("get_frame", {"episode_id": episode_id, "step": 0})
        latest = await session.call_tool("get_frame", {"episode_id": episode_id})
    assert not result.is_error and not latest.is_error
    image = result.content[0]
    assert isinstance(image, ImageContent) and image.mime_type == "image/jpeg"
    jpeg = base64.b64decode(image.data)
    assert len(jpeg) < 1_000_000
    decoded = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert decoded is not None and decoded.shape[2] == 3 and decoded.std() > 1.0
    caption = latest.content[1]
    assert isinstance(caption, TextContent)
    assert f"step {episode['totals']['steps'] - 1}" in caption.text


async def test_stop_mid_skill_leaves_the_robot_still(server: LiveServer, lab: Lab) -> None:
    lab.time_scale = 1.0  # a Walk Small takes 3 s
    events = server.app_state().bus.subscribe()
    async with http_session(server.url, TOKEN) as session:
        started = await call(session, "start_episode", budget_s=30.0)
        await next_event(events, SkillStartedEvent)
        robot = lab.robots[0]
        assert robot.moving
        t0 = time.monotonic()
        stopped = await call(session, "stop_episode", episode_id=started["id"])
        assert stopped["state"] == "stopped" and stopped["changed_anything"] is True
        # the stop goes first (nothing is read before it): the robot is still within 100 ms
        assert not robot.moving and robot.stops and robot.stops[0] - t0 < 0.1
        again = await call(session, "stop_episode", episode_id=started["id"])
        assert again["changed_anything"] is False and "already stopped" in again["note"]
        episode = await call(session, "get_episode", episode_id=started["id"])
        assert episode["last_steps"][-1]["stopped"] is True
        # estop with nothing running changes nothing and says so; it is never refused
        assert (await call(session, "estop"))["changed_anything"] is False


async def test_estop_of_every_running_episode(server: LiveServer, lab: Lab) -> None:
    lab.time_scale = 1.0
    events = server.app_state().bus.subscribe()
    async with http_session(server.url, TOKEN) as session:
        started = await call(session, "start_episode", budget_s=30.0)
        await next_event(events, SkillStartedEvent)
        result = await call(session, "estop")
        assert result["estopped"] == [{"id": started["id"], "state": "stopped"}]
        assert lab.robots[0].estops and not lab.robots[0].moving
        episode = await call(session, "get_episode", episode_id=started["id"])
    assert episode["end_reason"] == "e-stop"


async def test_override_the_agent_approves_replaces_and_skips(server: LiveServer, lab: Lab) -> None:
    events = server.app_state().bus.subscribe()
    async with http_session(server.url, TOKEN) as session:
        started = await call(session, "start_episode", budget_s=100.0, override=True)
        episode_id = started["id"]
        chosen = []
        for action, skill in (("approve", None), ("replace", "Crawl"), ("skip", None)):
            await next_event(events, ApprovalRequestEvent)
            pending = (await call(session, "get_episode", episode_id=episode_id))["pending"]
            assert pending["skill"] == "Walk"
            args = {"skill": skill, "magnitude": "Small"} if skill else {}
            chosen.append(
                await call(session, "decide", episode_id=episode_id, action=action, **args)
            )
        assert [c["executing"] for c in chosen] == ["Walk Small", "Crawl Small", None]
        await next_event(events, ApprovalRequestEvent)
        await call(session, "stop_episode", episode_id=episode_id)
        late = await refused(session, "decide", episode_id=episode_id, action="approve")
        assert "stopped" in late and "nothing was done to the robot" in late
        detail = await server.get(episode_id)
    assert [s["source"] for s in detail["steps"][:3]] == ["approved", "replaced", "skipped"]
    assert [s["skill"] for s in detail["steps"][:3]] == ["Walk", "Crawl", None]
    executed = lab.robots[0].executed
    assert len(executed) == 2  # the skip moved nothing
    assert executed[1].body_height < executed[0].body_height  # the crawl, as replaced


async def test_refusals_read_clearly(server: LiveServer) -> None:
    async with http_session(server.url, TOKEN) as session:
        unknown = await refused(session, "start_episode", backend="sim", course="mars")
        assert "invalid argument (422)" in unknown and "course: unknown course 'mars'" in unknown
        assert "indoor-1" in unknown
        missing = await refused(session, "get_episode", episode_id="nope")
        assert "not found (404)" in missing
        frame = await refused(session, "get_frame", episode_id="nope", step=0)
        assert "not found (404)" in frame
        bad_skill = await session.call_tool(
            "decide", {"episode_id": "nope", "action": "replace", "skill": "Fly"}
        )
        assert bad_skill.is_error
