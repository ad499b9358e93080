"""The course generator and the referee's check: determinism, solvability, naive strategies.

The 50 tuning-seed courses (generator seeds 0-49) are kept in `tests/sim/data/generated/`, made
with `vlmpc courses generate`: generating them takes minutes, checking them here takes much
less. `test_generation_is_byte_for_byte` regenerates a few seeds and compares them with the
kept files, so a generator change that forgets to regenerate them (`bench/generator.py --write
tests/sim/data/generated --seeds 0-49`, after removing the old files) fails here.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from planner.skills import SkillTable
from robot_driver.sim import generator
from robot_driver.sim.course import load_course_file
from robot_driver.sim.witness import NAIVE, check
from robot_driver.sim.witness_search import Referee, Skills
from server.cli.main import app

KEPT = Path(__file__).parent / "data" / "generated"
KEPT_FILES = sorted(KEPT.glob("*.toml"))
BY_SEED = {load_course_file(p).origin.seed: p for p in KEPT_FILES}  # type: ignore[union-attr]
runner = CliRunner()


@pytest.fixture(scope="module")
def skills(table: SkillTable) -> Skills:
    return table.in_order()


def test_compose_is_deterministic_and_varied() -> None:
    first = [generator.compose(seed, 0) for seed in range(20)]
    assert first == [generator.compose(seed, 0) for seed in range(20)]
    assert len({json.dumps(c["obstacles"]) for c in first}) == 20
    settings = {c["setting"] for c in first}
    challenges = {name for c in first for name in c["origin"]["challenges"]}
    assert settings == {"indoor", "outdoor"} and challenges == set(generator.CHALLENGES)
    kinds = {ob["kind"] for c in first for ob in c["obstacles"]}
    assert {"couch", "bench", "stool", "bamboo", "wall", "bush"} <= kinds
    assert kinds & {"log", "curb", "plank", "cushion"}


def test_generation_is_byte_for_byte(skills: Skills, tmp_path: Path) -> None:
    for seed in (2, 6):
        made = generator.generate(seed, skills)
        kept = BY_SEED[seed].read_text(encoding="utf-8")
        assert made.text == kept, f"seed {seed}: regenerate tests/sim/data/generated"
    out = tmp_path / "again.toml"
    result = runner.invoke(app, ["courses", "generate", "--seed", "2", "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_text(encoding="utf-8") == BY_SEED[2].read_text(encoding="utf-8")


def test_fifty_tuning_courses_are_kept() -> None:
    assert len(KEPT_FILES) == 50
    assert sorted(BY_SEED) == list(range(50)), "tuning seeds only (0-999)"
    assert all(p.stem == load_course_file(p).name for p in KEPT_FILES)


@pytest.mark.parametrize("path", KEPT_FILES, ids=[p.stem for p in KEPT_FILES])
def test_generated_course_is_solvable_and_beats_naive(path: Path, skills: Skills) -> None:
    """The stored witness reaches the toy in the layout it names; no naive strategy does."""
    spec = load_course_file(path)
    assert spec.origin is not None and spec.origin.kind == "generated"
    assert spec.origin.generator_version == generator.GENERATOR_VERSION
    assert spec.witness is not None and spec.witness.layout_seed == generator.LAYOUT_SEED
    referee = Referee.for_layout(spec, skills, spec.witness.layout_seed)
    reached, seconds = referee.replay(spec.witness.skills)
    assert reached and seconds <= spec.budget_s
    assert seconds == pytest.approx(spec.witness.skill_seconds, abs=1e-3)
    for name, skill in NAIVE.items():
        assert not referee.naive(skill), f"{name} only reaches the toy"


def test_check_searches_a_hand_written_course(skills: Skills) -> None:
    result = check(load_course_file("indoor-2"), skills)
    assert result.solvable and result.witness_skill_seconds is not None
    assert result.witness_skill_seconds <= 100
    assert result.naive == {"walk": False, "climb": False, "crawl": False}
    # the witness found replays in a fresh world, exactly as an episode would run it
    referee = Referee.for_layout(load_course_file("indoor-2"), skills, None)
    assert referee.replay(result.witness)[0]


def test_check_sees_a_naive_strategy_succeed(skills: Skills) -> None:
    """Outdoor 3 is the easy one: climbing straight ahead gets there."""
    result = check(load_course_file("outdoor-3"), skills)
    assert result.solvable and result.naive["climb"] and not result.naive["walk"]


def test_check_cli_json_and_an_unsolvable_course(tmp_path: Path) -> None:
    walled = tmp_path / "walled.toml"
    walled.write_text(
        """name = "walled"
setting = "indoor"
[goal]
x = 3.0
y = 0.0
[[obstacles]]
kind = "wall"
x = 1.5
y = 0.0
size = [0.1, 8.0, 1.5]
""",
        encoding="utf-8",
    )
    result = runner.invoke(app, ["courses", "check", str(walled), "--json"])
    assert result.exit_code == 1, result.output
    body = json.loads(result.output.strip().splitlines()[-1])
    assert body["solvable"] is False and body["witness"] == [] and body["reason"]
    assert set(body["naive"]) == {"walk", "climb", "crawl"}
    result = runner.invoke(app, ["courses", "check", str(BY_SEED[0]), "--json"])
    assert result.exit_code == 0, result.output
    body = json.loads(result.output.strip().splitlines()[-1])
    assert body["solvable"] and body["layout_seed"] == generator.LAYOUT_SEED
    assert body["stored_witness_reaches"] is True and not any(body["naive"].values())


def test_generator_refuses_what_it_cannot_make(
    skills: Skills, monkeypatch: pytest.MonkeyPatch
) -> None:
    with pytest.raises(ValueError, match="unknown challenge"):
        generator.generate(0, skills, challenges=["jump"])
    # a climb alone, toy straight ahead: climbing straight ahead always gets there
    monkeypatch.setattr(generator, "MAX_CANDIDATES", 2)
    with pytest.raises(generator.GeneratorError, match="naive climb"):
        generator.generate(0, skills, setting="indoor", challenges=["climb"])
    result = runner.invoke(
        app, ["courses", "generate", "--seed", "0", "--challenges", "jump", "-o", "x.toml"]
    )
    assert result.exit_code == 2 and "unknown challenge" in result.output


def test_no_planner_module_reads_the_referee() -> None:
    """The witness search and the generator read course geometry: planners never import them."""
    planner = Path(__file__).parents[2] / "planner"
    for path in planner.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        assert "robot_driver.sim" not in text and "import witness" not in text, path
