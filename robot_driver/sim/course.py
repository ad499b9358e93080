"""Courses as data: a TOML file -> a validated spec -> a placed course for one seed.

A course file names a start pose, the goal (the red chew toy), obstacles (kind, pose, size,
colour, kind-specific fields) and randomisation ranges (± jitter of x, y, yaw and colour). What
each kind takes and looks like is the kinds table's (`obstacles.KINDS`), not this module's.
Obstacles sharing a `group` move together, so a gap between stools keeps its width. Key
viewpoints (`[[examples]]`) carry the best command there, for VLM-PC+IC's labelled images.
Loading names the offending field and the rule on error (`CourseError`): every number is finite
and in range (`course_limits`), and each obstacle's size and fields fit its kind
(`obstacle_rules`), so a course that loads also places, builds and maps. Shipped courses live
in `robot_driver/sim/courses/`; `load_course` takes such a name or a path, `parse_course` the
text of one (an upload).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from robot_driver.sim import course_limits as lim
from robot_driver.sim.course_limits import Coord, JitterM, Label, Seed, Text, Title, Unit, Yaw
from robot_driver.sim.light import Light, LightJitter, LightSpec, draw_light
from robot_driver.sim.obstacle_rules import RuleError
from robot_driver.sim.obstacles import KINDS, KindFields, KindName, Length, check_kind_fields, parts
from robot_driver.sim.placed import PlacedObstacle
from vlmpc_types import Magnitude, Pose, Skill
from vlmpc_types.datafiles import parse_toml, read_toml

MAX_PROBLEMS = 10  # an error message lists at most this many


class CourseError(ValueError):
    """A course that cannot be used; the message names the file, the field and the rule.
    `field` is the first field at fault (`obstacles.2.size.2`), None for the file itself."""

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.field = field


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class GoalJitter(_Strict):
    """± ranges of the toy's position drawn per trial (metres); its heading is not drawn."""

    subject: ClassVar[str] = "the toy"
    x: JitterM = 0.0
    y: JitterM = 0.0

    @model_validator(mode="before")
    @classmethod
    def _only_what_is_drawn(cls, data: Any) -> Any:
        """An obstacle's jitter field here would be ignored: say so instead."""
        if isinstance(data, dict):
            for name in ("yaw_deg", "colour"):
                if name in data and name not in cls.model_fields:
                    drawn = ", ".join(cls.model_fields)
                    raise RuleError(
                        name, f"{name} is not drawn for {cls.subject}; its random takes {drawn}"
                    )
        return data


class StartJitter(GoalJitter):
    """± ranges of the start pose (metres, degrees)."""

    subject: ClassVar[str] = "the start"
    yaw_deg: Annotated[float, Field(ge=0, le=180)] = 0.0


class Jitter(StartJitter):
    """± ranges of an obstacle drawn per trial (metres, degrees, colour channel)."""

    colour: Annotated[float, Field(ge=0, le=0.5)] = 0.0


class CourseJitter(LightJitter, Jitter):
    """A course's `[random]`: every obstacle's default ranges, and the sun's."""


class StartSpec(_Strict):
    x: Coord = 0.0
    y: Coord = 0.0
    yaw_deg: Yaw = 0.0
    random: StartJitter = StartJitter()


class GoalSpec(_Strict):
    x: Coord
    y: Coord
    yaw_deg: Yaw = 0.0
    random: GoalJitter = GoalJitter()


class _ObstacleBase(_Strict):
    """The fields every kind has."""

    kind: KindName
    name: Label = ""
    x: Coord
    y: Coord
    z: lim.Height = 0.0
    yaw_deg: Yaw = 0.0
    size: tuple[Length, Length, Length]
    colour: tuple[Unit, Unit, Unit] | None = None
    group: Label | None = None
    random: Jitter | None = None


class ObstacleSpec(KindFields, _ObstacleBase):
    """One obstacle: the fields every kind has, then the kinds' own (`obstacles.KindFields`,
    listed second so that errors name fields in file order), checked against its kind."""

    @model_validator(mode="after")
    def _fields_fit_kind(self) -> ObstacleSpec:
        check_kind_fields(self.kind, self.size, self)
        return self


class ExampleSpec(_Strict):
    """A key viewpoint and the best command(s) there (one or two skills)."""

    best: list[Skill] = Field(min_length=1, max_length=2)
    x: Coord
    y: Coord
    yaw_deg: Yaw = 0.0
    posture: Literal["walk", "crawl", "climb"] = "walk"
    note: Title = ""

    @field_validator("best", mode="before")
    @classmethod
    def _parse_skills(cls, value: Any) -> Any:
        if isinstance(value, list):
            return [Skill.parse(v) if isinstance(v, str) else v for v in value]
        return value


class OriginSpec(_Strict):
    """Where a course came from: written by hand, or by the generator (version + seed)."""

    kind: Literal["hand-written", "generated"] = "hand-written"
    generator_version: Seed | None = None
    seed: Seed | None = None
    challenges: list[Label] = Field(default_factory=list, max_length=16)


class WitnessSpec(_Strict):
    """A skill sequence a referee found to reach the toy, and the layout it was found for.

    `layout_seed` None means the nominal layout (no jitter); otherwise the seed an episode
    (and `vlmpc courses check --seed`) places the course with.
    """

    skills: list[Label] = Field(min_length=1, max_length=lim.MAX_WITNESS_SKILLS)
    skill_seconds: Annotated[float, Field(ge=0, le=lim.BUDGET_S[1])]
    layout_seed: Seed | None = None

    @field_validator("skills")
    @classmethod
    def _known_skills(cls, value: list[str]) -> list[str]:
        for text in value:
            words = text.split()
            if len(words) != 2:
                raise ValueError(f"{text!r} is not 'Skill Magnitude'")
            Skill.parse(words[0])
            Magnitude.parse(words[1])
        return value


class CourseFile(_Strict):
    name: str = Field(min_length=1, max_length=64, pattern=r"^[a-z0-9][a-z0-9-]*$")
    title: Title = ""
    description: Text = ""
    setting: Literal["indoor", "outdoor"]
    task: Title = "reach the red chew toy"
    success_radius: Annotated[
        float, Field(ge=lim.SUCCESS_RADIUS_M[0], le=lim.SUCCESS_RADIUS_M[1])
    ] = 0.4
    budget_s: Annotated[float, Field(ge=lim.BUDGET_S[0], le=lim.BUDGET_S[1])] = 100.0
    bounds: tuple[Coord, Coord, Coord, Coord] = (-1.0, 6.0, -3.0, 3.0)
    random: CourseJitter = CourseJitter()
    light: LightSpec = LightSpec()
    start: StartSpec = StartSpec()
    goal: GoalSpec
    obstacles: list[ObstacleSpec] = Field(default_factory=list, max_length=lim.MAX_OBSTACLES)
    examples: list[ExampleSpec] = Field(default_factory=list, max_length=lim.MAX_EXAMPLES)
    #: absent: a hand-written course
    origin: OriginSpec | None = None
    witness: WitnessSpec | None = None

    @model_validator(mode="after")
    def _course_rules(self) -> CourseFile:
        """The map bounds make sense and show start, goal and examples; the obstacles are not
        too many geoms to build."""
        lim.check_bounds(self.bounds)
        lim.check_inside(self.bounds, "start", self.start.x, self.start.y)
        lim.check_inside(self.bounds, "goal", self.goal.x, self.goal.y)
        for i, example in enumerate(self.examples):
            lim.check_inside(self.bounds, f"examples.{i}", example.x, example.y)
        lim.check_parts([parts(ob.kind, ob.size, ob) for ob in self.obstacles])
        return self

    @property
    def generated(self) -> bool:
        return self.origin is not None and self.origin.kind == "generated"


@dataclass(frozen=True, slots=True)
class Course:
    """A course placed for one seed: what the world builder and the dashboard map use."""

    name: str
    title: str
    description: str
    setting: str
    task: str
    start: Pose
    goal: Pose
    success_radius: float
    budget_s: float
    bounds: tuple[float, float, float, float]
    obstacles: tuple[PlacedObstacle, ...]
    examples: tuple[ExampleSpec, ...]
    seed: int | None
    light: Light

    def to_dict(self) -> dict[str, Any]:
        """JSON-able metadata for the dashboard's map."""
        return {
            "name": self.name,
            "title": self.title,
            "description": self.description,
            "setting": self.setting,
            "task": self.task,
            "seed": self.seed,
            "start": {"x": self.start.x, "y": self.start.y, "yaw": self.start.yaw},
            "goal": {"x": self.goal.x, "y": self.goal.y, "radius": self.success_radius},
            "budget_s": self.budget_s,
            "bounds": list(self.bounds),
            "obstacles": [o.to_dict() for o in self.obstacles],
            "light": self.light.to_dict(),
        }


def course_names() -> list[str]:
    """Names of the shipped courses, sorted."""
    folder = resources.files("robot_driver.sim") / "courses"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_course_file(name_or_path: str | Path) -> CourseFile:
    """Read and validate a course by shipped name or file path; CourseError names the field."""
    data, source = read_toml(
        name_or_path,
        package="robot_driver.sim",
        folder="courses",
        presets=course_names(),
        kind="course",
        error=CourseError,
    )
    return validate_course(data, source)


def parse_course(text: str, source: str = "course") -> CourseFile:
    """Validate a course file's text (an upload); CourseError names `source` and the field."""
    return validate_course(parse_toml(text, source, CourseError), source)


def validate_course(data: dict[str, Any], source: str) -> CourseFile:
    """The parsed file as a course, or CourseError listing each problem with its field."""
    try:
        return CourseFile.model_validate(data)
    except ValidationError as exc:
        problems = [_problem(error) for error in exc.errors()]
        listed = "; ".join(f"{field or '(file)'}: {why}" for field, why in problems[:MAX_PROBLEMS])
        if len(problems) > MAX_PROBLEMS:
            listed += f"; and {len(problems) - MAX_PROBLEMS} more"
        raise CourseError(f"{source}: {listed}", field=problems[0][0] or None) from exc


def _problem(error: Any) -> tuple[str, str]:
    """(field path, what is wrong): a rule's own field (`RuleError`) joins the path it was
    raised at (an obstacle's `size.2`), and its message stands without pydantic's prefix."""
    loc = [str(part) for part in error["loc"]]
    cause = error.get("ctx", {}).get("error")
    if isinstance(cause, RuleError):
        return ".".join([*loc, cause.field]), str(cause)
    return ".".join(loc), str(error["msg"])


def _draw(rng: np.random.Generator | None, half_range: float) -> float:
    return 0.0 if rng is None or half_range == 0 else float(rng.uniform(-half_range, half_range))


def place(spec: CourseFile, rng: np.random.Generator | None, seed: int | None = None) -> Course:
    """Draw one trial's layout; `rng=None` gives the nominal layout (no jitter)."""
    s = spec.start
    start = Pose(
        s.x + _draw(rng, s.random.x),
        s.y + _draw(rng, s.random.y),
        math.radians(s.yaw_deg + _draw(rng, s.random.yaw_deg)),
    )
    g = spec.goal
    goal = Pose(g.x + _draw(rng, g.random.x), g.y + _draw(rng, g.random.y), math.radians(g.yaw_deg))
    offsets: dict[str, tuple[float, float, float]] = {}
    placed = []
    for i, ob in enumerate(spec.obstacles):
        jitter = ob.random or spec.random
        key = ob.group or f"#{i}"
        if key not in offsets:
            offsets[key] = (_draw(rng, jitter.x), _draw(rng, jitter.y), _draw(rng, jitter.yaw_deg))
        dx, dy, dyaw = offsets[key]
        base = ob.colour or KINDS[ob.kind].colour
        colour = tuple(min(max(c + _draw(rng, jitter.colour), 0.0), 1.0) for c in base)
        placed.append(
            PlacedObstacle(
                index=i,
                kind=ob.kind,
                name=ob.name or ob.kind,
                x=ob.x + dx,
                y=ob.y + dy,
                z=ob.z,
                yaw=math.radians(ob.yaw_deg + dyaw),
                size=ob.size,
                colour=(colour[0], colour[1], colour[2]),
                params=ob.given(),
            )
        )
    return Course(
        name=spec.name,
        title=spec.title or spec.name,
        description=spec.description,
        setting=spec.setting,
        task=spec.task,
        start=start,
        goal=goal,
        success_radius=spec.success_radius,
        budget_s=spec.budget_s,
        bounds=spec.bounds,
        obstacles=tuple(placed),
        examples=tuple(spec.examples),
        seed=seed,
        light=draw_light(spec.light, spec.random, rng),  # drawn last: earlier draws keep
    )


def place_seeded(spec: CourseFile, seed: int | None) -> Course:
    """`spec` placed as an episode with `seed` places it; nominal for None."""
    return place(spec, None if seed is None else np.random.default_rng(seed), seed)


def load_course(
    name_or_path: str | Path, seed: int | None = None, rng: np.random.Generator | None = None
) -> Course:
    """Load and place a course: jittered by `rng` (or a fresh one from `seed`), nominal if both
    are None."""
    spec = load_course_file(name_or_path)
    if rng is None:
        return place_seeded(spec, seed)
    return place(spec, rng, seed)
