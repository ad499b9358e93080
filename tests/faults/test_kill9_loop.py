"""kill -9 of the real `vlmpc serve` mid-episode, ten times in a row on one data folder.

Each round starts the service (which marks the previous round's episode interrupted), starts
a sim episode, watches it commit 1-3 steps (a `step` event is sent only after its commit) and
kills the process. At the end every episode is interrupted and holds every step that was
reported committed, numbered without gaps, each with its frame.
"""

from __future__ import annotations

import json
import random
from pathlib import Path

import httpx
from websockets.sync.client import connect

from tests.server.harness import TOKEN
from tests.server.serve_process import ServeProcess

AUTH = {"Authorization": f"Bearer {TOKEN}"}
ROUNDS = 10


def committed_steps(port: int, episode_id: str, wanted: int) -> list[int]:
    seen: list[int] = []
    with connect(f"ws://127.0.0.1:{port}/ws/episodes/{episode_id}", open_timeout=20) as ws:
        for message in ws:
            if isinstance(message, str) and json.loads(message)["type"] == "step":
                seen.append(json.loads(message)["step"])
                if len(seen) == wanted:
                    break
    return seen


def test_ten_kill_9_in_a_row_lose_no_committed_step(tmp_path: Path) -> None:
    data = tmp_path / "data"
    rng = random.Random(9)
    seen: dict[str, list[int]] = {}
    for round_ in range(ROUNDS):
        serve = ServeProcess(data)
        try:
            with httpx.Client(base_url=serve.url, timeout=30) as client:
                created = client.post(
                    "/api/episodes",
                    json={
                        "backend": "sim",
                        "course": "indoor-1",
                        "method": "random",
                        "seed": round_,
                        "realtime": False,
                        # a headless 100 s episode can end before the watcher has seen a step
                        "budget_s": 3600,
                    },
                    headers=AUTH,
                )
                assert created.status_code == 201, created.text
                episode_id = created.json()["id"]
            seen[episode_id] = committed_steps(serve.port, episode_id, rng.randint(1, 3))
            serve.kill()
        finally:
            serve.terminate()
    final = ServeProcess(data)
    try:
        with httpx.Client(base_url=final.url, timeout=30) as client:
            listed = client.get("/api/episodes", params={"limit": 50}).json()["episodes"]
            assert {e["id"] for e in listed} == set(seen)
            for episode_id, steps in seen.items():
                episode = client.get(f"/api/episodes/{episode_id}").json()
                assert episode["state"] == "interrupted", episode["state"]
                indices = [s["index"] for s in episode["steps"]]
                # a headless episode may have committed steps before the watcher joined: the
                # ones it saw are stored where they were numbered
                first = steps[0]
                assert indices[first : first + len(steps)] == steps, (episode_id, indices, steps)
                assert indices == list(range(len(indices)))
                assert episode["step_count"] >= len(steps)
                for step in episode["steps"]:
                    assert client.get(step["frame_url"]).status_code == 200
    finally:
        final.terminate()
