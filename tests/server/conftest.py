"""Fixtures for the service tests: settings in a tmp data folder, a live server, PostgreSQL."""

from __future__ import annotations

from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from tests.server.harness import Lab, LiveServer, live_server, make_settings


@pytest.fixture
def lab() -> Lab:
    return Lab()


@pytest.fixture
async def server(tmp_path: Path, lab: Lab) -> AsyncIterator[LiveServer]:
    async with live_server(make_settings(tmp_path), lab) as live:
        yield live
