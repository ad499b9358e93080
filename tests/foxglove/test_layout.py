"""The committed Foxglove layout names only topics vlmpc publishes, each panel on a topic that
carries what the panel shows."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from server.foxglove.schemas import TOPICS

LAYOUT = Path(__file__).parents[2] / "docs" / "foxglove-layout.json"


def strings(value: Any) -> list[str]:
    if isinstance(value, dict):
        return [s for k, v in value.items() for s in [k, *strings(v)]]
    if isinstance(value, list):
        return [s for v in value for s in strings(v)]
    return [value] if isinstance(value, str) else []


def test_the_layout_uses_only_our_topics() -> None:
    layout = json.loads(LAYOUT.read_text(encoding="utf-8"))
    named = {re.split(r"[.\[]", s)[0] for s in strings(layout["configById"]) if s.startswith("/")}
    assert named and named <= set(TOPICS), named - set(TOPICS)
    panels = layout["configById"]
    assert panels["Image!head"]["imageMode"]["imageTopic"] == "/head/image"
    assert panels["Log!log"]["topicToRender"] == "/log"
    assert {"/scene", "/robot/pose", "/tf"} <= set(panels["3D!world"]["topics"])
    placed = set(re.findall(r'"([A-Za-z0-9]+![a-z]+)"', json.dumps(layout["layout"])))
    assert placed == set(panels)
