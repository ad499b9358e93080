"""The Go2's skill table: what sport mode can do, and that no planner is offered the rest."""

from __future__ import annotations

import asyncio

import pytest
from typer.testing import CliRunner

from planner.offline import OfflinePlanner, OfflineSettings
from planner.registry import build_planner
from planner.skills import SkillNotOfferedError, SkillTable, SkillTableError, load_skill_table
from robot_driver.sim import SimRobot
from server.cli.main import app
from vlmpc_types import Magnitude, Skill


def test_go2_table_offers_moves_only_and_says_why() -> None:
    table = load_skill_table("go2")
    assert table.offered == (Skill.WALK, Skill.LEFT, Skill.RIGHT, Skill.BACKWARD)
    assert "BodyHeight (1013)" in table.unavailable[Skill.CRAWL]
    assert "FootRaiseHeight (1014)" in table.unavailable[Skill.CLIMB]
    with pytest.raises(SkillNotOfferedError, match="does not offer Crawl"):
        table.command(Skill.CRAWL, Magnitude.SMALL)
    assert {s for s, _ in table.in_order()} == set(table.offered)
    walk = table.command(Skill.WALK, Magnitude.MEDIUM)
    assert (walk.vx, walk.vy, walk.yaw_speed, walk.duration) == (0.6, 0.0, 0.0, 5.0)
    # the paper's tables offer every skill
    assert load_skill_table("paper").offered == tuple(Skill)


def test_a_table_must_offer_something() -> None:
    data = {
        "name": "none",
        "skills": {s.value: {"offered": False, "why": "no"} for s in Skill},
    }
    with pytest.raises(SkillTableError, match="no skill is offered"):
        SkillTable.from_mapping(data)
    data["skills"]["Walk"] = {"offered": False}
    with pytest.raises(SkillTableError, match=r"not_offered\.Walk\.why"):
        SkillTable.from_mapping(data)


def test_skills_show_go2_says_what_is_not_offered() -> None:
    result = CliRunner().invoke(app, ["skills", "show", "go2"], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    assert "not offered: sport mode cannot lower the body" in result.output
    assert "Backward" in result.output


def test_random_planner_on_go2_never_picks_what_it_cannot_do() -> None:
    planner = build_planner("random", seed=3, skills=load_skill_table("go2"))
    chosen = {asyncio.run(planner.decide(None)).skill for _ in range(200)}  # type: ignore[arg-type]
    assert chosen == {Skill.WALK, Skill.LEFT, Skill.RIGHT, Skill.BACKWARD}


def test_offline_rgb_on_go2_never_picks_crawl_or_climb() -> None:
    """A sim episode in front of a curb and a plank (the rules would Climb them)."""
    table = load_skill_table("go2")
    planner = OfflinePlanner(OfflineSettings(use_depth=False), skills=table)

    async def run() -> list[Skill]:
        chosen: list[Skill] = []
        async with SimRobot("outdoor-3", seed=0) as robot:
            for _ in range(12):
                decision = await planner.decide(await robot.observe())
                assert decision.skill is not None and decision.magnitude is not None
                assert all(table.offers(skill) for skill, _ in decision.plan)
                chosen.append(decision.skill)
                result = await robot.execute(table.command(decision.skill, decision.magnitude))
                planner.observe_result(result)
        return chosen

    chosen = asyncio.run(run())
    assert set(chosen) <= set(table.offered)
    assert Skill.WALK in chosen
