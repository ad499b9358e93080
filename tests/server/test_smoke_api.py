"""The core REST flow on the fake backend: create, run to the end, read it back."""

from __future__ import annotations

from tests.server.harness import Lab, LiveServer


async def test_episode_runs_to_success_and_is_readable(server: LiveServer, lab: Lab) -> None:
    lab.goal_after = 3
    created = await server.create(budget_s=50.0, seed=1)
    assert created["state"] in ("created", "running")
    done = await server.wait_ended(created["id"])
    assert done["state"] == "succeeded"
    assert done["success"] is True
    assert [s["index"] for s in done["steps"]] == [0, 1, 2]
    assert done["skill_seconds"] > 0
    frame = await server.client.get(done["steps"][0]["frame_url"])
    assert frame.status_code == 200
    assert frame.headers["content-type"] == "image/jpeg"
    assert frame.content[:2] == b"\xff\xd8"
