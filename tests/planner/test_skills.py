from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

import pytest

from planner.skills import SkillTable, SkillTableError, load_skill_table
from vlmpc_types import Gait, Magnitude, Skill


def test_paper_table_matches_the_appendix() -> None:
    table = load_skill_table("paper")
    walk_small = table.command(Skill.WALK, Magnitude.SMALL)
    assert (walk_small.vx, walk_small.duration, walk_small.gait) == (0.4, 3.0, Gait.TROT)
    assert table.command(Skill.WALK, Magnitude.LARGE).vx == 0.6
    climb = table.command(Skill.CLIMB, Magnitude.MEDIUM)
    assert (climb.vx, climb.gait, climb.duration) == (0.6, Gait.CLIMB_STAIR, 9.0)
    crawl = table.command(Skill.CRAWL, Magnitude.LARGE)
    assert (crawl.vx, crawl.body_height, crawl.duration) == (0.3, -0.3, 4.0)
    assert table.command(Skill.LEFT, Magnitude.SMALL).yaw_speed == 0.3
    assert table.command(Skill.RIGHT, Magnitude.MEDIUM).yaw_speed == -0.3
    backward = table.command(Skill.BACKWARD, Magnitude.LARGE)
    assert (backward.vx, backward.body_height, backward.duration) == (-0.3, 0.0, 5.0)
    assert len(table.commands) == 18


def test_authors_variant_lowers_backward_and_turns_only() -> None:
    paper, authors = load_skill_table("paper"), load_skill_table("authors")
    for (skill, magnitude), command in authors.commands.items():
        reference = paper.command(skill, magnitude)
        if skill in (Skill.BACKWARD, Skill.LEFT, Skill.RIGHT):
            assert command.body_height == -0.3
            assert command.with_changes(body_height=0.0) == reference
        else:
            assert command == reference


def test_user_file_by_path(tmp_path: Path) -> None:
    text = (resources.files("planner") / "data/skills/paper.toml").read_text()
    path = tmp_path / "slow.toml"
    path.write_text(text.replace('name = "paper"', 'name = "slow"'))
    assert load_skill_table(path).name == "slow"


def _paper_data() -> dict:
    return tomllib.loads((resources.files("planner") / "data/skills/paper.toml").read_text())


@pytest.mark.parametrize(
    ("mutate", "expected"),
    [
        (lambda d: d["skills"].pop("Climb"), "missing skills ['Climb']"),
        (lambda d: d["skills"]["Walk"].update(duration=-1.0), "skills.Walk.duration"),
        (lambda d: d["skills"]["Walk"]["vx"].pop("Large"), "skills.Walk.vx"),
        (lambda d: d["skills"]["Crawl"].update(gait=9), "skills.Crawl.gait"),
        (lambda d: d["skills"]["Left"].update(speed=1.0), "skills.Left.speed"),
        (lambda d: d["skills"].update(Jump=d["skills"]["Walk"]), "skills.Jump"),
    ],
)
def test_bad_tables_name_the_field(mutate, expected: str) -> None:  # type: ignore[no-untyped-def]
    data = _paper_data()
    mutate(data)
    with pytest.raises(SkillTableError, match=expected.replace("[", r"\[").replace("]", r"\]")):
        SkillTable.from_mapping(data, "test")


def test_missing_file_and_bad_toml(tmp_path: Path) -> None:
    with pytest.raises(SkillTableError, match="neither a preset"):
        load_skill_table(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [")
    with pytest.raises(SkillTableError, match="not valid TOML"):
        load_skill_table(bad)
