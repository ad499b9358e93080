from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from planner.errors import PromptError
from planner.examples import load_examples, parse_label
from planner.images import ImageSettings
from tests.planner.frames import write_examples
from vlmpc_types import Skill


def test_labels_come_from_file_names(tmp_path: Path) -> None:
    folder = write_examples(
        tmp_path / "ic",
        ["1_Backward.jpg", "2_Climb.png", "3_Crawl_Left.jpg", "4_right_backward.JPG"],
    )
    (folder / "README.md").write_text("the robot's real photos")
    (folder / ".DS_Store").write_bytes(b"\0")
    examples = load_examples(folder, ImageSettings(size=(200, 150)))
    assert [e.label for e in examples] == [
        "Backward",
        "Climb",
        "Crawl or Left",
        "Right or Backward",
    ]
    assert examples[2].skills == (Skill.CRAWL, Skill.LEFT)
    for example in examples:
        assert example.image.pinned and (example.image.width, example.image.height) == (200, 150)
        decoded = cv2.imdecode(np.frombuffer(example.image.jpeg, np.uint8), cv2.IMREAD_COLOR)
        assert decoded.shape == (150, 200, 3)


@pytest.mark.parametrize(
    ("stem", "expected"),
    [
        ("Jump", "'Jump' is not a skill"),
        ("Crawl_Left_Right", "one or two skills"),
        ("Left_Left", "names Left twice"),
        ("7", "one or two skills"),
        ("Crawl-Left", "'Crawl-Left' is not a skill"),
    ],
)
def test_bad_labels_are_rejected_clearly(stem: str, expected: str) -> None:
    with pytest.raises(PromptError, match=expected):
        parse_label(stem)


def test_bad_example_folders(tmp_path: Path) -> None:
    write_examples(tmp_path / "bad", ["Backward.jpg", "Sideways.jpg"])
    with pytest.raises(PromptError, match=r"Sideways.jpg: .*'Sideways' is not a skill"):
        load_examples(tmp_path / "bad")
    (tmp_path / "empty").mkdir()
    with pytest.raises(PromptError, match="holds no images"):
        load_examples(tmp_path / "empty")
    with pytest.raises(PromptError, match="not a folder"):
        load_examples(tmp_path / "missing")
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "Climb.jpg").write_bytes(b"not a jpeg")
    with pytest.raises(PromptError, match="not a readable image"):
        load_examples(broken)
