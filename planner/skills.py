"""The skill table: skill + magnitude -> the low-level command held for a duration.

The table is data (TOML), not code. Two presets ship with vlmpc: `paper` (the Appendix table)
and `authors` (Backward and turns with a lowered body, as the authors' robot code ran them).
Users pass their own file by path. Validation errors name the field and the problem.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from vlmpc_types import Gait, Magnitude, Skill, SkillCommand
from vlmpc_types.datafiles import describe_validation_error, read_toml

PRESETS = ("paper", "authors")
DEFAULT_PRESET = "paper"

PerMagnitude = float | dict[Magnitude, float]


class SkillTableError(ValueError):
    """A skill table file that cannot be used; the message names the field."""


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


class _SkillTableFile(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str = Field(min_length=1)
    description: str = ""
    skills: dict[Skill, _SkillSpec]

    @field_validator("skills")
    @classmethod
    def _every_skill(cls, value: dict[Skill, _SkillSpec]) -> dict[Skill, _SkillSpec]:
        missing = [s.value for s in Skill if s not in value]
        if missing:
            raise ValueError(f"missing skills {missing}")
        return value


@dataclass(frozen=True, slots=True)
class SkillTable:
    """A validated table; `command(skill, magnitude)` gives the command to execute."""

    name: str
    description: str
    commands: dict[tuple[Skill, Magnitude], SkillCommand]

    def command(self, skill: Skill, magnitude: Magnitude) -> SkillCommand:
        return self.commands[(skill, magnitude)]

    def in_order(self) -> dict[tuple[Skill, Magnitude], SkillCommand]:
        """Every command, skills in `Skill` order and magnitudes in `Magnitude` order: the
        order the referee's search tries them in, so a generated course depends on it."""
        return {(s, m): self.command(s, m) for s in Skill for m in Magnitude}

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
        return cls(name=parsed.name, description=parsed.description, commands=commands)


def load_skill_table(name_or_path: str | Path = DEFAULT_PRESET) -> SkillTable:
    """Load a shipped preset by name (`paper`, `authors`) or a user's TOML file by path."""
    data, source = read_toml(
        name_or_path,
        package="planner",
        folder="data/skills",
        presets=PRESETS,
        kind="skill table",
        error=SkillTableError,
    )
    return SkillTable.from_mapping(data, source)
