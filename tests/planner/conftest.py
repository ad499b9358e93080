from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.planner.fake_vlm import FakeVlmServer

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="session")
def fake_server() -> Iterator[FakeVlmServer]:
    with FakeVlmServer() as server:
        yield server


@pytest.fixture
def fake_vlm(fake_server: FakeVlmServer) -> Iterator[FakeVlmServer]:
    fake_server.reset()
    yield fake_server
    fake_server.reset()


@pytest.fixture(scope="session")
def outdoor2() -> dict[str, Any]:
    data: dict[str, Any] = json.loads((DATA / "outdoor2.json").read_text(encoding="utf-8"))
    return data
