"""The live Foxglove view of a real service on loopback, read by a plain WebSocket client that
speaks the public Foxglove protocol: channels advertised with their schemas (the MCAP export's,
topic for topic), and during a paced sim episode every camera frame and transform the runner
published arriving, decodable, in order; the view off by default; a stop as fast with it on."""

from __future__ import annotations

import asyncio
import base64
import json
import math
import time
from collections import Counter
from pathlib import Path

import cv2
import numpy as np
from mcap.reader import make_reader

from server.eval.export import export_episode
from server.events import (
    EpisodeStateEvent,
    FrameEvent,
    PoseEvent,
    SkillStartedEvent,
    Subscription,
)
from server.foxglove.preview import read, render
from server.foxglove.schemas import RECORDED_ONLY, SCHEMAS, TOPICS
from server.settings import Settings
from server.state import EpisodeState
from tests.foxglove.wsproto import FoxgloveClient, Message, foxglove_client
from tests.server.harness import Lab, live_server, make_settings, next_event

LIVE = {t for t in TOPICS if t not in RECORDED_ONLY}


def with_view(tmp: Path, **runner: float) -> Settings:
    settings = make_settings(tmp, **runner)
    server = settings.server.model_copy(update={"foxglove_port": 0})
    return settings.model_copy(update={"server": server})


async def count_published(bus: Subscription) -> Counter[str]:
    """The frames and poses the runner published, until the episode ended."""
    published: Counter[str] = Counter()
    try:
        async for event in bus:
            if isinstance(event, FrameEvent):
                published["frames"] += 1
                published["poses"] += event.pose is not None
            elif isinstance(event, PoseEvent):
                published["poses"] += 1
            elif isinstance(event, EpisodeStateEvent) and EpisodeState(event.state).terminal:
                return published
    finally:
        bus.close()
    return published


def check_advertised(client: FoxgloveClient) -> None:
    for topic in LIVE:
        channel = client.channels[topic]
        name = TOPICS[topic]
        assert channel["schemaName"] == name, channel
        assert channel["encoding"] == "json" and channel["schemaEncoding"] == "jsonschema"
        assert json.loads(channel["schema"]) == SCHEMAS[name]


async def test_a_paced_sim_episode_streams_its_frames_transforms_and_scene(
    tmp_path: Path,
) -> None:
    async with live_server(with_view(tmp_path, live_fps=5.0), Lab()) as server:
        view = server._app.state.foxglove
        assert view is not None
        counting = asyncio.create_task(count_published(server.app_state().bus.subscribe()))
        async with foxglove_client(view.port) as client:
            await client.advertised(LIVE)
            check_advertised(client)
            await client.subscribe(*sorted(LIVE))
            created = await server.create(
                backend="sim", course="indoor-1", method="offline", seed=2, budget_s=6.0
            )
            received: list[Message] = []
            async with asyncio.timeout(90):
                while not (
                    received
                    and received[-1].topic == "/events"
                    and received[-1].data["type"] == "episode_ended"
                ):
                    received.append(await client.next_message())
                published = await counting
        episode_id = created["id"]
        detail = await server.get(episode_id)
        path = await export_episode(server.settings, episode_id, "mcap", tmp_path / "ep.mcap")
    counts = Counter(m.topic for m in received)
    assert detail["state"] in ("timed_out", "succeeded")
    # every frame and pose the runner published reached the viewer (none skipped here)
    assert counts["/head/image"] == published["frames"] >= 6
    assert counts["/tf"] == counts["/robot/pose"] == published["poses"]
    # at the episode's rate: live frames at live_fps while skills run, and one per step
    images = [m for m in received if m.topic == "/head/image"]
    span_s = (images[-1].log_time - images[0].log_time) / 1e9
    assert counts["/head/image"] <= 5.0 * span_s + 2 * detail["step_count"] + 2
    assert [m.log_time for m in images] == sorted(m.log_time for m in images)
    jpeg = base64.b64decode(images[-1].data["data"])
    frame = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert frame is not None and frame.shape[2] == 3 and images[-1].data["format"] == "jpeg"
    tf = next(m for m in received if m.topic == "/tf").data["transforms"]
    assert [(t["parent_frame_id"], t["child_frame_id"]) for t in tf] == [
        ("world", "base"),
        ("base", "head"),
    ]
    for transform in tf:
        assert math.isclose(sum(v * v for v in transform["rotation"].values()), 1.0)
    (scene,) = [m.data for m in received if m.topic == "/scene"]
    ids = {e["id"] for e in scene["entities"]}
    assert {"goal", "start", "obstacle-0"} <= ids
    assert counts["/decision"] == counts["/budget"] == detail["step_count"]
    budget = [m.data for m in received if m.topic == "/budget"][-1]
    assert budget["skill_seconds"] == detail["skill_seconds"] and budget["episode_id"] == episode_id
    events = [m.data["type"] for m in received if m.topic == "/events"]
    assert events[0] == "episode_started" and events[-1] == "episode_ended"
    assert counts["/log"] >= detail["step_count"]
    # the recording has the same topics with the same schemas: one layout opens both
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    recorded = {
        c.topic: (summary.schemas[c.schema_id].name, json.loads(summary.schemas[c.schema_id].data))
        for c in summary.channels.values()
    }
    for topic in set(recorded) & LIVE:
        assert recorded[topic] == (TOPICS[topic], SCHEMAS[TOPICS[topic]]), topic
    assert {"/head/image", "/tf", "/scene", "/log", "/decision", "/budget"} <= set(recorded)
    # and the layout drawn from it (the docs' picture) shows its last frame
    still = render(read(path), tmp_path / "layout.png")
    assert cv2.imread(str(still)).shape == (900, 1600, 3)


async def test_off_by_default(tmp_path: Path) -> None:
    async with live_server(make_settings(tmp_path), Lab()) as server:
        assert server._app.state.foxglove is None


async def test_a_stop_is_as_fast_with_a_viewer_subscribed(tmp_path: Path) -> None:
    lab = Lab(time_scale=1.0, frame_size=(320, 240))
    async with live_server(with_view(tmp_path), lab) as server:
        view = server._app.state.foxglove
        events = server.app_state().bus.subscribe()
        async with foxglove_client(view.port) as client:
            await client.advertised(LIVE)
            await client.subscribe(*sorted(LIVE))
            created = await server.create(budget_s=30.0)
            await next_event(events, SkillStartedEvent)
            first = await client.next_message()
            t0 = time.monotonic()
            stopped = await server.control(created["id"], "stop")
            while (await next_event(events, EpisodeStateEvent)).state != "stopped":
                pass
    robot = lab.robots[0]
    assert stopped["state"] == EpisodeState.STOPPED.value
    assert first.topic in LIVE
    assert not robot.moving and robot.stops and robot.stops[0] - t0 < 0.1
