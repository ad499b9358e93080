"""End to end on the MuJoCo sim through a real server: the offline planner and a scripted
model, watched over WebSocket; stop during a model call held by the model server."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Iterator

import pytest

from server.events import ModelRequestEvent, StepRecordedEvent
from tests.planner.fake_vlm import FakeVlmServer, Scripted
from tests.server.harness import LiveServer, next_event
from tests.server.wsclient import connect, decode, watch

REPLY = "1. Walk Small\n2. Left Small\nThe path ahead looks clear. yes Walk Small"


@pytest.fixture
def model_server() -> Iterator[FakeVlmServer]:
    with FakeVlmServer() as fake:
        yield fake


def _ordered(watched_events: list[dict[str, object]]) -> None:
    seqs = [int(e["seq"]) for e in watched_events]  # type: ignore[call-overload]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)


async def test_offline_planner_reaches_the_toy_watched_over_websocket(
    server: LiveServer,
) -> None:
    created = await server.create(
        backend="sim", course="outdoor-1", method="offline", seed=2, realtime=False
    )
    async with connect(f"{server.ws_url}/ws/episodes/{created['id']}") as ws:
        watched = await watch(ws)
    assert watched.close_code == 1000
    done = await server.wait_ended(created["id"])
    assert done["state"] == "succeeded", done["end_reason"]
    assert done["method"] == "offline" and done["seed"] == 2
    assert 0 < done["skill_seconds"] <= 100
    _ordered(watched.events)
    types = watched.types()
    assert types[-1] == "episode_state" and watched.events[-1]["state"] == "succeeded"
    steps = watched.of("step")
    snapshot_steps = len(watched.snapshot["episode"]["steps"])
    assert snapshot_steps + len(steps) >= len(done["steps"])
    for kind in ("decision", "skill_started", "skill_finished", "pose", "budget"):
        assert kind in types, kind
    first_decision = types.index("decision")
    assert types.index("skill_started", first_decision) < types.index("skill_finished")
    assert watched.frames, "no frames"
    for header, jpeg in watched.frames:
        image = decode(jpeg)
        assert image.shape[:2] == (header["height"], header["width"]) == (240, 320)
    stored = await server.client.get(done["steps"][0]["frame_url"])
    assert decode(stored.content).shape == (240, 320, 3)
    assert done["steps"][0]["reasoning"]
    assert done["steps"][-1]["goal_reached"] is True


async def test_live_frames_stream_while_a_paced_skill_runs(server: LiveServer) -> None:
    server.settings.runner.live_fps = 10.0
    created = await server.create(
        backend="sim", course="indoor-1", method="random", seed=3, budget_s=1.5, realtime=True
    )
    async with connect(f"{server.ws_url}/ws/episodes/{created['id']}") as ws:
        watched = await watch(ws)
    live = [h for h, _ in watched.frames if h["live"]]
    assert len(live) >= 5, len(live)
    assert all(decode(jpeg) is not None for h, jpeg in watched.frames if h["live"])
    assert any(e["live"] for e in watched.of("pose"))
    done = await server.get(created["id"])
    assert done["state"] == "timed_out" and done["skill_seconds"] == 1.5


async def test_scripted_model_episode(server: LiveServer, model_server: FakeVlmServer) -> None:
    model_server.push(REPLY, "garbled", "Crawl under it. no Crawl Small")
    created = await server.create(
        backend="sim",
        course="indoor-1",
        method="vlm-pc",
        model=model_server.spec(),
        seed=4,
        budget_s=5.0,
        realtime=False,
    )
    async with connect(f"{server.ws_url}/ws/episodes/{created['id']}") as ws:
        watched = await watch(ws)
    done = await server.wait_ended(created["id"])
    assert done["state"] == "timed_out", done["end_reason"]
    assert [(s["skill"], s["magnitude"], s["progress"]) for s in done["steps"]] == [
        ("Walk", "Small", True),
        ("Crawl", "Small", False),
    ]
    assert done["prompt_tokens"] > 0 and done["model_seconds"] > 0
    assert done["model"] == model_server.spec()
    step1 = (await server.client.get(f"/api/episodes/{created['id']}/steps/1")).json()
    assert step1["raw_reply"] == ["garbled", "Crawl under it. no Crawl Small"]
    assert len(step1["model_calls"]) == 2
    assert watched.types().count("model_request") == 2
    replies = watched.of("model_reply")
    assert replies[0]["plan"] == [["Walk", "Small"], ["Left", "Small"]]
    assert len(model_server.requests) == 3


async def test_stop_during_a_held_model_call_ends_within_200ms(
    server: LiveServer, model_server: FakeVlmServer
) -> None:
    model_server.push(Scripted(REPLY, delay_s=10.0))
    subscription = server.app_state().bus.subscribe()
    created = await server.create(
        backend="sim",
        course="indoor-1",
        method="vlm-pc",
        model=model_server.spec(),
        seed=5,
        realtime=True,
    )
    await next_event(subscription, ModelRequestEvent)
    # The request is on the wire once the server has recorded it: wait for that, bounded.
    async with asyncio.timeout(10):
        while not model_server.requests:  # noqa: ASYNC110 - recorded in the fake's thread
            await asyncio.sleep(0.005)
    t0 = time.monotonic()
    stopped = await server.control(created["id"], "stop")
    elapsed = time.monotonic() - t0
    subscription.close()
    assert stopped["state"] == "stopped"
    assert elapsed < 0.2, f"stop took {elapsed * 1000:.0f} ms"
    robot = server.lab.sim_robots[-1]
    assert robot.state().moving is False
    assert stopped["step_count"] == 0


async def test_a_watcher_that_never_reads_does_not_slow_the_episode(server: LiveServer) -> None:
    lab = server.lab
    lab.frame_size = (640, 480)
    lab.goal_after = 30
    # Reference: the same episode with nobody watching.
    reference = await server.create(seed=1)
    ref_done = await server.wait_ended(reference["id"])
    subscription = server.app_state().bus.subscribe()
    created = await server.create(seed=1)
    async with connect(
        f"{server.ws_url}/ws/episodes/{created['id']}",
        max_queue=1,
        max_size=None,
        close_timeout=0.5,
    ) as stalled:
        steps = 0
        while steps < 30:
            await next_event(subscription, StepRecordedEvent, within=30)
            steps += 1
        done = await server.wait_ended(created["id"])
        assert stalled.close_code is None or stalled.close_code in (1000, 1013)
    subscription.close()
    assert done["state"] == "succeeded" and done["step_count"] == 30
    assert server.app_state().bus.dropped_frames > 0
    assert done["wall_seconds"] < max(5 * ref_done["wall_seconds"], 3.0)
