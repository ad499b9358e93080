"""Snapshots for viewers who join an episode's WebSocket: built once per episode and moment.

A snapshot is the episode as `GET /api/episodes/{id}` returns it, with the bus's sequence
number N and the step in flight, both read as the viewer subscribes (`server/api/ws.py`).
Viewers who join at the same N — a room opening the dashboard, or every viewer reconnecting at
once after the service stalled — would each read the episode and its steps from the database
and serialise them, and with a hundred viewers of a long episode that blocked the event loop
for seconds. `Snapshots.join()` starts one build per (episode, N) and every viewer that joins
while it runs gets the same encoded text. Nothing is kept once a build is done, so a later
joiner reads the database afresh.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import Any

from server.runner.inflight import InFlight
from server.state import EpisodeState

Load = Callable[[], Awaitable[dict[str, Any]]]


@dataclass(frozen=True, slots=True)
class Snapshot:
    """The snapshot message, encoded once, and the episode's state at that moment."""

    text: str
    state: EpisodeState


class Snapshots:
    """The builds in flight, by (episode id, sequence number). Loop-thread only."""

    def __init__(self) -> None:
        self._building: dict[tuple[str, int], asyncio.Future[Snapshot]] = {}

    def join(
        self, episode_id: str, seq: int, current: InFlight | None, load: Load
    ) -> asyncio.Future[Snapshot]:
        """The snapshot at `seq`: the build already under way for it, or a new one.

        Call it right after subscribing, with `seq` and `current` read at that moment; await
        the result through `asyncio.shield` (one viewer leaving must not cancel the others').
        """
        key = (episode_id, seq)
        building = self._building.get(key)
        if building is None:
            building = asyncio.ensure_future(_build(seq, current, load))
            self._building[key] = building
            building.add_done_callback(lambda done: self._built(key, done))
        return building

    def _built(self, key: tuple[str, int], done: asyncio.Future[Snapshot]) -> None:
        self._building.pop(key, None)
        if not done.cancelled():
            done.exception()  # retrieved here too: every viewer may have left before it failed

    def __len__(self) -> int:
        return len(self._building)


async def _build(seq: int, current: InFlight | None, load: Load) -> Snapshot:
    # The database is read after `seq`: whatever happens during the read comes again as
    # events (seq > N), so nothing falls between.
    episode = await load()
    if current is not None and current.step < episode["step_count"]:
        current = None  # recorded during the read: it is in the snapshot's steps
    message = {
        "type": "snapshot",
        "episode": episode,
        "seq": seq,
        "current": current.model_dump(mode="json") if current else None,
    }
    # As Starlette's send_json writes it, so the bytes are what they were.
    text = json.dumps(message, separators=(",", ":"), ensure_ascii=False)
    return Snapshot(text, EpisodeState(episode["state"]))
