"""Fixtures for the fault-injection tests: a live server tuned for fast faults, the scripted
model server, and a planted API key that must never leak."""

from __future__ import annotations

from collections.abc import AsyncIterator, Iterator
from pathlib import Path
from typing import Any

import pytest

from server.settings import Settings
from tests.planner.fake_vlm import FakeVlmServer
from tests.server.harness import TOKEN, Lab, LiveServer, live_server

#: Looks like a provider key (so the SDK's own redaction cannot be what hides it).
PLANTED_KEY = "sk-planted-7f3a9c1e5b2d4086a1c3e5f7"


def fault_settings(tmp: Path, database_url: str | None = None, **models: Any) -> Settings:
    """Short model timeouts and no SDK retries unless a test asks: faults show in < 1 s."""
    return Settings(
        data_dir=tmp,
        database_url=database_url,
        token=TOKEN,
        runner={"budget_s": 100.0, "live_fps": 0.0, "max_consecutive_failures": 3},
        defaults={"backend": "fake", "method": "scripted"},
        models={
            "timeout_s": 0.5,
            "max_retries": 0,
            "openai_compat_api_key": PLANTED_KEY,
            **models,
        },
    )


@pytest.fixture
def model_server() -> Iterator[FakeVlmServer]:
    with FakeVlmServer() as fake:
        yield fake


@pytest.fixture
async def fault_server(tmp_path: Path) -> AsyncIterator[LiveServer]:
    lab = Lab()
    async with live_server(fault_settings(tmp_path / "data"), lab) as live:
        yield live
