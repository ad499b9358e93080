"""The Ray path: a small sweep as Ray tasks on a private local Ray instance (2 CPUs)."""

from __future__ import annotations

import asyncio
import io
import os
from pathlib import Path

import pytest
from rich.console import Console

from server.db import repository as repo
from server.eval.plan import SweepSpec
from server.eval.results import open_sessions
from server.eval.sweep import run_sweep
from tests.eval.conftest import make_settings

ray = pytest.importorskip("ray")


def test_ray_tasks_write_ordinary_episodes_to_the_same_database(tmp_path: Path) -> None:
    settings = make_settings(tmp_path / "data")
    spec = SweepSpec(courses=("indoor-2",), methods=("random", "offline"), trials=1, budget_s=6)
    result = run_sweep(
        settings,
        spec,
        tmp_path / "out",
        workers=2,
        ray_address="local",
        console=Console(file=io.StringIO()),
        plots=False,
    )
    assert not ray.is_initialized()  # the sweep started its own instance and shut it down
    assert result.ran == 2 and all(o.done for o in result.outcomes)
    pids = {o.worker.rsplit(":", 1)[1] for o in result.outcomes}
    assert str(os.getpid()) not in pids  # run in Ray's worker processes, not here

    async def stored() -> list[str]:
        async with open_sessions(settings) as sessions, sessions() as session:
            return [e.method for e in await repo.list_episodes(session, course="indoor-2")]

    assert sorted(asyncio.run(stored())) == ["offline", "random"]
    assert len(result.report["trials"]) == 2
