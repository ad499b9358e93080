"""The API's request and response models (strict: wrong types are rejected, not coerced).

Runner events embed the same step model, so the WebSocket and REST views of a step agree.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, model_validator

from server.db.models import Episode, Step
from vlmpc_types import Magnitude, Skill


def _as_utc(value: datetime) -> datetime:
    """SQLite hands back naive datetimes; every stored time is UTC."""
    return value if value.tzinfo is not None else value.replace(tzinfo=UTC)


UtcDatetime = Annotated[datetime, AfterValidator(_as_utc)]


def _whole(value: object) -> object:
    """A float with no fraction is the integer it names: JSON Schema's `integer` is a value,
    not a spelling, so `7.0` is as valid as `7` (a bool or a string still is not)."""
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


#: Makes an integer field of a strict model also take `7.0`, as its JSON Schema promises
#: (after the field's bounds in `Annotated[...]`, or the document loses them).
WHOLE = BeforeValidator(_whole)

#: The history policies `planner.history.HistoryPolicy.parse` reads: full, last-K,
#: budget[:TOKENS], compact[:K] (K and TOKENS positive), in the document and checked here.
HISTORY_PATTERN = (
    r"^(full|last-(k:?)?([1-9][0-9]{0,5})?|budget(:[1-9][0-9]{0,8})?"
    r"|compact([:-][1-9][0-9]{0,5})?)$"
)


class StrictModel(BaseModel):
    model_config = ConfigDict(strict=True, extra="forbid")


class EpisodeCreate(StrictModel):
    """What to run; every field may be left out and then comes from the settings' defaults."""

    robot: str | None = Field(
        default=None,
        min_length=1,
        max_length=32,
        description="The robot (GET /api/robots): sim, go1, emulator, go2, go2-emulator or a "
        "robots file's name.",
    )
    backend: str | None = Field(
        default=None, min_length=1, max_length=32, description="Another name for `robot`."
    )
    course: str | None = Field(
        default=None, min_length=1, max_length=64, description="Sim course, e.g. indoor-1."
    )
    location: str | None = Field(
        default=None, max_length=200, description="Real-world place (go1)."
    )
    method: str | None = Field(
        default=None, min_length=1, max_length=32, description="vlm-pc, offline, random, …"
    )
    model: str | None = Field(
        None, max_length=300, description="Model spec, e.g. openai:gpt-4o (VLM methods)."
    )
    history: str | None = Field(
        default=None,
        max_length=64,
        pattern=HISTORY_PATTERN,
        description="History policy: full, last-K, budget:TOKENS or compact:K.",
    )
    budget_s: float | None = Field(
        default=None, gt=0, le=3600, description="Skill-time budget (s)."
    )
    seed: Annotated[int, Field(ge=0, le=2**31 - 1), WHOLE] | None = None
    planner_seed: Annotated[int, Field(ge=0, le=2**31 - 1), WHOLE] | None = Field(
        default=None, description="Planner's seed (default: `seed`)."
    )
    task: str | None = Field(default=None, min_length=1, max_length=500)
    skill_table: str | None = Field(
        default=None, min_length=1, max_length=32, description="Skill table preset."
    )
    realtime: bool = Field(default=True, description="Sim at real-time pace (for watching).")
    override: bool = Field(default=False, description="Operator approves or replaces each skill.")
    success: Literal["detector", "referee", "operator"] | None = Field(
        default=None,
        description="Who ends it as a success (sim/emulator); go1: always the operator.",
    )
    max_tokens: Annotated[int, Field(ge=1, le=10**9), WHOLE] | None = Field(
        default=None, description="Cap on model tokens (default: settings)."
    )
    max_cost_usd: float | None = Field(
        default=None, gt=0, le=10**6, description="Cap on model cost, US $ (default: settings)."
    )
    max_images_per_request: Annotated[int, Field(ge=1, le=1000), WHOLE] | None = Field(
        default=None, description="Images per model request (history trimmed)."
    )

    @model_validator(mode="after")
    def _one_robot(self) -> EpisodeCreate:
        if self.robot and self.backend and self.robot != self.backend:
            raise ValueError(
                f"robot {self.robot!r} and backend {self.backend!r} differ: "
                "backend is another name for robot; send one"
            )
        return self

    def robot_name(self) -> str | None:
        return self.robot or self.backend


class OverrideToggle(StrictModel):
    enabled: bool


class OperatorDecision(StrictModel):
    """Override mode: approve the proposal, replace it with another skill, or skip (no motion)."""

    action: Literal["approve", "replace", "skip"]
    skill: Skill | None = Field(default=None, strict=False, description="e.g. Crawl")
    magnitude: Magnitude | None = Field(default=None, strict=False, description="e.g. Small")


class ErrorBody(BaseModel):
    detail: str


class Proposal(BaseModel):
    step: int
    skill: str | None
    magnitude: str | None
    reasoning: str


class ModelCallOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    attempt: int
    model: str | None
    reply: str
    latency_s: float
    usage: dict[str, Any]
    error: str | None


class StepOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    index: int
    started_at: UtcDatetime
    ended_at: UtcDatetime
    source: str
    proposed_skill: str | None
    proposed_magnitude: str | None
    skill: str | None
    magnitude: str | None
    progress: bool | None
    reasoning: str
    plan: list[Any]
    usage: dict[str, Any]
    error: str | None
    decide_seconds: float
    skill_seconds: float
    wall_seconds: float
    applied: dict[str, Any] | None
    pose_before: dict[str, Any] | None
    pose_after: dict[str, Any] | None
    stopped: bool
    moved: bool | None
    goal_reached: bool
    goal_seen: bool = False
    frame_sha256: str | None = None
    frame_url: str | None = None

    @classmethod
    def of(cls, step: Step) -> StepOut:
        out = cls.model_validate(step)
        if step.frame is not None:
            out.frame_sha256 = step.frame.sha256
            out.frame_url = f"/api/episodes/{step.episode_id}/steps/{step.index}/frame"
        return out


class StepDetail(StepOut):
    raw_reply: list[Any]
    model_calls: list[ModelCallOut]

    @classmethod
    def of_full(cls, step: Step) -> StepDetail:
        base = StepOut.of(step).model_dump()
        return cls(
            **base,
            raw_reply=list(step.raw_reply or []),
            model_calls=[ModelCallOut.model_validate(c) for c in step.model_calls],
        )


class EpisodeOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: str
    state: str
    end_reason: str | None
    success: bool
    created_at: UtcDatetime
    started_at: UtcDatetime | None
    ended_at: UtcDatetime | None
    backend: str = Field(description="The robot's kind: sim, go1, emulator, go2, go2-emulator.")
    robot: str = Field(description="The robot it ran on (a robots file's name, or its kind).")
    course: str | None
    location: str | None
    method: str
    model: str | None
    history: str | None
    skill_table: str
    task: str
    budget_s: float
    seed: int | None
    realtime: bool
    override: bool
    skill_seconds: float
    wall_seconds: float
    model_seconds: float
    step_count: int
    prompt_tokens: int
    completion_tokens: int
    live: bool = Field(default=False, description="A runner in this process drives it now.")
    pause_requested: bool = False
    pending: Proposal | None = Field(
        default=None, description="Override mode: awaiting the operator."
    )


class EpisodeDetail(EpisodeOut):
    steps: list[StepOut]

    @classmethod
    def of(cls, episode: Episode, steps: list[Step]) -> EpisodeDetail:
        base = EpisodeOut.model_validate(episode).model_dump()
        return cls(**base, steps=[StepOut.of(s) for s in steps])


class EpisodeList(BaseModel):
    episodes: list[EpisodeOut]
    limit: int
    offset: int


class MethodInfo(BaseModel):
    name: str
    uses_model: bool
    description: str
    default: bool = False


class BackendInfo(BaseModel):
    name: str = Field(description="The robot's name (a shipped backend's, or a robots file's).")
    kind: str = Field(description="The shipped backend it is one of.")
    physical: bool
    description: str
    available: bool
    courses: list[str]


class CourseInfo(BaseModel):
    name: str
    backend: str
    title: str = ""
    description: str = ""
    setting: str | None = None
    source: str | None = Field(default=None, description="shipped, folder or file.")
    origin: dict[str, Any] | None = Field(
        default=None, description="hand-written, or generated (generator version, seed)."
    )


class CourseMap(BaseModel):
    """What the dashboard draws: obstacle footprints, start, goal (world frame, metres)."""

    name: str
    data: dict[str, Any]


class ModelInfo(BaseModel):
    spec: str
    default: bool = False


class Health(BaseModel):
    """`ok`, or `unhealthy` (HTTP 503) while the database does not answer."""

    status: Literal["ok", "unhealthy"]
    version: str
    database: str
    revision: str | None
    active_episodes: int
