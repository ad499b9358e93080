"""What each obstacle kind looks like: its parts as static MuJoCo geoms on the obstacle's body.

Every obstacle is one static body at its pose (x, y, yaw); `size` is its local bounding box
(depth along local x, width along local y, height). The robot meets an obstacle from local -x
when the obstacle's yaw is 0. A real VLM has to recognise these, so they are built from parts:
a couch has feet, a seat with a gap underneath, a back and arms; a bush is a clump of leaves.
Only the chew toy is saturated red; every other colour stays dull (the offline planner finds
the toy by colour). Which builder a kind uses is the kinds table's business (`obstacles.KINDS`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from robot_driver.sim.placed import PlacedObstacle
from robot_driver.sim.robot_model import GROUP_DECOR, GROUP_HULL, GROUP_SOLID, GROUP_WALL

Vec = Sequence[float]
BOX, CYL, SPHERE, CAPSULE, ELLIPSOID = (
    mujoco.mjtGeom.mjGEOM_BOX,
    mujoco.mjtGeom.mjGEOM_CYLINDER,
    mujoco.mjtGeom.mjGEOM_SPHERE,
    mujoco.mjtGeom.mjGEOM_CAPSULE,
    mujoco.mjtGeom.mjGEOM_ELLIPSOID,
)
TOY_RGB = (0.86, 0.05, 0.06)
#: What a builder uses for a kind field the course leaves out (`obstacle_rules` checks with it).
DEFAULTS = {"gap": 0.24, "seat_height": 0.45, "spacing": 0.2, "blobs": 2, "top_length": 0.6}
# Parts of fixed size, which the obstacle's size must leave room for (`obstacle_rules`).
COUCH_ARM, COUCH_BACK = 0.14, 0.2  # arm width, back depth
COUCH_FRAME = 0.12  # from the gap's top to the seat cushions' bottom
COUCH_BACK_TOP = 0.05  # the back cushions stop this far below the top
STOOL_SEAT = 0.05  # seat thickness
BUSH_CELL = 0.45  # one leafy blob (and one canopy blob) per cell this wide
BENCH_SEAT = 0.04  # seat slat thickness
HILL_CRUST = 0.1  # thickness of the ramps and the top
#: Drawn-only markings (seams, grain, cut ends) sit in the surface they mark and stand out of it
#: by this much at most: every other drawn part collides as drawn (the toy aside).
MARK_HALF = 0.001


def shade(rgb: Vec, factor: float) -> list[float]:
    """`rgb` lighter (factor > 1) or darker, as RGBA."""
    return [min(max(c * factor, 0.0), 1.0) for c in rgb] + [1.0]


def add_part(
    body: mujoco.MjsBody,
    kind: mujoco.mjtGeom,
    pos: Vec,
    size: Vec,
    rgb: Vec,
    group: int = GROUP_SOLID,
    quat: Vec | None = None,
) -> None:
    """One part of an obstacle: solid, hull and wall parts collide; decoration does not."""
    geom = body.add_geom(type=kind, pos=list(pos), size=list(size))
    geom.rgba = list(rgb) if len(rgb) == 4 else [*rgb, 1.0]
    geom.group = group
    collide = group in (GROUP_SOLID, GROUP_HULL, GROUP_WALL)
    geom.contype = geom.conaffinity = 1 if collide else 0
    geom.friction = [0.6, 0.005, 0.0001]
    if quat is not None:
        geom.quat = list(quat)
    if group == GROUP_HULL:
        geom.rgba = [0.0, 0.0, 0.0, 0.0]


def _horizontal_y() -> list[float]:
    """Quaternion laying a cylinder/capsule (axis z) along local y."""
    return [math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0]


def couch(body: mujoco.MjsBody, ob: PlacedObstacle, rng: np.random.Generator) -> None:
    """Seat over a gap (crawl under), back, arms; `closed_back` makes the space a dead end."""
    depth, width, height = ob.size
    gap = ob.param("gap", DEFAULTS["gap"])
    seat_top = ob.param("seat_height", DEFAULTS["seat_height"])
    rgb, arm, back = ob.colour, COUCH_ARM, COUCH_BACK
    base_top = gap + COUCH_FRAME  # frame + seat cushion bottom
    inner = width / 2 - arm
    add_part(
        body,
        BOX,
        (0, 0, (gap + base_top) / 2),
        (depth / 2, width / 2, (base_top - gap) / 2),
        shade(rgb, 0.8),
    )
    for side in (-1, 1):  # two seat cushions
        add_part(
            body,
            BOX,
            (-back / 2, side * inner / 2, (base_top + seat_top) / 2),
            ((depth - back) / 2, inner / 2 - 0.01, (seat_top - base_top) / 2),
            rgb,
        )
        add_part(
            body,
            BOX,
            (0, side * (width / 2 - arm / 2), (gap + seat_top + 0.15) / 2),
            (depth / 2, arm / 2, (seat_top + 0.15 - gap) / 2),
            shade(rgb, 0.9),
        )
        for fx in (-1, 1):  # feet
            add_part(
                body,
                CYL,
                (fx * (depth / 2 - 0.05), side * (width / 2 - 0.05), gap / 2),
                (0.025, gap / 2),
                (0.2, 0.17, 0.14),
            )
    back_bottom = 0.0 if ob.param("closed_back", False) else gap
    add_part(
        body,
        BOX,
        (depth / 2 - back / 2, 0, (back_bottom + height) / 2),
        (back / 2, width / 2, (height - back_bottom) / 2),
        shade(rgb, 0.92),
    )
    for side in (-1, 1):  # back cushions
        add_part(
            body,
            BOX,
            (depth / 2 - back - 0.06, side * inner / 2, (seat_top + height - COUCH_BACK_TOP) / 2),
            (0.06, inner / 2 - 0.02, (height - COUCH_BACK_TOP - seat_top) / 2),
            shade(rgb, 1.05),
        )


def cushion(body: mujoco.MjsBody, ob: PlacedObstacle, rng: np.random.Generator) -> None:
    """A floor cushion: a soft-edged slab, too high to walk over, low enough to climb."""
    depth, width, height = ob.size
    r = height / 2
    add_part(body, BOX, (0, 0, r), (depth / 2 - r, width / 2, r), ob.colour)
    for fx in (-1, 1):
        add_part(
            body,
            CAPSULE,
            (fx * (depth / 2 - r), 0, r),
            (r, width / 2 - r),
            ob.colour,
            quat=_horizontal_y(),
        )
    add_part(
        body,
        BOX,
        (0, 0, height - MARK_HALF),
        (0.01, width / 2 - 0.04, 2 * MARK_HALF),
        shade(ob.colour, 0.8),
        group=GROUP_DECOR,
    )


def stool(body: mujoco.MjsBody, ob: PlacedObstacle, rng: np.random.Generator) -> None:
    """A four-legged stool: a round seat on splayed legs with a footrest ring."""
    diameter, _, height = ob.size
    r = diameter / 2
    add_part(body, CYL, (0, 0, height - STOOL_SEAT / 2), (r, STOOL_SEAT / 2), ob.colour)
    for k in range(4):
        a = math.pi / 4 + k * math.pi / 2
        add_part(
            body,
            CYL,
            (0.8 * r * math.cos(a), 0.8 * r * math.sin(a), (height - STOOL_SEAT) / 2),
            (0.02, (height - STOOL_SEAT) / 2),
            shade(ob.colour, 0.7),
        )
    # the footrest ring: a bar from leg to leg on each side (tangent at angle a), solid
    leg_r = 0.8 * r
    for k in range(4):
        a = k * math.pi / 2
        add_part(
            body,
            BOX,
            (
                leg_r * math.cos(math.pi / 4) * math.cos(a),
                leg_r * math.cos(math.pi / 4) * math.sin(a),
                height * 0.35,
            ),
            (0.012, leg_r * math.sin(math.pi / 4), 0.01),
            shade(ob.colour, 0.7),
            quat=[math.cos(a / 2), 0, 0, math.sin(a / 2)],
        )


def bush(body: mujoco.MjsBody, ob: PlacedObstacle, rng: np.random.Generator) -> None:
    """A clump of leafy blobs over an invisible hull that blocks the robot."""
    depth, width, height = ob.size
    add_part(
        body,
        BOX,
        (0, 0, height / 2),
        (depth / 2, width / 2, height / 2),
        ob.colour,
        group=GROUP_HULL,
    )
    # leafy blobs on a jittered grid so the clump has no holes, plus `blobs` extra on top
    nx, ny = max(1, math.ceil(depth / BUSH_CELL)), max(1, math.ceil(width / BUSH_CELL))
    rx, ry = depth / nx * 0.75 + 0.05, width / ny * 0.75 + 0.05
    cells = [
        ((i + 0.5) * depth / nx - depth / 2, (j + 0.5) * width / ny - width / 2, False)
        for i in range(nx)
        for j in range(ny)
    ]
    extra = int(ob.param("blobs", DEFAULTS["blobs"]))
    cells += [
        (rng.uniform(-depth / 3, depth / 3), rng.uniform(-width / 3, width / 3), True)
        for _ in range(extra)
    ]
    for x, y, top in cells:
        rz = height * rng.uniform(0.35, 0.5)
        z = height - rz * rng.uniform(0.9, 1.1) if top else rz * rng.uniform(0.85, 1.0)
        jx, jy = rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05)
        tint = rng.uniform(0.8, 1.15)
        centre = (x + jx, y + jy, min(max(z, rz), height - rz))  # on the ground, under the top
        _leaves(body, ob, centre, (rx, ry, rz), shade(ob.colour, tint))
    for x, y, _ in cells[: nx * ny]:  # the upper canopy
        rz = height * 0.3
        tone = shade(ob.colour, rng.uniform(0.9, 1.2))
        _leaves(body, ob, (x, y, height - rz), (rx * 0.85, ry * 0.85, rz), tone)


def _leaves(body: mujoco.MjsBody, ob: PlacedObstacle, centre: Vec, radii: Vec, rgb: Vec) -> None:
    """One leafy blob, moved (or shrunk) inside the bush's hull: the leaves the camera sees are
    where the robot meets the bush, never outside it."""
    half = (ob.size[0] / 2, ob.size[1] / 2)
    inside = [min(r, h) for r, h in zip(radii[:2], half, strict=True)]
    xy = [min(max(c, -(h - r)), h - r) for c, r, h in zip(centre[:2], inside, half, strict=True)]
    add_part(body, ELLIPSOID, (*xy, centre[2]), (*inside, radii[2]), rgb, group=GROUP_DECOR)


def log(body: mujoco.MjsBody, ob: PlacedObstacle, rng: np.random.Generator) -> None:
    """A fallen log lying across the path (along local y), bark-brown with pale cut ends."""
    diameter, length, _ = ob.size
    r = diameter / 2
    add_part(body, CYL, (0, 0, r), (r, length / 2), ob.colour, quat=_horizontal_y())
    for side in (-1, 1):
        add_part(
            body,
            CYL,
            (0, side * (length / 2 - MARK_HALF), r),
            (r * 0.9, 2 * MARK_HALF),
            (0.62, 0.52, 0.38),
            group=GROUP_DECOR,
            quat=_horizontal_y(),
        )


def bamboo(body: mujoco.MjsBody, ob: PlacedObstacle, rng: np.random.Generator) -> None:
    """A stand of bamboo stems too close together to pass, with leaves on top."""
    depth, width, height = ob.size
    spacing = ob.param("spacing", DEFAULTS["spacing"])
    nx, ny = max(1, round(depth / spacing)), max(1, round(width / spacing))
    for i in range(nx):
        for j in range(ny):
            x = (i + 0.5) * depth / nx - depth / 2 + rng.uniform(-0.03, 0.03)
            y = (j + 0.5) * width / ny - width / 2 + rng.uniform(-0.03, 0.03)
            h = height * rng.uniform(0.75, 1.0)
            add_part(
                body, CYL, (x, y, h / 2), (0.025, h / 2), shade(ob.colour, rng.uniform(0.85, 1.1))
            )
            if rng.uniform() < 0.5:
                add_part(
                    body,
                    ELLIPSOID,
                    (x, y, h * rng.uniform(0.6, 0.95)),
                    (0.18, 0.12, 0.06),
                    (0.3, 0.5, 0.22),
                )


def bench(body: mujoco.MjsBody, ob: PlacedObstacle, rng: np.random.Generator) -> None:
    """A park bench: slatted seat over a gap (crawl under), end legs, a backrest."""
    depth, width, height = ob.size
    gap, seat = ob.param("gap", DEFAULTS["gap"]), BENCH_SEAT
    for k in range(3):
        x = -depth / 2 + (k + 0.5) * depth / 3
        add_part(
            body, BOX, (x, 0, gap + seat / 2), (depth / 6 - 0.01, width / 2, seat / 2), ob.colour
        )
    for side in (-1, 1):
        add_part(
            body,
            BOX,
            (0, side * (width / 2 - 0.04), gap / 2),
            (depth / 2, 0.03, gap / 2),
            (0.22, 0.23, 0.22),
        )
    if height > gap + 0.2:
        add_part(
            body,
            BOX,
            (depth / 2 - 0.02, 0, (gap + height) / 2 + 0.1),
            (0.02, width / 2, (height - gap) / 2 - 0.1),
            ob.colour,
        )
        for side in (-1, 1):
            add_part(
                body,
                BOX,
                (depth / 2 - 0.02, side * (width / 2 - 0.04), (gap + height) / 2),
                (0.025, 0.03, (height - gap) / 2),
                (0.22, 0.23, 0.22),
            )


def slab(body: mujoco.MjsBody, ob: PlacedObstacle, rng: np.random.Generator) -> None:
    """A box: curbs, wooden planks and walls differ by size and colour."""
    depth, width, height = ob.size
    group = GROUP_WALL if ob.kind == "wall" else GROUP_SOLID
    add_part(body, BOX, (0, 0, height / 2), (depth / 2, width / 2, height / 2), ob.colour, group)
    if ob.kind == "plank":
        for k in (-1, 1):
            add_part(
                body,
                BOX,
                (0, k * width / 4, height - MARK_HALF),
                (depth / 2 - 0.01, 0.004, 2 * MARK_HALF),
                shade(ob.colour, 0.75),
                group=GROUP_DECOR,
            )


def hill(body: mujoco.MjsBody, ob: PlacedObstacle, rng: np.random.Generator) -> None:
    """A dirt hill: a ramp up, a flat top, a ramp down (local x), as wide as `size[1]`."""
    length, width, height = ob.size
    top = ob.param("top_length", DEFAULTS["top_length"])
    ramp = (length - top) / 2
    slope = math.atan2(height, ramp)
    run = math.hypot(ramp, height)
    thick = HILL_CRUST
    add_part(body, BOX, (0, 0, height - thick / 2), (top / 2, width / 2, thick / 2), ob.colour)
    for side in (-1, 1):
        angle = side * slope  # rotation about y: the up ramp rises towards +x
        q = [math.cos(angle / 2), 0.0, math.sin(angle / 2), 0.0]
        cx = side * (top / 2 + ramp / 2) - side * math.sin(slope) * thick / 2
        cz = height / 2 - math.cos(slope) * thick / 2
        add_part(
            body, BOX, (cx, 0, cz), (run / 2, width / 2, thick / 2), shade(ob.colour, 0.95), quat=q
        )
    add_part(
        body,
        BOX,
        (0, 0, (height - thick) / 2),
        (top / 2, width / 2 - 0.01, (height - thick) / 2),
        shade(ob.colour, 0.85),
    )


def toy(body: mujoco.MjsBody, length: float = 0.24) -> None:
    """The red chew toy (the goal): a bone, visual only so the robot can stand on it."""
    r = 0.028
    add_part(
        body,
        CAPSULE,
        (0, 0, r),
        (r, length / 2 - 2 * r),
        TOY_RGB,
        group=GROUP_DECOR,
        quat=_horizontal_y(),
    )
    for side in (-1, 1):
        for dx in (-1, 1):
            add_part(
                body,
                SPHERE,
                (dx * r * 0.9, side * (length / 2 - r), 1.3 * r),
                (1.3 * r,),
                TOY_RGB,
                group=GROUP_DECOR,
            )
