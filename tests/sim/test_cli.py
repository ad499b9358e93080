"""The `vlmpc courses` and `vlmpc sim` commands, through the real Typer app."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import pytest
from typer.testing import CliRunner

from server.cli.main import app

runner = CliRunner()


def test_courses_list_names_the_paper_courses() -> None:
    result = runner.invoke(app, ["courses", "list", "--json"])
    assert result.exit_code == 0, result.output
    names = {c["name"] for c in json.loads(result.output)}
    assert {"indoor-1", "indoor-2", "outdoor-1", "outdoor-2", "outdoor-3"} <= names


def test_courses_show_writes_a_map(tmp_path: Path) -> None:
    out = tmp_path / "map.png"
    result = runner.invoke(app, ["courses", "show", "outdoor-2", "-o", str(out), "--width", "240"])
    assert result.exit_code == 0, result.output
    assert "bench" in result.output
    image = cv2.imread(str(out))
    assert image is not None and image.shape[1] == 240


def test_courses_show_rejects_a_bad_course(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nsetting = "indoor"\n', encoding="utf-8")
    result = runner.invoke(app, ["courses", "show", str(bad)])
    assert result.exit_code == 2 and "goal" in result.output


def test_examples_are_readable_by_vlm_pc_ic(tmp_path: Path) -> None:
    result = runner.invoke(app, ["courses", "examples", "indoor-1", "-o", str(tmp_path)])
    assert result.exit_code == 0, result.output
    load_examples = pytest.importorskip("planner.examples").load_examples
    examples = load_examples(tmp_path)
    labels = [e.label for e in examples]
    assert labels == ["Crawl", "Backward", "Climb", "Right or Backward"]


def test_sim_drive_runs_typed_skills(tmp_path: Path) -> None:
    script = "c l\ncrawl large\nsave\nnonsense\nl m\nw s\nr m\nw s\nr l\nw s\nquit\n"
    result = runner.invoke(
        app, ["sim", "drive", "indoor-2", "--nominal", "--save-dir", str(tmp_path)], input=script
    )
    assert result.exit_code == 0, result.output
    assert "Crawl Large" in result.output and "? 'nonsense'" in result.output
    assert "reached the red chew toy" in result.output
    assert len(list(tmp_path.glob("*.png"))) == 1
