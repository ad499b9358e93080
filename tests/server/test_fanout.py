"""Fan-out to many WebSocket viewers: one encode per event, the same bytes to every socket,
every viewer in order, and a viewer that stops reading dropped without anyone waiting for it.

Real parts: uvicorn on loopback in the test's loop, `websockets` clients, and for the stalled
viewer a raw TCP socket that does the WebSocket handshake and then never reads again.
"""

from __future__ import annotations

import asyncio
import json
from collections import defaultdict
from typing import Any

import pytest
from starlette.websockets import WebSocket

import server.api.ws as ws_module
import server.events as events_module
from server.eval.fingerprint import STEP_FIELDS
from server.events import Encoded, Event, FrameEvent, Subscription
from tests.server.harness import LiveServer
from tests.server.wsclient import Raw, connect, read_raw, stalled_socket

VIEWERS = 30


async def published(reference: Subscription, episode_id: str) -> list[Event]:
    """What the bus published for the episode (the reference subscriber keeps everything)."""
    items: list[Event] = []
    while len(reference):
        items.append(await reference.get())
    reference.close()
    return [e for e in items if e.episode_id == episode_id]


def check_viewer(viewer: Raw, events: list[Event]) -> None:
    """The viewer got, after its snapshot, exactly the published events as encoded once (a
    frame may be skipped only if the bus skipped it), each frame's JPEG right after it."""
    expected = [e for e in events if e.seq > viewer.snapshot["seq"]]
    by_seq = {e.seq: e for e in expected}
    got_seqs = [json.loads(text)["seq"] for text, _ in viewer.messages]
    assert got_seqs == sorted(got_seqs), "events out of order"
    for text, binary in viewer.messages:
        event = by_seq[json.loads(text)["seq"]]
        assert text == event.encoded().text
        assert binary == (event.jpeg if isinstance(event, FrameEvent) else None)
    non_frames = [e.seq for e in expected if not isinstance(e, FrameEvent)]
    got_non_frames = [s for s in got_seqs if not isinstance(by_seq[s], FrameEvent)]
    assert got_non_frames == non_frames


async def test_many_viewers_get_the_same_bytes_in_order_from_one_encode(
    server: LiveServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    server.lab.time_scale = 0.005
    server.lab.goal_after = 12
    encodes: dict[tuple[str, int], int] = defaultdict(int)
    real_encode = events_module.encode_event

    def counting_encode(event: Event) -> Encoded:
        encodes[(event.episode_id, event.seq)] += 1
        return real_encode(event)

    sent: list[object] = []  # every payload handed to a socket, kept alive so `is` can tell
    real_send = WebSocket.send

    async def recording_send(self: WebSocket, message: Any) -> None:
        payload = message.get("text", message.get("bytes"))
        if payload is not None:
            sent.append(payload)
        await real_send(self, message)

    monkeypatch.setattr(events_module, "encode_event", counting_encode)
    monkeypatch.setattr(WebSocket, "send", recording_send)
    bus = server.app_state().bus
    reference = bus.subscribe(maxsize=100_000)
    created = await server.create()
    episode_id = created["id"]
    await server.control(episode_id, "pause")
    url = f"{server.ws_url}/ws/episodes/{episode_id}"
    sockets = [await connect(url, max_size=None) for _ in range(VIEWERS)]
    readers = [asyncio.create_task(read_raw(ws)) for ws in sockets]
    await server.control(episode_id, "resume")
    done = await server.wait_ended(episode_id, within=60)
    async with asyncio.timeout(30):
        viewers = await asyncio.gather(*readers)
    events = await published(reference, episode_id)

    assert done["state"] == "succeeded"
    # One encode per event sent, however many viewers it went to.
    sent_seqs = {json.loads(text)["seq"] for v in viewers for text, _ in v.messages}
    assert len(sent_seqs) > 50
    assert all(encodes[(episode_id, seq)] == 1 for seq in sent_seqs)
    for viewer in viewers:
        assert viewer.close_code == 1000
        check_viewer(viewer, events)
    assert all(n == 1 for n in encodes.values())
    # Everyone saw the events after the latest snapshot, byte for byte the same.
    start = max(v.snapshot["seq"] for v in viewers)
    tails = [[m for m in v.messages if json.loads(m[0])["seq"] > start] for v in viewers]
    if bus.dropped_frames == 0:
        assert all(tail == tails[0] for tail in tails) and len(tails[0]) > 50
    # Every socket was handed the very objects of that one encode.
    allowed: dict[str | bytes, set[int]] = defaultdict(set)
    for event in events:
        encoded = event.encoded()
        allowed[encoded.text].add(id(encoded.text))
        if encoded.binary is not None:
            allowed[encoded.binary].add(id(encoded.binary))
    handed = [p for p in sent if isinstance(p, str | bytes) and p in allowed]
    assert len(handed) == sum(len(v.messages) + v.frames for v in viewers)
    assert all(id(p) in allowed[p] for p in handed)


async def test_a_stalled_viewer_is_dropped_and_nobody_waits_for_it(
    server: LiveServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    lab = server.lab
    # Noisy frames of about 240 kB: the kernel's send buffer for the stalled socket (up to
    # tcp_wmem's 4 MiB) is full after some 17, then its queue on the bus fills.
    lab.frame_size = (640, 480)
    lab.time_scale = 0.002
    budget: dict[str, Any] = {"budget_s": 3.0 * 60, "seed": 4}
    # The same episode with nobody watching.
    alone = await server.create(**budget)
    reference_steps = (await server.wait_ended(alone["id"], within=120))["steps"]

    bus = server.app_state().bus
    dropped = asyncio.Event()
    dropped_at: list[int] = []
    real_note = bus.note_overflow

    def note_overflow() -> None:
        real_note()
        dropped_at.append(bus.last_seq(created["id"]))
        dropped.set()

    monkeypatch.setattr(bus, "note_overflow", note_overflow)
    let_go = asyncio.Event()
    real_drop = ws_module._drop

    async def drop(websocket: WebSocket) -> None:
        await real_drop(websocket)
        let_go.set()

    monkeypatch.setattr(ws_module, "_drop", drop)
    reference = bus.subscribe(maxsize=100_000)
    created = await server.create(**budget)
    episode_id = created["id"]
    await server.control(episode_id, "pause")
    url = f"{server.ws_url}/ws/episodes/{episode_id}"
    async with stalled_socket(server.url, f"/ws/episodes/{episode_id}"):
        sockets = [await connect(url, max_size=None) for _ in range(5)]
        readers = [asyncio.create_task(read_raw(ws)) for ws in sockets]
        await server.control(episode_id, "resume")
        await asyncio.wait_for(dropped.wait(), 120)
        assert len(bus.subscriptions(episode_id)) == len(sockets)  # the stalled one is gone
        # ... and its handler lets go of it, though it still reads nothing.
        await asyncio.wait_for(let_go.wait(), 30)
        done = await server.wait_ended(episode_id, within=120)
        async with asyncio.timeout(30):
            viewers = await asyncio.gather(*readers)
    events = await published(reference, episode_id)

    assert done["state"] == "timed_out" and done["step_count"] == 60  # the budget ran out
    assert bus.overflowed == 1 and len(dropped_at) == 1
    # The episode went on after the drop, and it is the episode nobody watched, step by step.
    assert dropped_at[0] < events[-1].seq
    assert [{k: s[k] for k in STEP_FIELDS} for s in done["steps"]] == [
        {k: s[k] for k in STEP_FIELDS} for s in reference_steps
    ]
    # The others got every event after their snapshot, in order, including those after the drop.
    for viewer in viewers:
        assert viewer.close_code == 1000
        check_viewer(viewer, events)
        assert json.loads(viewer.messages[-1][0])["seq"] > dropped_at[0]


async def test_viewers_joining_at_once_share_one_snapshot(
    server: LiveServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    server.lab.goal_after = 3
    created = await server.create()
    episode_id = created["id"]
    await server.wait_ended(episode_id)
    loads: list[str] = []
    release = asyncio.Event()
    real_load = ws_module.load_detail

    async def held_load(svc: Any, wanted: str, since: int | None = None) -> dict[str, Any]:
        loads.append(wanted)
        await release.wait()  # every viewer below joins while this read is under way
        return await real_load(svc, wanted, since)

    monkeypatch.setattr(ws_module, "load_detail", held_load)
    url = f"{server.ws_url}/ws/episodes/{episode_id}"
    sockets = [await connect(url) for _ in range(VIEWERS)]
    release.set()
    texts = [await ws.recv() for ws in sockets]
    for ws in sockets:
        await ws.close()
    assert loads == [episode_id]
    assert all(text is not None and text == texts[0] for text in texts)
    snapshot = json.loads(texts[0])
    assert snapshot["type"] == "snapshot" and len(snapshot["episode"]["steps"]) == 3
    assert not server.app_state().snapshots  # nothing kept once built: a later viewer reads
    async with connect(url) as late:
        assert json.loads(await late.recv())["episode"]["id"] == episode_id
    assert loads == [episode_id, episode_id]
