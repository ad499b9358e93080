"""Prompt templates as data: which text each method sends, filled from the task.

A prompt file (TOML; the shipped one is `planner/data/prompts/paper.toml`) holds named text
parts and a `[methods.NAME]` table per model-based method saying which parts make its first
prompt, which part follows later images, how many final words its replies end in, and how often
the full instruction is re-sent. The task (goal object, robot description) fills the
placeholders, so another task needs no edit of prompt text.

A file names the actions it offers the model (`skills`, default all six). A skill table that
offers fewer (the Go2's `go2`: no Crawl, no Climb) is given the preset that offers exactly its
skills (`prompts_for_table`), and a reply naming any other action is a reply in the wrong
format (re-asked once, then a no-motion step).
"""

from __future__ import annotations

import functools
import re
import string
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from planner.errors import PromptError
from vlmpc_types import Skill
from vlmpc_types.datafiles import describe_validation_error, read_toml

PROMPT_PRESETS = ("paper", "go2")
DEFAULT_PROMPTS = "paper"
#: placeholders every text part may use
PLACEHOLDERS = frozenset(
    {"robot", "a_robot", "the_robot", "robot_description", "goal", "a_goal", "the_goal"}
    | {"body_offset"}
)
#: placeholders only one part may use, filled when it is sent
PART_PLACEHOLDERS = {
    "example": frozenset({"label"}),
    "goal_cut_short": frozenset({"skill", "seconds", "duration"}),
}


@dataclass(frozen=True, slots=True)
class Task:
    """What the robot is asked to do. Unset fields take the prompt file's defaults.

    `goal` is the object to reach, with or without an article ("the red chew toy", "red chew
    toy", "an orange ball"); `robot` the noun for the robot ("robot dog"); `robot_description`
    one or more sentences about it; `body_offset` how far its body reaches behind the camera.
    """

    goal: str | None = None
    robot: str | None = None
    robot_description: str | None = None
    body_offset: str | None = None


class _MethodSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")

    initial: list[str] = Field(min_length=1)
    successive: str | None = None
    words: Literal[2, 3] = 3
    reminder_every: int = Field(default=0, ge=0)
    examples: bool = False
    corrective: str


class _PromptFile(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str = Field(min_length=1)
    description: str = ""
    #: the actions the texts offer the model
    skills: list[Skill] = Field(default_factory=lambda: list(Skill), min_length=1)
    joiner: str = " "
    reminder_prefix: str = "As a reminder, "
    defaults: dict[str, str]
    text: dict[str, str]
    methods: dict[str, _MethodSpec] = Field(min_length=1)

    @model_validator(mode="after")
    def _references_and_placeholders(self) -> _PromptFile:
        missing_defaults = {"robot", "robot_description", "goal", "body_offset"} - set(
            self.defaults
        )
        if missing_defaults:
            raise ValueError(f"defaults: missing {sorted(missing_defaults)}")
        for required in ("examples_intro", "example", "image_omitted", "goal_cut_short"):
            if required not in self.text:
                raise ValueError(f"text: missing part {required!r}")
        for method, spec in self.methods.items():
            names = [*spec.initial, spec.corrective]
            if spec.successive is not None:
                names.append(spec.successive)
            for name in names:
                if name not in self.text:
                    raise ValueError(f"methods.{method}: no text part named {name!r}")
            if spec.successive is None and spec.reminder_every:
                raise ValueError(f"methods.{method}: reminder_every needs a successive prompt")
        for name, text in self.text.items():
            allowed = PLACEHOLDERS | PART_PLACEHOLDERS.get(name, frozenset())
            for field_name in _placeholders(text, f"text.{name}"):
                if field_name not in allowed:
                    raise ValueError(
                        f"text.{name}: unknown placeholder {{{field_name}}}; "
                        f"expected one of {sorted(allowed)}"
                    )
        return self


def _placeholders(text: str, where: str) -> set[str]:
    try:
        return {name for _, name, _, _ in string.Formatter().parse(text) if name is not None}
    except ValueError as exc:
        raise ValueError(f"{where}: bad braces ({exc})") from exc


_ARTICLE = re.compile(r"^(the|a|an)(\s+|$)", re.IGNORECASE)


def _bare(noun: str) -> str:
    return _ARTICLE.sub("", noun.strip())


def _indefinite(noun: str) -> str:
    return f"{'an' if noun[:1].lower() in 'aeiou' else 'a'} {noun}"


@dataclass(frozen=True, slots=True)
class MethodPrompts:
    """The filled-in texts one method sends. `initial_head` is the part before in-context
    examples (the task), `initial_tail` the rest; `initial` both joined."""

    method: str
    initial_head: str
    initial_tail: str
    successive: str | None
    reminder: str | None
    reminder_every: int
    words: int
    uses_examples: bool
    corrective: str
    examples_intro: str
    example_line: str
    image_omitted: str
    goal_cut_short: str
    joiner: str
    #: the actions the prompts offer; a reply naming another is re-asked
    skills: frozenset[Skill] = frozenset(Skill)

    @property
    def initial(self) -> str:
        return self.joiner.join(p for p in (self.initial_head, self.initial_tail) if p)

    @property
    def history(self) -> bool:
        """False for methods whose every query is a fresh conversation (No History)."""
        return self.successive is not None

    def example_text(self, label: str) -> str:
        return self.example_line.replace("{label}", label)

    def goal_cut_short_text(self, skill: str, seconds: float, duration: float) -> str:
        """The note that the goal detector stopped `skill` after `seconds` of `duration`."""
        return self.goal_cut_short.format(
            skill=skill, seconds=f"{seconds:.1f}", duration=f"{duration:.1f}"
        )


class PromptSet:
    """A validated prompt file; `for_method(name, task)` gives a method's filled-in texts."""

    def __init__(self, data: _PromptFile, source: str) -> None:
        self._data = data
        self.source = source

    @property
    def name(self) -> str:
        return self._data.name

    @property
    def methods(self) -> tuple[str, ...]:
        return tuple(self._data.methods)

    @property
    def skills(self) -> frozenset[Skill]:
        """The actions these prompts offer the model."""
        return frozenset(self._data.skills)

    def for_method(self, method: str, task: Task = Task()) -> MethodPrompts:
        spec = self._data.methods.get(method)
        if spec is None:
            raise PromptError(
                f"{self.source}: no prompts for method {method!r}; it has {list(self.methods)}"
            )
        values = self._values(task)

        def fill(name: str) -> str:
            return self._data.text[name].format_map(values).strip()

        joiner = self._data.joiner
        head, *tail = spec.initial
        initial_tail = joiner.join(fill(name) for name in tail)
        initial = joiner.join(p for p in (fill(head), initial_tail) if p)
        reminder = None
        if spec.reminder_every:
            reminder = self._data.reminder_prefix + initial[:1].lower() + initial[1:]
        # the per-part placeholders stay for when the part is sent
        later = {name: f"{{{name}}}" for names in PART_PLACEHOLDERS.values() for name in names}

        def fill_later(name: str) -> str:
            return self._data.text[name].format_map({**values, **later}).strip()

        return MethodPrompts(
            method=method,
            initial_head=fill(head),
            initial_tail=initial_tail,
            successive=fill(spec.successive) if spec.successive else None,
            reminder=reminder,
            reminder_every=spec.reminder_every,
            words=spec.words,
            uses_examples=spec.examples,
            corrective=fill(spec.corrective),
            examples_intro=fill("examples_intro"),
            example_line=fill_later("example"),
            image_omitted=fill("image_omitted"),
            goal_cut_short=self._data.text["goal_cut_short"]
            .format_map({**values, **later})
            .strip(),
            joiner=joiner,
            skills=self.skills,
        )

    def _values(self, task: Task) -> dict[str, str]:
        defaults = self._data.defaults
        robot = _bare(task.robot or defaults["robot"])
        goal = _bare(task.goal or defaults["goal"])
        description = (task.robot_description or defaults["robot_description"]).strip()
        body_offset = (task.body_offset or defaults["body_offset"]).strip()
        for name, value in (("goal", goal), ("robot", robot), ("body_offset", body_offset)):
            if not value or "\n" in value or len(value) > 200:
                raise PromptError(f"task {name} {value!r} must be a short phrase on one line")
        if len(description) > 2000:
            raise PromptError("task robot_description is longer than 2000 characters")
        return {
            "robot": robot,
            "a_robot": _indefinite(robot),
            "the_robot": f"the {robot}",
            "robot_description": description,
            "goal": goal,
            "a_goal": _indefinite(goal),
            "the_goal": f"the {goal}",
            "body_offset": body_offset,
        }


def prompts_for_table(offered: tuple[Skill, ...] | frozenset[Skill]) -> str | None:
    """The shipped preset whose prompts offer exactly `offered` (a skill table's), or None."""
    wanted = frozenset(offered)
    return next((name for name in PROMPT_PRESETS if _preset_skills(name) == wanted), None)


def default_prompts_for(offered: tuple[Skill, ...] | frozenset[Skill]) -> str:
    """The preset a table's model methods get unless told otherwise: the paper's for a table
    that offers every skill, else the one that offers exactly its skills (the paper's when
    none does; the planner then refuses it)."""
    if frozenset(offered) == frozenset(Skill):
        return DEFAULT_PROMPTS
    return prompts_for_table(offered) or DEFAULT_PROMPTS


@functools.cache
def _preset_skills(name: str) -> frozenset[Skill]:
    """The actions a shipped preset offers (its file is read once per process)."""
    return load_prompts(name).skills


def load_prompts(name_or_path: str | Path = DEFAULT_PROMPTS) -> PromptSet:
    """Load a shipped prompt preset by name (`paper`) or a user's TOML file by path."""
    raw, source = read_toml(
        name_or_path,
        package="planner",
        folder="data/prompts",
        presets=PROMPT_PRESETS,
        kind="prompt file",
        error=PromptError,
    )
    try:
        data = _PromptFile.model_validate(raw)
    except ValidationError as exc:
        raise PromptError(describe_validation_error(exc, source)) from exc
    return PromptSet(data, source)
