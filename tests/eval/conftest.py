"""Fixtures for the evaluation tests: settings in a tmp data folder, the scripted model server.

The scripted OpenAI-compatible server is the planner tests' (`tests/planner/fake_vlm.py`),
started once for this package; each test gets it with an empty script.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from server.settings import Settings
from tests.planner.fake_vlm import FakeVlmServer


def make_settings(data_dir: Path) -> Settings:
    return Settings(data_dir=data_dir, database_url=None)


@pytest.fixture(scope="session")
def eval_vlm_server() -> Iterator[FakeVlmServer]:
    with FakeVlmServer() as server:
        yield server


@pytest.fixture
def scripted_vlm(eval_vlm_server: FakeVlmServer) -> Iterator[FakeVlmServer]:
    eval_vlm_server.reset()
    yield eval_vlm_server
    eval_vlm_server.reset()
