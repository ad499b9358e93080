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
from tests.planner.fake_vlm import FakeVlmServer, Scripted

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
    # a model method gets the go2 prompts, which offer the model the table's four skills
    assert skill_table_for(None, go2, "paper", vlm).name == "go2"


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


async def test_a_model_drives_go2_emulator_with_the_go2_prompts(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """vlm-pc on the Go2 path, the model a local OpenAI-compatible server: it is offered the
    table's four actions; its Crawl is re-asked and becomes a no-motion step, its Walks reach
    the toy through the driver, link process, DDS and videohub, scored by the referee."""
    (tmp_path / "go2-open.toml").write_text(OPEN_FLOOR)
    monkeypatch.chdir(tmp_path)
    loose = Go2Settings(heartbeat_timeout=1.0, state_timeout=0.8, connect_timeout=10.0)
    settings = Settings(data_dir=tmp_path / "data", go2=loose)
    from server.eval.sweep import ensure_database

    await ensure_database(settings)
    with FakeVlmServer() as vlm:
        vlm.push("Under the bench: yes Crawl Small", "no Crawl Small")
        vlm.default = Scripted("The toy is straight ahead. yes Walk Small")
        arm = Arm("vlm-pc", vlm.spec(), "full")
        trial = Trial("go2-open.toml", arm, 0, 1, 20.0, backend="go2-emulator")
        async with TrialRuntime(settings) as runtime:
            outcome = await runtime.run(trial)
        initial = vlm.requests[0].user_texts()[0]
        reask = vlm.requests[1].user_texts()[-1]
    assert outcome.state == "succeeded", outcome.reason
    assert "four actions: Walk, Left, Right, Backward" in initial and "Crawl" not in initial
    assert "yes/no Walk/Left/Right/Backward" in reask  # the Crawl was re-asked


async def test_go2_health_reads_battery_and_a_fall_and_the_checks_judge_them(
    tmp_path: Path,
) -> None:
    """The Go2's figures from its link (rt/lowstate bms_state, imu_state.rpy), read as the
    service's health view reads them, and judged by the same checks as a Go1's."""
    from robot_driver.go1.emulated_health import EmulatedHealth
    from robot_driver.go2.emulator import Go2Emulator
    from robot_driver.go2.robot import Go2Robot
    from server.health.reading import has_health, read
    from server.health.settings import HealthSettings
    from tests.go2.dds_domains import free_domain
    from tests.go2.test_link_process import LOOSE, settings_for, stop_link, walk

    health = EmulatedHealth(battery_soc=50.0, drain_pct_per_min=600.0, fall_after_s=0.3)
    with free_domain() as domain:
        async with Go2Emulator(domain, health=health):
            robot = Go2Robot(settings_for(domain, tmp_path, **LOOSE))
            assert has_health(robot)
            await robot.driver.connect()
            try:
                await robot.execute(walk(0.8))
                await robot.driver.link.wait_state(1.0)
                reading = read(robot)
            finally:
                await robot.close()
                await stop_link(tmp_path / "go2.sock")
    fig = reading.figures
    assert fig is not None and fig.link_up and fig.battery_soc is not None
    assert fig.battery_soc < 50 and fig.battery_voltage and fig.battery_voltage > 20
    assert fig.roll_deg is not None and fig.roll_deg > 70 and fig.mode_name
    checks = {c.name: c for c in reading.checks(HealthSettings(), "offline-rgb", in_trial=True)}
    assert checks["level"].status == "fail" and "fallen" in checks["level"].message
    assert checks["camera"].status == "fail"  # none configured here


def test_the_depth_check_says_why_a_go2_is_colour_only() -> None:
    from robot_driver.cameras.base import CameraStats
    from robot_driver.go2.health import COLOUR_ONLY
    from server.health.checks import depth_check
    from server.health.settings import HealthSettings

    colour = CameraStats("go2-videohub", True, 10.0, 0.05, 320, 240, False, None)
    s = HealthSettings()
    warn = depth_check(colour, "offline-rgb", s, COLOUR_ONLY)
    assert warn.status == "warn" and "offline-rgb" in warn.message
    fail = depth_check(colour, "offline", s, COLOUR_ONLY)
    assert fail.status == "fail" and "no head depth camera" in fail.message


def test_a_go2_sweep_records_the_table_and_prompts_it_ran(tmp_path: Path) -> None:
    from server.eval.document import provenance
    from server.eval.plan import SweepSpec

    settings = Settings(data_dir=tmp_path)
    for backend, table, prompts in (("go2-emulator", "go2", "go2"), ("sim", "paper", "paper")):
        spec = SweepSpec(courses=("outdoor-3",), methods=("offline-rgb",), backend=backend)
        recorded = provenance(settings, spec)["settings"]
        assert (recorded["skill_table"], recorded["prompts"]) == (table, prompts)
        assert recorded["prompts_sha256"] and recorded["skill_table_sha256"]
