"""What the generator puts on the ground and in the sky besides the challenges: rugs and mats
of any colour and pattern along the corridor, and a sun of its own per course whose direction
and strength are drawn again per trial — so no generated floor is one known colour in one light.

Drawn after the challenges and the corridor, from the same RNG, so a challenge layout is the
one the seed gave before; the rugs go last in the obstacle list, where they shift no other
obstacle's per-trial draws.
"""

from __future__ import annotations

import colorsys
from typing import Any

from robot_driver.sim.generator_layout import Layout, rounded
from robot_driver.sim.rug import PATTERNS

RUGS = (1, 3)  # how many, inclusive
RUG_DEPTH, RUG_WIDTH = (0.6, 2.0), (0.5, 1.6)
RUG_THICKNESS = (0.01, 0.018)
#: per-trial ± ranges of the sun, in the course's [random]
LIGHT_JITTER = {"light_azimuth_deg": 180.0, "light_elevation_deg": 20.0, "light_intensity": 0.3}


def dull_colour(lay: Layout) -> list[float]:
    """Any hue, never as saturated as the toy (the offline planner finds it by colour)."""
    hue, sat, val = lay.rng.uniform(0, 1), lay.rng.uniform(0.1, 0.55), lay.rng.uniform(0.25, 0.8)
    return [rounded(c) for c in colorsys.hsv_to_rgb(hue, sat, val)]


def rugs(lay: Layout, far: float) -> None:
    """One to three rugs inside the corridor, from the start to the toy."""
    half = lay.width / 2
    count = int(lay.rng.integers(RUGS[0], RUGS[1] + 1))
    for k in range(count):
        depth = float(lay.rng.uniform(*RUG_DEPTH))
        width = float(lay.rng.uniform(RUG_WIDTH[0], min(RUG_WIDTH[1], lay.width - 0.6)))
        x = float(lay.rng.uniform(0.2, far - 0.6))
        y = float(lay.rng.uniform(-half + 0.3 + width / 2, half - 0.3 - width / 2))
        yaw = float(lay.rng.uniform(-20.0, 20.0))
        ob: dict[str, Any] = {
            "kind": "rug",
            "name": f"rug {k + 1}",
            "x": rounded(x),
            "y": rounded(y),
            "yaw_deg": rounded(yaw),
            "size": [rounded(depth), rounded(width), rounded(lay.rng.uniform(*RUG_THICKNESS))],
            "colour": dull_colour(lay),
            "pattern": str(lay.rng.choice(PATTERNS)),
            "colour2": dull_colour(lay),
        }
        lay.obstacles.append(ob)


def sun(lay: Layout) -> dict[str, float]:
    """The course's nominal sun (its `[light]`)."""
    return {
        "azimuth_deg": rounded(lay.rng.uniform(-180.0, 180.0)),
        "elevation_deg": rounded(lay.rng.uniform(35.0, 75.0)),
        "intensity": rounded(lay.rng.uniform(0.55, 0.95)),  # over ~1 the floor is fully lit
    }
