"""The chase camera of a live sim episode: a JPEG that follows the robot, rendered at most a few
times a second however many viewers ask, and a 404 with a reason for anything else."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from pathlib import Path

import numpy as np
import pytest

from server.api.chase import ChaseCameras
from server.events import EpisodeStateEvent, SkillFinishedEvent, SkillStartedEvent
from tests.server.harness import Lab, LiveServer, live_server, make_settings, next_event
from tests.server.wsclient import decode


@pytest.fixture
async def sim_server(tmp_path: Path) -> AsyncIterator[LiveServer]:
    async with live_server(make_settings(tmp_path), Lab()) as live:
        yield live


async def _chase(server: LiveServer, episode_id: str) -> bytes:
    response = await server.client.get(f"/api/episodes/{episode_id}/chase")
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "image/jpeg"
    assert response.headers["cache-control"] == "no-store"
    return response.content


async def test_chase_view_follows_the_robot_and_is_rate_limited(sim_server: LiveServer) -> None:
    server = sim_server
    subscription = server.app_state().bus.subscribe()
    created = await server.create(
        backend="sim", course="outdoor-1", method="scripted", seed=1, realtime=True
    )
    episode_id = created["id"]
    await next_event(subscription, SkillStartedEvent, within=30)
    before = decode(await _chase(server, episode_id))
    assert before.shape == (360, 480, 3)

    chase: ChaseCameras = server._app.state.chase
    renders = chase.renders
    burst = await asyncio.gather(*(_chase(server, episode_id) for _ in range(20)))
    assert len(set(burst)) <= 2, "20 viewers at once got more than two renders"
    assert chase.renders - renders <= 2

    finished = await next_event(subscription, SkillFinishedEvent, within=30)
    assert finished.moved and finished.skill == "Walk"
    after = decode(await _chase(server, episode_id))
    difference = np.abs(after.astype(np.int16) - before.astype(np.int16)).mean()
    assert difference > 2.0, f"the chase view did not change after a walk ({difference:.2f})"

    await server.control(episode_id, "stop")
    subscription.close()
    gone = await server.client.get(f"/api/episodes/{episode_id}/chase")
    assert gone.status_code == 409
    assert "stopped" in gone.json()["detail"]


async def test_chase_view_is_404_with_a_reason_off_the_sim(sim_server: LiveServer) -> None:
    server = sim_server
    unknown = await server.client.get("/api/episodes/nope/chase")
    assert unknown.status_code == 404 and "no episode" in unknown.json()["detail"]
    server.lab.time_scale = 1.0
    subscription = server.app_state().bus.subscribe()
    created = await server.create(seed=1)  # the fake backend draws no chase view
    while (await next_event(subscription, EpisodeStateEvent)).state != "running":
        pass
    subscription.close()
    fake = await server.client.get(f"/api/episodes/{created['id']}/chase")
    assert fake.status_code == 404
    assert "fake backend has no chase camera" in fake.json()["detail"]
    await server.control(created["id"], "stop")
