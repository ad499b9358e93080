"""What the camera sees is what is there: every drawn part of every obstacle kind collides as
drawn, except markings (seams, grain lines, cut ends) that stand at most 1 mm out of the surface
they mark, and the toy, which the robot may stand on.

Checked on the compiled world of every shipped course, of the course with one of each kind, and
of the 50 kept generated courses (rugs of every pattern), so a new builder that draws a part
outside what collides (as the stool's footrest bars once did, 0.23 m past the legs) fails here.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from robot_driver.sim.course import course_names, load_course, load_course_file
from robot_driver.sim.obstacles import KINDS
from robot_driver.sim.rug import PATTERNS
from robot_driver.sim.world import build_spec

DATA = Path(__file__).parent / "data"
EVERY_KIND = DATA / "every-kind.toml"
GENERATED = sorted(str(p) for p in (DATA / "generated").glob("*.toml"))
#: a marking may stand this far out of what collides (1 mm and float slack)
TOLERANCE_M = 0.0015


def body_frame_box(model: mujoco.MjModel, geom: int) -> tuple[np.ndarray, np.ndarray]:
    """The geom's bounding box in its body's frame (min corner, max corner)."""
    centre, half = model.geom_aabb[geom, :3], model.geom_aabb[geom, 3:]
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, model.geom_quat[geom])
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    corners = (centre + signs * half) @ rotation.reshape(3, 3).T + model.geom_pos[geom]
    return corners.min(axis=0), corners.max(axis=0)


def drawn_outside_what_collides(model: mujoco.MjModel) -> list[str]:
    """Each visible, non-colliding obstacle geom not inside a colliding geom of its body."""
    found = []
    for body in range(model.nbody):
        name = model.body(body).name
        if not name.startswith("ob_"):
            continue
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body]
        solid = [body_frame_box(model, g) for g in geoms if model.geom_contype[g]]
        for g in geoms:
            if model.geom_contype[g] or model.geom_rgba[g, 3] == 0:
                continue
            low, high = body_frame_box(model, g)
            if not any(
                np.all(low >= s_low - TOLERANCE_M) and np.all(high <= s_high + TOLERANCE_M)
                for s_low, s_high in solid
            ):
                found.append(f"{name}: geom {g} spans {low.round(3)}..{high.round(3)}")
    return found


@pytest.mark.parametrize("course", [*course_names(), str(EVERY_KIND), *GENERATED])
def test_every_drawn_part_collides_as_drawn(course: str) -> None:
    placed = load_course(course, seed=0)
    model = build_spec(placed, np.random.default_rng(0)).compile()
    assert drawn_outside_what_collides(model) == []


def test_the_courses_checked_have_every_kind_and_rug_pattern() -> None:
    files = [load_course_file(path) for path in (EVERY_KIND, *GENERATED)]
    obstacles = [ob for spec in files for ob in spec.obstacles]
    assert {ob.kind for ob in obstacles} == set(KINDS)
    assert {ob.pattern for ob in obstacles if ob.kind == "rug"} == set(PATTERNS)
