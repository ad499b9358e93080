"""The obstacle kinds: one table of what each kind is built with, its colour and its own fields.

A new kind is one row in `KINDS` (its builder in `obstacle_shapes.py`, its rules and geom count
in `obstacle_rules.py`, and any field of its own in `KindFields`); the course loader reads kind
names, default colours and field rules from here and holds no per-kind knowledge of its own.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any, Literal

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from robot_driver.sim import obstacle_rules as rules
from robot_driver.sim import obstacle_shapes as shapes
from robot_driver.sim.course_limits import Unit
from robot_driver.sim.obstacle_shapes import toy as toy  # the world builder adds the goal with it
from robot_driver.sim.placed import PlacedObstacle
from robot_driver.sim.rug import PATTERNS, rug

Builder = Callable[[mujoco.MjsBody, PlacedObstacle, np.random.Generator], None]
MAX_SIZE_M = 20.0  # every length of an obstacle: size components and kind fields
MIN_SIZE_M = 0.01  # smaller parts have no inertia MuJoCo accepts
Length = Annotated[float, Field(ge=MIN_SIZE_M, le=MAX_SIZE_M)]
SPACING_M = (0.08, 2.0)  # bamboo stems are 5 cm thick


class KindFields(BaseModel):
    """The course-file fields only some kinds take (`ObstacleKind.fields` says which)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    gap: Length | None = None  # the space under a seat (crawl through it)
    seat_height: Length | None = None
    closed_back: bool | None = None  # the back reaches the floor: a dead end underneath
    spacing: Annotated[float, Field(ge=SPACING_M[0], le=SPACING_M[1])] | None = None  # stems
    blobs: Annotated[int, Field(ge=1, le=60)] | None = None  # leafy blobs on top of a bush
    top_length: Length | None = None  # a hill's flat top
    pattern: Literal[PATTERNS] | None = None  # type: ignore[valid-type]  # a rug's
    colour2: tuple[Unit, Unit, Unit] | None = None  # a rug's pattern colour

    def given(self) -> dict[str, Any]:
        """The kind fields this obstacle sets (what its builder reads with `param`)."""
        values = {name: getattr(self, name) for name in KindFields.model_fields}
        return {name: value for name, value in values.items() if value is not None}


@dataclass(frozen=True, slots=True)
class ObstacleKind:
    """One kind: how it is built, its colour when a course gives none, the fields it takes,
    what its size and fields must satisfy, and how many geoms it adds."""

    build: Builder
    colour: tuple[float, float, float]
    parts: rules.Parts
    fields: tuple[str, ...] = ()
    check: rules.Rule = rules.no_rule
    #: Slopes walked up in every posture: the referee's map of what stops the robot skips it.
    sloped: bool = False


KINDS: dict[str, ObstacleKind] = {
    "couch": ObstacleKind(
        shapes.couch,
        (0.42, 0.46, 0.52),
        rules.fixed(12),
        ("gap", "seat_height", "closed_back"),
        rules.couch,
    ),
    "cushion": ObstacleKind(shapes.cushion, (0.55, 0.6, 0.45), rules.fixed(4), (), rules.cushion),
    "stool": ObstacleKind(shapes.stool, (0.55, 0.45, 0.33), rules.fixed(9), (), rules.stool),
    "bush": ObstacleKind(shapes.bush, (0.22, 0.42, 0.18), rules.bush_parts, ("blobs",)),
    "log": ObstacleKind(shapes.log, (0.36, 0.28, 0.2), rules.fixed(3), (), rules.log),
    "bamboo": ObstacleKind(shapes.bamboo, (0.55, 0.62, 0.3), rules.bamboo_parts, ("spacing",)),
    "bench": ObstacleKind(shapes.bench, (0.5, 0.4, 0.3), rules.fixed(8), ("gap",), rules.bench),
    "curb": ObstacleKind(shapes.slab, (0.62, 0.62, 0.6), rules.fixed(1)),
    "plank": ObstacleKind(shapes.slab, (0.72, 0.6, 0.42), rules.fixed(3), (), rules.plank),
    "wall": ObstacleKind(shapes.slab, (0.84, 0.82, 0.77), rules.fixed(1)),
    "hill": ObstacleKind(
        shapes.hill, (0.46, 0.38, 0.29), rules.fixed(4), ("top_length",), rules.hill, sloped=True
    ),
    "rug": ObstacleKind(rug, (0.5, 0.42, 0.36), rules.rug_parts, ("pattern", "colour2"), rules.rug),
}

if TYPE_CHECKING:
    KindName = str
else:  # the table's names as a Literal, so a course naming another kind is told every one
    KindName = Literal[tuple(KINDS)]


def check_kind_fields(kind: str, size: rules.Size, fields: KindFields) -> None:
    """RuleError (naming the field) when a field is set that `kind` does not take, or its size
    and fields break one of the kind's rules (`obstacle_rules`)."""
    allowed = KINDS[kind].fields
    given = fields.given()
    for name in given:
        if name not in allowed:
            takes = f"it takes {', '.join(allowed)}" if allowed else "it takes no fields of its own"
            raise rules.RuleError(name, f"field {name!r} does not apply to kind {kind!r} ({takes})")
    KINDS[kind].check(size, given)


def parts(kind: str, size: rules.Size, fields: KindFields) -> int:
    """How many MuJoCo geoms the obstacle adds (at most)."""
    return KINDS[kind].parts(size, fields.given())


def add_obstacle(spec: mujoco.MjSpec, ob: PlacedObstacle, rng: np.random.Generator) -> None:
    """Add one placed obstacle as a static body named after it."""
    body = spec.worldbody.add_body(name=f"ob_{ob.index}_{ob.name}", pos=[ob.x, ob.y, ob.z])
    body.quat = [math.cos(ob.yaw / 2), 0.0, 0.0, math.sin(ob.yaw / 2)]
    KINDS[ob.kind].build(body, ob, rng)
