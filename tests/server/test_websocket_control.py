"""Control over the WebSocket: watching is open, commands need the token (header or auth
message), a wrong token closes with 4401, an unknown episode with 4404."""

from __future__ import annotations

import asyncio
import json

import pytest
from websockets.exceptions import ConnectionClosed

from tests.server.harness import TOKEN, Lab, LiveServer
from tests.server.wsclient import connect


async def _until(ws: object, kind: str) -> dict[str, object]:
    async with asyncio.timeout(10):
        while True:
            message = await ws.recv()  # type: ignore[attr-defined]
            if isinstance(message, str):
                event = json.loads(message)
                if event["type"] == kind:
                    return event  # type: ignore[no-any-return]


async def test_control_needs_the_token_then_stop_works(server: LiveServer, lab: Lab) -> None:
    lab.time_scale = 1.0
    created = await server.create()
    async with connect(f"{server.ws_url}/ws/episodes/{created['id']}") as ws:
        snapshot = json.loads(await ws.recv())
        assert snapshot["type"] == "snapshot" and snapshot["episode"]["id"] == created["id"]
        await ws.send(json.dumps({"type": "pause"}))
        refused = await _until(ws, "command_error")
        assert refused["status"] == 401
        await ws.send(json.dumps({"type": "auth", "token": TOKEN}))
        assert (await _until(ws, "ack"))["command"] == "auth"
        await ws.send(json.dumps({"type": "fly"}))
        assert (await _until(ws, "command_error"))["status"] == 422
        await ws.send(json.dumps({"type": "stop"}))
        ended = await _until(ws, "episode_state")
        while ended["state"] != "stopped":
            ended = await _until(ws, "episode_state")
    assert (await server.get(created["id"]))["state"] == "stopped"
    assert not lab.robots[0].moving


async def test_bearer_header_authorises_the_socket(server: LiveServer, lab: Lab) -> None:
    lab.time_scale = 1.0
    created = await server.create()
    async with connect(
        f"{server.ws_url}/ws/episodes/{created['id']}",
        additional_headers={"Authorization": f"Bearer {TOKEN}"},
    ) as ws:
        await ws.recv()
        await ws.send(json.dumps({"type": "estop"}))
        assert (await _until(ws, "ack"))["command"] == "estop"
    assert lab.robots[0].estops


async def test_wrong_token_and_unknown_episode_close_codes(server: LiveServer, lab: Lab) -> None:
    lab.time_scale = 1.0
    created = await server.create()
    async with connect(f"{server.ws_url}/ws/episodes/{created['id']}") as ws:
        await ws.recv()
        await ws.send(json.dumps({"type": "auth", "token": "nope"}))
        with pytest.raises(ConnectionClosed):
            while True:
                await ws.recv()
        assert ws.close_code == 4401
    async with connect(f"{server.ws_url}/ws/episodes/unknown") as ws:
        with pytest.raises(ConnectionClosed):
            await ws.recv()
        assert ws.close_code == 4404
    await server.control(created["id"], "stop")


async def test_late_joiner_of_a_finished_episode_gets_its_steps(
    server: LiveServer, lab: Lab
) -> None:
    lab.goal_after = 2
    created = await server.create()
    await server.wait_ended(created["id"])
    async with connect(f"{server.ws_url}/ws/episodes/{created['id']}") as ws:
        snapshot = json.loads(await ws.recv())
        with pytest.raises(ConnectionClosed):
            await ws.recv()
        assert ws.close_code == 1000
    assert snapshot["episode"]["state"] == "succeeded"
    assert [s["index"] for s in snapshot["episode"]["steps"]] == [0, 1]
