"""What each obstacle kind needs of its size and fields, so that its builder makes what the file
says, and how many MuJoCo geoms it adds.

A builder (`obstacle_shapes.py`) reads `size` as depth, width, height, except where a kind is
round: a log's height is its diameter (`size[0]`), a stool's width is its diameter. The
component it does not read must then equal the one it does, so `size = [0.3, 4.0, 0.1]` is an
error rather than a 30 cm log someone meant to be 10 cm. Parts of fixed size (a couch's arms
and back, a hill's crust, a bench's seat) need room inside the size, and a kind field that two
fields depend on (a seat above its gap) must agree with them; a builder handed less would ask
MuJoCo for a negative size and fail when the world is compiled, long after the course loaded.
Each rule raises `RuleError` naming the field it is about (`size.2`, `gap`, ...); rules see a
kind field the file leaves out at the builder's default (`obstacle_shapes.DEFAULTS`).

`parts` counts the geoms a kind adds (an upper bound where the builder draws some at random),
so a course that would take a long time to compile and render is refused when it loads.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from robot_driver.sim import obstacle_shapes as shapes
from robot_driver.sim import rug as rugs

Size = tuple[float, float, float]
Params = Mapping[str, Any]
Rule = Callable[[Size, Params], None]
Parts = Callable[[Size, Params], int]


class RuleError(ValueError):
    """A rule of an obstacle kind (or of a course) that a file breaks; `field` is the field's
    path below the object checked (`size.2`, `gap`, `bounds.1`)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


def _value(params: Params, name: str) -> float:
    return float(params.get(name, shapes.DEFAULTS[name]))


def _named(params: Params, name: str) -> str:
    """How a message names a kind field: itself, or as the default the file left it at."""
    value = _value(params, name)
    return f"{name} {value:g}" if name in params else f"the default {name} {value:g}"


def _same(value: float, reference: float) -> bool:
    return math.isclose(value, reference, rel_tol=1e-9, abs_tol=1e-9)


def no_rule(size: Size, params: Params) -> None:
    """A kind that reads all of its size and has no part of fixed size."""


def couch(size: Size, params: Params) -> None:
    depth, width, height = size
    gap, seat = _value(params, "gap"), _value(params, "seat_height")
    if depth <= shapes.COUCH_BACK:
        raise RuleError(
            "size.0", f"a couch is deeper than its {shapes.COUCH_BACK} m back: size[0] {depth:g}"
        )
    narrowest = 2 * shapes.COUCH_ARM + 0.08
    if width <= narrowest:
        raise RuleError(
            "size.1",
            f"a couch is wider than its two {shapes.COUCH_ARM} m arms and the cushions between "
            f"them: size[1] {width:g} must be above {narrowest:g}",
        )
    if "gap" in params and gap >= height:
        raise RuleError("gap", f"gap {gap:g} must be below the height {height:g}")
    if seat <= gap + shapes.COUCH_FRAME:
        raise RuleError(
            "seat_height" if "seat_height" in params else "gap",
            f"{_named(params, 'seat_height')} must be above {_named(params, 'gap')} and the "
            f"{shapes.COUCH_FRAME} m frame under the cushions",
        )
    if height <= seat + shapes.COUCH_BACK_TOP:
        raise RuleError(
            "size.2",
            f"the height size[2] {height:g} must be above {_named(params, 'seat_height')} and "
            f"the back cushions' {shapes.COUCH_BACK_TOP} m",
        )


def cushion(size: Size, params: Params) -> None:
    depth, width, height = size
    if height >= depth or height >= width:
        raise RuleError(
            "size.2",
            f"a cushion's edges are rounded with half its height: size[2] {height:g} must be "
            f"below its depth size[0] {depth:g} and width size[1] {width:g}",
        )
    if width <= 0.08:
        raise RuleError("size.1", f"a cushion's seam needs a width over 0.08 m: {width:g}")


def _round(kind: str, size: Size, index: int, what: str) -> None:
    """Size[0] is a round kind's diameter: `size[index]` (`what`) must say the same."""
    if not _same(size[index], size[0]):
        raise RuleError(
            f"size.{index}",
            f"a {kind} is round: size[0] is its diameter and {what}size[{index}] must equal it "
            f"({size[0]:g}), not {size[index]:g}",
        )


def stool(size: Size, params: Params) -> None:
    _round("stool", size, 1, "")
    height = size[2]
    if height <= shapes.STOOL_SEAT:
        raise RuleError(
            "size.2", f"a stool is taller than its {shapes.STOOL_SEAT} m seat: size[2] {height:g}"
        )


def log(size: Size, params: Params) -> None:
    _round("log", size, 2, "its height ")


def bench(size: Size, params: Params) -> None:
    depth, _, height = size
    gap = _value(params, "gap")
    if depth <= 0.06:
        raise RuleError("size.0", f"a bench's three seat slats need a depth over 0.06 m: {depth:g}")
    if gap + shapes.BENCH_SEAT >= height:
        raise RuleError(
            "gap" if "gap" in params else "size.2",
            f"{_named(params, 'gap')} must be below the height {height:g} by more than the "
            f"{shapes.BENCH_SEAT} m seat",
        )


def plank(size: Size, params: Params) -> None:
    if size[0] <= 0.02:
        raise RuleError("size.0", f"a plank's grain lines need a depth over 0.02 m: {size[0]:g}")


def hill(size: Size, params: Params) -> None:
    length, width, height = size
    top = _value(params, "top_length")
    if top >= length:
        raise RuleError(
            "top_length" if "top_length" in params else "size.0",
            f"{_named(params, 'top_length')} (the flat top) must be below the length size[0] "
            f"{length:g}: the ramps take the rest",
        )
    if height <= shapes.HILL_CRUST:
        raise RuleError(
            "size.2", f"a hill is taller than its {shapes.HILL_CRUST} m crust: size[2] {height:g}"
        )
    if width <= 0.02:
        raise RuleError("size.1", f"a hill's width must be over 0.02 m: {width:g}")


def rug(size: Size, params: Params) -> None:
    if size[2] > rugs.RUG_MAX_THICKNESS:
        raise RuleError(
            "size.2",
            f"a rug is flat: its thickness size[2] {size[2]:g} must be at most "
            f"{rugs.RUG_MAX_THICKNESS} m (under the robot's step, so it walks on it)",
        )


def fixed(count: int) -> Parts:
    """A kind that always adds `count` geoms (at most)."""

    def parts(size: Size, params: Params) -> int:
        return count

    return parts


def bush_parts(size: Size, params: Params) -> int:
    """The hull, a blob and a canopy blob per cell, and the extra blobs on top."""
    nx = max(1, math.ceil(size[0] / shapes.BUSH_CELL))
    ny = max(1, math.ceil(size[1] / shapes.BUSH_CELL))
    return 1 + 2 * nx * ny + int(_value(params, "blobs"))


def rug_parts(size: Size, params: Params) -> int:
    """The slab and its pattern's marks."""
    return rugs.rug_parts(size[0], size[1], str(params.get("pattern", "plain")))


def bamboo_parts(size: Size, params: Params) -> int:
    """A stem per grid cell, and leaves on some of them."""
    spacing = _value(params, "spacing")
    return 2 * max(1, round(size[0] / spacing)) * max(1, round(size[1] / spacing))
