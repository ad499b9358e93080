"""The skill table: skill + magnitude -> the low-level command held for a duration.

The table is data (TOML), not code. Three presets ship with vlmpc: `paper` (the Appendix table),
`authors` (Backward and turns with a lowered body, as the authors' robot code ran them) and
`go2` (the Unitree Go2's sport mode, which cannot lower its body or raise its feet: Crawl and
Climb are not offered there). Users pass their own file by path. Validation errors name the
field and the problem.

A skill a robot cannot do is written `[skills.Crawl] offered = false, why = "..."`: the table
keeps the reason (`unavailable`), `offered` lists the rest, and `command()` of such a skill
raises `SkillNotOfferedError` — planners choose only from `offered`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from vlmpc_types import Gait, Magnitude, Skill, SkillCommand
from vlmpc_types.datafiles import describe_validation_error, read_toml

PRESETS = ("paper", "authors", "go2")
DEFAULT_PRESET = "paper"

PerMagnitude = float | dict[Magnitude, float]


class SkillTableError(ValueError):
    """A skill table file that cannot be used; the message names the field."""


class SkillNotOfferedError(KeyError):
    """A command asked of a skill the table does not offer (the robot cannot do it)."""


class _SkillSpec(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False)

    vx: PerMagnitude
    vy: PerMagnitude = 0.0
    yaw_speed: PerMagnitude = 0.0
    gait: Gait = Gait.TROT
    body_height: PerMagnitude = 0.0
    duration: PerMagnitude

    @field_validator("vx", "vy", "yaw_speed", "body_height", "duration")
    @classmethod
    def _all_magnitudes(cls, value: PerMagnitude) -> PerMagnitude:
        if isinstance(value, dict):
            missing = [m.value for m in Magnitude if m not in value]
            if missing:
                raise ValueError(f"missing magnitudes {missing}")
        return value

    @field_validator("duration")
    @classmethod
    def _positive_duration(cls, value: PerMagnitude) -> PerMagnitude:
        values = value.values() if isinstance(value, dict) else [value]
        if any(v <= 0 or v > 60 for v in values):
            raise ValueError("durations must be > 0 and <= 60 seconds")
        return value

    def at(self, name: str, magnitude: Magnitude) -> float:
        value: PerMagnitude = getattr(self, name)
        return float(value[magnitude] if isinstance(value, dict) else value)


class _NotOffered(BaseModel):
    """A skill the robot cannot do, and why (shown by `vlmpc skills show`)."""

    model_config = ConfigDict(extra="forbid")

    offered: Literal[False]
    why: str = Field(min_length=1)


class _SkillTableFile(BaseModel):
    """The file: entries with an `offered` key are moved to `not_offered` before validation,
    so a bad offered skill's error names its own fields (`skills.Walk.vx`)."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(min_length=1)
    description: str = ""
    skills: dict[Skill, _SkillSpec]
    not_offered: dict[Skill, _NotOffered] = Field(default_factory=dict)

    @model_validator(mode="before")
    @classmethod
    def _split_not_offered(cls, data: Any) -> Any:
        skills = data.get("skills") if isinstance(data, dict) else None
        if not isinstance(skills, dict):
            return data
        offered = {k: v for k, v in skills.items() if not (isinstance(v, dict) and "offered" in v)}
        not_offered = {k: v for k, v in skills.items() if k not in offered}
        return {**data, "skills": offered, "not_offered": not_offered}

    @model_validator(mode="after")
    def _every_skill(self) -> _SkillTableFile:
        missing = [s.value for s in Skill if s not in self.skills and s not in self.not_offered]
        if missing:
            raise ValueError(f"skills: missing skills {missing}")
        if not self.skills:
            raise ValueError("skills: no skill is offered")
        return self


@dataclass(frozen=True, slots=True)
class SkillTable:
    """A validated table; `command(skill, magnitude)` gives the command to execute."""

    name: str
    description: str
    commands: dict[tuple[Skill, Magnitude], SkillCommand]
    #: skills the robot cannot do, with the reason (none in the paper's tables)
    unavailable: Mapping[Skill, str] = field(default_factory=dict)

    @property
    def offered(self) -> tuple[Skill, ...]:
        """The skills a planner may choose, in `Skill` order."""
        return tuple(s for s in Skill if s not in self.unavailable)

    def offers(self, skill: Skill) -> bool:
        return skill not in self.unavailable

    def command(self, skill: Skill, magnitude: Magnitude) -> SkillCommand:
        why = self.unavailable.get(skill)
        if why is not None:
            raise SkillNotOfferedError(f"skill table {self.name!r} does not offer {skill}: {why}")
        return self.commands[(skill, magnitude)]

    def in_order(self) -> dict[tuple[Skill, Magnitude], SkillCommand]:
        """Every offered command, skills in `Skill` order and magnitudes in `Magnitude` order:
        the order the referee's search tries them in, so a generated course depends on it."""
        return {(s, m): self.command(s, m) for s in self.offered for m in Magnitude}

    @classmethod
    def from_mapping(cls, data: object, source: str = "<data>") -> SkillTable:
        try:
            parsed = _SkillTableFile.model_validate(data)
        except ValidationError as exc:
            raise SkillTableError(describe_validation_error(exc, source)) from exc
        commands = {
            (skill, magnitude): SkillCommand(
                skill=skill,
                magnitude=magnitude,
                vx=spec.at("vx", magnitude),
                vy=spec.at("vy", magnitude),
                yaw_speed=spec.at("yaw_speed", magnitude),
                gait=spec.gait,
                body_height=spec.at("body_height", magnitude),
                duration=spec.at("duration", magnitude),
            )
            for skill, spec in parsed.skills.items()
            for magnitude in Magnitude
        }
        unavailable = {skill: spec.why for skill, spec in parsed.not_offered.items()}
        return cls(
            name=parsed.name,
            description=parsed.description,
            commands=commands,
            unavailable=unavailable,
        )


def load_skill_table(name_or_path: str | Path = DEFAULT_PRESET) -> SkillTable:
    """Load a shipped preset by name (`paper`, `authors`, `go2`) or a user's TOML file by path."""
    data, source = read_toml(
        name_or_path,
        package="planner",
        folder="data/skills",
        presets=PRESETS,
        kind="skill table",
        error=SkillTableError,
    )
    return SkillTable.from_mapping(data, source)
