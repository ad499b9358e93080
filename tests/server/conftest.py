"""Fixtures for the service tests: settings in a tmp data folder, a live server on SQLite and
on PostgreSQL (a session-wide cluster started here, so `make test` alone needs nothing else)."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import AsyncIterator, Iterator
from pathlib import Path

import pytest

from server.db.engine import make_engine
from server.db.migrate import upgrade
from tests.server import postgres
from tests.server.harness import Lab, LiveServer, free_socket, live_server, make_settings


@pytest.fixture(scope="session")
def pg_server() -> Iterator[str]:
    if not postgres.available():
        pytest.fail(
            f"PostgreSQL binaries not found in {postgres.PG_BIN} (apt-get install postgresql)"
        )
    sock = free_socket()
    port = sock.getsockname()[1]
    sock.close()
    # Not under pytest's tmp folder: that one is private to root, and the cluster runs as
    # the postgres user.
    root = Path(tempfile.mkdtemp(prefix="vlmpc-pg-"))
    try:
        with postgres.cluster(root, port) as url:
            yield url
    finally:
        shutil.rmtree(root, ignore_errors=True)


@pytest.fixture
async def pg_url(pg_server: str) -> str:
    return await postgres.new_database(pg_server)


async def migrated(url: str) -> None:
    """PostgreSQL is never migrated by the server itself: do what `vlmpc db upgrade` does."""
    engine = make_engine(url)
    try:
        await upgrade(engine)
    finally:
        await engine.dispose()


@pytest.fixture
def lab() -> Lab:
    return Lab()


@pytest.fixture(params=["sqlite", "postgresql"])
async def server(
    request: pytest.FixtureRequest, tmp_path: Path, lab: Lab
) -> AsyncIterator[LiveServer]:
    url = None
    if request.param == "postgresql":
        url = await postgres.new_database(request.getfixturevalue("pg_server"))
        await migrated(url)
    async with live_server(make_settings(tmp_path, url), lab) as live:
        yield live
