"""Load: 50 episodes back to back, each watched by 20 WebSocket viewers.

Every viewer gets every event other than frames that was published after its snapshot (the
bus drops only frames for a slow viewer), the process's resident size stays bounded after a
warm-up (the growth is printed), and nothing is left subscribed or running.
"""

from __future__ import annotations

import asyncio
import os
from pathlib import Path

from server.events import FrameEvent
from tests.faults.conftest import fault_settings
from tests.server.harness import Lab, live_server
from tests.server.wsclient import Watched, connect, watch

EPISODES = int(os.environ.get("VLMPC_LOAD_EPISODES", "50"))
VIEWERS = 20
WARM_UP = 5
RSS_GROWTH_LIMIT_MB = 64.0


def rss_mb() -> float:
    with open("/proc/self/statm", encoding="ascii") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


async def view(url: str) -> Watched:
    async with connect(url) as ws:
        return await watch(ws)


async def test_fifty_episodes_with_twenty_viewers(tmp_path: Path) -> None:
    lab = Lab(time_scale=0.01, goal_after=4)
    rss: list[float] = []
    async with live_server(fault_settings(tmp_path / "data"), lab) as server:
        bus = server.app_state().bus
        for n in range(EPISODES):
            reference = bus.subscribe(maxsize=100_000)
            created = await server.create(seed=n)
            episode_id = created["id"]

            url = f"{server.ws_url}/ws/episodes/{episode_id}"
            watched = await asyncio.gather(*(view(url) for _ in range(VIEWERS)))
            done = await server.wait_ended(episode_id)
            assert done["state"] == "succeeded", done["end_reason"]
            published = []
            while len(reference):
                published.append(await reference.get())
            reference.close()
            for viewer in watched:
                start = viewer.snapshot["seq"]
                expected = [
                    e.seq
                    for e in published
                    if e.episode_id == episode_id
                    and e.seq > start
                    and not isinstance(e, FrameEvent)
                ]
                got = [e["seq"] for e in viewer.events if e["type"] != "frame"]
                assert got == expected, (n, start, got, expected)
                assert viewer.close_code == 1000
            if n + 1 == WARM_UP or n + 1 == EPISODES:
                rss.append(rss_mb())
        assert server.app_state().manager.active_count() == 0
        assert not bus._subscribers
    growth = rss[-1] - rss[0]
    print(f"load: {EPISODES} episodes x {VIEWERS} viewers, RSS {rss[0]:.0f} -> {rss[-1]:.0f} MB")
    assert growth < RSS_GROWTH_LIMIT_MB, f"RSS grew {growth:.1f} MB"
