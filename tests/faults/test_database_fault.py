"""PostgreSQL stopped mid-episode, then started again (a cluster of this test's own).

The robot stops, the episode ends (failed, naming the database), every step committed before
the outage is still there, `/healthz` answers 503 while the database is away and 200 once it
is back, the end of the episode is written as soon as it can be, and a new episode runs.
"""

from __future__ import annotations

import asyncio
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from server.events import StepRecordedEvent
from tests.faults.conftest import fault_settings
from tests.server import postgres
from tests.server.conftest import migrated
from tests.server.harness import Lab, free_socket, live_server, next_event


class Cluster:
    def __init__(self, root: Path, port: int) -> None:
        self.root, self.port = root, port

    def pg_ctl(self, *args: str) -> None:
        data = self.root / "data"
        subprocess.run(
            postgres._as_owner([str(postgres.PG_BIN / "pg_ctl"), "-D", str(data), "-w", *args]),
            check=True,
            capture_output=True,
            timeout=60,
        )

    def stop(self) -> None:
        self.pg_ctl("-m", "fast", "stop")

    def start(self) -> None:
        options = f"-c listen_addresses=127.0.0.1 -p {self.port} -k {self.root} -c fsync=off"
        self.pg_ctl("-l", str(self.root / "server.log"), "-o", options, "start")


@pytest.fixture
def cluster() -> Iterator[tuple[Cluster, str]]:
    if not postgres.available():
        pytest.fail(f"PostgreSQL binaries not found in {postgres.PG_BIN}")
    sock = free_socket()
    port = sock.getsockname()[1]
    sock.close()
    root = Path(tempfile.mkdtemp(prefix="vlmpc-pg-fault-"))
    try:
        with postgres.cluster(root, port) as url:
            yield Cluster(root, port), url
    finally:
        shutil.rmtree(root, ignore_errors=True)


async def wait_health(client: httpx.AsyncClient, status: int, within: float = 20.0) -> None:
    """Poll the health endpoint (an external service coming back has no event to wait on)."""
    async with asyncio.timeout(within):
        while (await client.get("/healthz")).status_code != status:  # noqa: ASYNC110
            await asyncio.sleep(0.05)


async def test_postgres_stopped_mid_episode_then_back(
    cluster: tuple[Cluster, str], tmp_path: Path
) -> None:
    pg, server_url = cluster
    url = await postgres.new_database(server_url)
    await migrated(url)
    lab = Lab(time_scale=0.02)  # a Walk Small takes 60 ms: steps keep coming
    async with live_server(fault_settings(tmp_path / "data", url), lab) as server:
        subscription = server.app_state().bus.subscribe()
        created = await server.create(seed=2)
        committed = []
        for _ in range(3):
            committed.append((await next_event(subscription, StepRecordedEvent)).step)
        await asyncio.to_thread(pg.stop)
        manager = server.app_state().manager
        await asyncio.wait_for(manager.runner(created["id"]).wait_done(), 20)
        runner = manager.runner(created["id"])
        robot = lab.robots[-1]
        assert robot.moving is False and robot.stops
        assert runner is not None and runner.state.value == "failed"
        assert (await server.client.get("/healthz")).status_code == 503
        listed = await server.client.get(f"/api/episodes/{created['id']}")
        assert listed.status_code >= 500  # reads fail while the database is away (no 200 lies)
        await asyncio.to_thread(pg.start)
        await wait_health(server.client, 200)
        await server.wait_ended(created["id"], within=20)
        done = await server.get(created["id"])
        subscription.close()
        assert done["state"] == "failed", done
        assert "database or storage unavailable" in done["end_reason"], done
        indices = [s["index"] for s in done["steps"]]
        assert indices[: len(committed)] == committed
        assert indices == list(range(len(indices)))
        lab.goal_after = 2
        again = await server.create(seed=3)
        assert (await server.wait_ended(again["id"]))["state"] == "succeeded"
