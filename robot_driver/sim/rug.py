"""Rugs and mats: flat, walkable, any colour, patterned — what breaks a floor-colour model.

A rug is a thin solid slab (at most `RUG_MAX_THICKNESS`, under every posture's step height, so
the robot walks onto it as onto the floor) in its colour, with its pattern drawn in `colour2` as
markings set into its top surface: `stripes` across its length, a `checker` of `RUG_CELL`
squares, a `border` round the edge, or `plain`.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from robot_driver.sim.obstacle_shapes import BOX, MARK_HALF, add_part, shade
from robot_driver.sim.placed import PlacedObstacle
from robot_driver.sim.robot_model import GROUP_DECOR

RUG_MAX_THICKNESS = 0.02  # metres: below the crawl step (0.04 m), so every posture walks on it
RUG_CELL = 0.25  # a checker square; stripes and the border are this wide too
PATTERNS = ("plain", "stripes", "checker", "border")


def rug(body: mujoco.MjsBody, ob: PlacedObstacle, rng: np.random.Generator) -> None:
    depth, width, thick = ob.size
    add_part(body, BOX, (0, 0, thick / 2), (depth / 2, width / 2, thick / 2), ob.colour)
    pattern = str(ob.param("pattern", "plain"))
    second = ob.param("colour2", None)
    rgb = list(second) if second is not None else shade(ob.colour, 0.6)[:3]
    for x, y, hx, hy in pattern_cells(pattern, depth, width):
        add_part(
            body,
            BOX,
            (x, y, thick - MARK_HALF),
            (hx, hy, 2 * MARK_HALF),
            rgb,
            group=GROUP_DECOR,
        )


def pattern_cells(
    pattern: str, depth: float, width: float
) -> list[tuple[float, float, float, float]]:
    """The pattern's marks as (x, y, half depth, half width) rectangles inside the rug."""
    cell = min(RUG_CELL, depth / 3, width / 3)
    if pattern == "stripes":  # bands across the rug (along local y), every other cell
        n = max(1, math.floor(depth / cell))
        return [
            (-depth / 2 + (k + 0.5) * depth / n, 0.0, depth / n / 4, width / 2)
            for k in range(1, n, 2)
        ]
    if pattern == "checker":
        nx, ny = max(1, math.floor(depth / cell)), max(1, math.floor(width / cell))
        cx, cy = depth / nx, width / ny
        return [
            (-depth / 2 + (i + 0.5) * cx, -width / 2 + (j + 0.5) * cy, cx / 2, cy / 2)
            for i in range(nx)
            for j in range(ny)
            if (i + j) % 2
        ]
    if pattern == "border":
        band = cell / 2
        return [(0.0, side * (width - band) / 2, depth / 2, band / 2) for side in (-1, 1)] + [
            (side * (depth - band) / 2, 0.0, band / 2, width / 2 - band) for side in (-1, 1)
        ]
    return []


def rug_parts(depth: float, width: float, pattern: str) -> int:
    """The slab and the pattern's marks."""
    return 1 + len(pattern_cells(pattern, depth, width))
