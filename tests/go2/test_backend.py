"""The go2-emulator backend through the real path: a sweep trial's episode — Go2 course
emulator, `go2-emulator` backend, Go2 driver, its link process, DDS on lo, videohub camera,
offline-rgb planner, referee — reaches the toy; and what the registry and the service say of
the Go2 backends.

The paper's courses all need Crawl or Climb in the sim's body, which the Go2 does not offer
(docs/go2.md, "What the firmware cannot do"), so the reaching trial runs on open floor.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from robot_driver.go2.settings import Go2Settings
from server.backends import default_backends
from server.errors import BadRequestError
from server.eval.plan import Arm, Trial
from server.eval.runtime import TrialRuntime
from server.planners import default_planners
from server.runner.tables import skill_table_for
from server.settings import Settings

OPEN_FLOOR = """
name = "go2-open"
title = "Go2 test: the toy straight ahead on open floor"
description = "Nothing but the toy, 1.7 m ahead: a Walk-only robot reaches it."
setting = "indoor"
success_radius = 0.4
bounds = [-1.0, 3.0, -1.5, 1.5]

[goal]
x = 1.7
y = 0.0
"""


def test_go2_backends_are_registered_with_their_table() -> None:
    registry = default_backends()
    for name in ("go2", "go2-emulator"):
        entry = registry.get(name)
        assert entry.physical and entry.skill_table == "go2"
    offline, vlm = default_planners().get("offline-rgb"), default_planners().get("vlm-pc")
    go2 = registry.get("go2-emulator")
    assert skill_table_for(None, go2, "paper", offline).name == "go2"
    with pytest.raises(BadRequestError, match="executes skill table 'go2' only"):
        skill_table_for("paper", go2, "paper", offline)
    with pytest.raises(BadRequestError, match="has no Climb, Crawl"):
        skill_table_for(None, go2, "paper", vlm)


async def test_an_episode_on_go2_emulator_reaches_the_toy(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "go2-open.toml").write_text(OPEN_FLOOR)
    monkeypatch.chdir(tmp_path)  # an episode's course name is short: the file, relative
    loose = Go2Settings(heartbeat_timeout=1.0, state_timeout=0.8, connect_timeout=10.0)
    settings = Settings(data_dir=tmp_path / "data", go2=loose)
    trial = Trial("go2-open.toml", Arm("offline-rgb"), 0, 1, 20.0, backend="go2-emulator")
    from server.eval.sweep import ensure_database

    await ensure_database(settings)
    async with TrialRuntime(settings) as runtime:
        outcome = await runtime.run(trial)
    assert outcome.state == "succeeded", outcome.reason
    assert outcome.success and outcome.steps >= 1
