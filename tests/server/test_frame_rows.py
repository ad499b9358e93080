"""A step's frame row is written in the step's own transaction: two episodes that see the same
pictures at the same time share the rows (content addressing), and none fails for it."""

from __future__ import annotations

import asyncio

from sqlalchemy import func, select

from server.db.models import Frame
from tests.server.harness import LiveServer


async def test_episodes_seeing_the_same_pictures_at_once_share_frame_rows(
    server: LiveServer,
) -> None:
    server.lab.goal_after = 6  # the fake robot's picture depends only on the step: the same
    created = [await server.create(seed=n) for n in range(3)]
    done = await asyncio.gather(*(server.wait_ended(c["id"]) for c in created))
    assert [d["state"] for d in done] == ["succeeded"] * 3
    shas = [[s["frame_sha256"] for s in d["steps"]] for d in done]
    assert shas[0] == shas[1] == shas[2] and len(set(shas[0])) == 6 and None not in shas[0]
    async with server.app_state().sessions() as session:
        rows = (await session.execute(select(func.count()).select_from(Frame))).scalar_one()
    assert rows == 6
    for step in done[2]["steps"]:
        response = await server.client.get(step["frame_url"])
        assert response.status_code == 200 and response.content[:2] == b"\xff\xd8"
