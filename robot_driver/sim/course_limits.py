"""The ranges and limits of a course file: every number finite and in a range that means
something, and the course-wide rules (bounds, where start and goal lie, how big it gets).

A course comes from anyone who can upload one, and the service places, builds, renders and
maps it; a NaN, an infinity or a 1e308 that slips through fails much later (a map with a NaN
footprint, a MuJoCo model that does not compile, a renderer with zero pixels). docs/courses.md
lists the same numbers; every shipped and kept generated course sits well inside them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated

from pydantic import Field, StringConstraints

from robot_driver.sim.obstacle_rules import RuleError

WORLD_M = 50.0  # |x| and |y| of every position and of the map bounds
Z_M = (-1.0, 3.0)  # an obstacle's base height
MAX_YAW_DEG = 360.0
MAX_JITTER_M = 5.0
SUCCESS_RADIUS_M = (0.1, 2.0)
BUDGET_S = (1.0, 3600.0)
MIN_SPAN_M = 1.0  # bounds: each side at least this long
MAX_ASPECT = 10.0  # bounds: the longer side at most this many times the shorter
MAX_OBSTACLES = 200
MAX_PARTS = 3000  # MuJoCo geoms of all obstacles (outdoor-2, the largest shipped: 330)
MAX_EXAMPLES = 50
MAX_WITNESS_SKILLS = 1000
MAX_SEED = 2**63 - 1

Coord = Annotated[float, Field(ge=-WORLD_M, le=WORLD_M)]
Height = Annotated[float, Field(ge=Z_M[0], le=Z_M[1])]
Yaw = Annotated[float, Field(ge=-MAX_YAW_DEG, le=MAX_YAW_DEG)]
Unit = Annotated[float, Field(ge=0, le=1)]
JitterM = Annotated[float, Field(ge=0, le=MAX_JITTER_M)]
Seed = Annotated[int, Field(ge=0, le=MAX_SEED)]
#: A name shown on maps and in MuJoCo body names: one line, no control characters.
Label = Annotated[str, StringConstraints(max_length=64, pattern=r"^[^\x00-\x1f\x7f]*$")]
Title = Annotated[str, Field(max_length=200)]
Text = Annotated[str, Field(max_length=4000)]


def check_bounds(bounds: Sequence[float]) -> None:
    """xmin < xmax and ymin < ymax, each side at least MIN_SPAN_M, aspect at most MAX_ASPECT
    (the map is drawn from them: a sliver would be an image with no rows)."""
    xmin, xmax, ymin, ymax = bounds
    for index, (low, high, axis) in enumerate(((xmin, xmax, "x"), (ymin, ymax, "y"))):
        if high - low < MIN_SPAN_M:
            raise RuleError(
                f"bounds.{2 * index + 1}",
                f"bounds are [xmin, xmax, ymin, ymax]: {axis}max {high:g} must be at least "
                f"{MIN_SPAN_M:g} m above {axis}min {low:g}",
            )
    width, height = xmax - xmin, ymax - ymin
    if max(width, height) > MAX_ASPECT * min(width, height):
        raise RuleError(
            "bounds",
            f"the map is {width:g} x {height:g} m: one side may be at most {MAX_ASPECT:g} times "
            "the other",
        )


def check_inside(bounds: Sequence[float], field: str, x: float, y: float) -> None:
    """A point the map must show (start, goal, an example's viewpoint) lies inside `bounds`."""
    xmin, xmax, ymin, ymax = bounds
    if not (xmin <= x <= xmax and ymin <= y <= ymax):
        raise RuleError(
            field,
            f"({x:g}, {y:g}) lies outside the bounds [{xmin:g}, {xmax:g}, {ymin:g}, {ymax:g}]",
        )


def check_parts(counts: Sequence[int]) -> None:
    """All obstacles together add at most MAX_PARTS geoms (bushes and bamboo add many)."""
    total = sum(counts)
    if total > MAX_PARTS:
        biggest = max(range(len(counts)), key=counts.__getitem__)
        raise RuleError(
            "obstacles",
            f"the obstacles add {total} MuJoCo geoms, more than the {MAX_PARTS} allowed "
            f"(obstacle {biggest} adds {counts[biggest]}: bushes take two per 0.45 m square, "
            "bamboo two per stem)",
        )
