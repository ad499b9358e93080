"""Hypothesis strategies for course files, the derandomized profile and the check that every
property test over courses uses (`tests/sim/test_course_properties.py`, and the upload path in
`tests/server/test_course_rules_api.py`).

Each example draws a *wildness*: at 0 every number is in a sensible range (so many examples
load and get built, which is what finds a rule that lets a broken obstacle through); above 0
that share of the numbers, kinds and names is anything at all (NaN, ±inf, 1e308, -1, 5e-324,
huge integers, wrong kinds, wrong list lengths).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from robot_driver.sim.course import CourseFile, place_seeded
from robot_driver.sim.obstacles import KINDS, add_obstacle

PROFILE = settings(
    derandomize=True,
    database=None,
    deadline=None,
    max_examples=80,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
NASTY = [math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -1.0, 0.0, -0.0, 1e9, 10**30]
WILD = st.one_of(
    st.sampled_from(NASTY), st.floats(allow_nan=True, allow_infinity=True), st.integers()
)
#: sensible sizes per kind (depth, width, height) and kind fields, a little past the rules
TYPICAL: dict[str, tuple[tuple[float, float], ...]] = {
    "couch": ((0.15, 1.2), (0.3, 3.0), (0.4, 1.0)),
    "cushion": ((0.05, 0.6), (0.05, 4.0), (0.02, 0.2)),
    "stool": ((0.2, 0.5), (0.2, 0.5), (0.03, 0.7)),
    "bush": ((0.05, 6.0), (0.05, 6.0), (0.3, 1.2)),
    "log": ((0.05, 0.2), (1.0, 5.0), (0.05, 0.2)),
    "bamboo": ((0.3, 1.5), (0.5, 3.0), (1.0, 3.0)),
    "bench": ((0.04, 0.6), (1.0, 2.0), (0.2, 1.0)),
    "curb": ((0.1, 0.5), (1.0, 5.0), (0.05, 0.2)),
    "plank": ((0.01, 0.5), (1.0, 5.0), (0.05, 0.2)),
    "wall": ((0.05, 0.3), (0.5, 12.0), (0.5, 2.0)),
    "hill": ((0.4, 3.0), (0.01, 5.0), (0.05, 0.5)),
}
FIELDS = {"gap": (0.15, 0.9), "seat_height": (0.3, 0.6), "spacing": (0.05, 0.4)}
FIELDS |= {"top_length": (0.3, 2.0)}


class Drawer:
    """Draws one example's values: sensible, or with probability `wildness` anything."""

    def __init__(self, draw: Callable[..., Any], wildness: float) -> None:
        self.draw, self.wildness = draw, wildness

    def wild(self) -> bool:
        return self.wildness > 0 and self.draw(st.floats(0, 1)) < self.wildness

    def num(self, low: float, high: float) -> Any:
        return self.draw(WILD) if self.wild() else self.draw(st.floats(low, high))

    def maybe(self) -> bool:
        return bool(self.draw(st.booleans()))

    def jitter(self, names: tuple[str, ...] = ("x", "y", "yaw_deg", "colour")) -> dict[str, Any]:
        highs = {"x": 0.3, "y": 0.3, "yaw_deg": 10.0, "colour": 0.1}
        return {n: self.num(0, highs[n]) for n in names if self.maybe()}

    def size(self, kind: str) -> list[Any]:
        if self.wild():
            return list(self.draw(st.lists(WILD, max_size=4)))
        size = [self.num(*span) for span in TYPICAL.get(kind, TYPICAL["wall"])]
        if kind in ("log", "stool") and self.maybe():  # round: the tied component agrees
            size[2 if kind == "log" else 1] = size[0]
        return size

    def kind_fields(self, kind: str) -> dict[str, Any]:
        takes = KINDS[kind].fields if kind in KINDS and not self.wild() else tuple(FIELDS)
        out: dict[str, Any] = {n: self.num(*FIELDS[n]) for n in takes if n in FIELDS}
        out = {n: v for n, v in out.items() if self.maybe()}
        if "closed_back" in takes and self.maybe():
            out["closed_back"] = self.maybe()
        if "blobs" in takes and self.maybe():
            out["blobs"] = self.draw(WILD) if self.wild() else self.draw(st.integers(1, 60))
        return out

    def obstacle(self) -> dict[str, Any]:
        kinds = [*KINDS, "sofa", ""] if self.wild() else list(KINDS)
        kind = self.draw(st.sampled_from(kinds))
        ob: dict[str, Any] = {"kind": kind, "x": self.num(-0.5, 5.5), "y": self.num(-2.5, 2.5)}
        ob |= {"size": self.size(kind), **self.kind_fields(kind)}
        if self.maybe():
            ob["yaw_deg"] = self.num(-360, 360)
        if self.maybe():
            ob["z"] = self.num(-0.5, 1.0)
        if self.maybe():
            ob["colour"] = [self.num(0, 1) for _ in range(3)]
        if self.maybe():
            ob["random"] = self.jitter()
        if self.maybe():
            ob["group"] = self.draw(st.sampled_from(["a", "b"]))
        return ob


@st.composite
def courses(draw: Callable[..., Any]) -> dict[str, Any]:
    """A course file as data (write it with tomli_w)."""
    d = Drawer(draw, draw(st.sampled_from([0.0, 0.0, 0.0, 0.02, 0.1, 0.5])))
    data: dict[str, Any] = {
        "name": "Bad Name" if d.wild() else draw(st.sampled_from(["prop", "prop-2"])),
        "setting": "moon" if d.wild() else draw(st.sampled_from(["indoor", "outdoor"])),
        "goal": {"x": d.num(-0.5, 5.5), "y": d.num(-2.5, 2.5), "random": d.jitter(("x", "y"))},
        "start": {"x": d.num(-0.5, 1.0), "yaw_deg": d.num(-360, 360)},
        "obstacles": [d.obstacle() for _ in range(draw(st.integers(0, 6)))],
    }
    if d.maybe():
        data["bounds"] = [d.num(-3, -1), d.num(6, 9), d.num(-5, -3), d.num(3, 5)]
    if d.maybe():
        data["success_radius"] = d.num(0.1, 2.0)
    if d.maybe():
        data["budget_s"] = d.num(1, 3600)
    if d.maybe():
        data["random"] = d.jitter()
    return data


@st.composite
def obstacles_of_every_kind(draw: Callable[..., Any]) -> dict[str, Any]:
    """One obstacle of a drawn kind with sensible-ish size and fields, in an empty room."""
    d = Drawer(draw, 0.0)
    return {
        "name": "kind",
        "setting": "indoor",
        "bounds": [-5.0, 5.0, -5.0, 5.0],
        "goal": {"x": 4.0, "y": 0.0},
        "obstacles": [d.obstacle() | {"x": 0.0, "y": 0.0}],
    }


def loads_and_builds(spec: CourseFile, seed: int) -> None:
    """What the service does with a course: place it, map it as JSON, build its obstacles."""
    placed = place_seeded(spec, seed)
    json.dumps(placed.to_dict(), allow_nan=False)  # the map is strict JSON: no NaN footprints
    model = mujoco.MjSpec()
    for ob in placed.obstacles:
        add_obstacle(model, ob, np.random.default_rng(seed))
    model.compile()
