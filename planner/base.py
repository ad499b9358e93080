"""The planner seam: (observation, the planner's own history) -> a decision.

Every method (VLM-PC and its ablations, random, the offline baseline) implements `Planner`, so
the episode runner treats them alike. A decision with `skill is None` is a no-motion step (the
model's reply could not be parsed, or the planner chose to wait); `error` says why.
"""

from __future__ import annotations

import abc
from dataclasses import asdict, dataclass, field
from typing import Any

from vlmpc_types import ExecutionResult, Magnitude, Observation, Skill


@dataclass(slots=True)
class Usage:
    """Token and image accounting for one decision (summed over its model calls)."""

    prompt_tokens: int = 0
    completion_tokens: int = 0
    cached_tokens: int = 0
    image_tokens: int | None = None
    images_sent: int = 0
    estimated_image_tokens: int = 0
    calls: int = 0

    def add(self, other: Usage) -> None:
        self.prompt_tokens += other.prompt_tokens
        self.completion_tokens += other.completion_tokens
        self.cached_tokens += other.cached_tokens
        if other.image_tokens is not None:
            self.image_tokens = (self.image_tokens or 0) + other.image_tokens
        self.images_sent += other.images_sent
        self.estimated_image_tokens += other.estimated_image_tokens
        self.calls += other.calls


@dataclass(slots=True)
class CallRecord:
    """One model call behind a decision: the first query or the corrective re-ask.

    `usage` holds what the provider reported plus the images the request carried and their
    estimated tokens; `dropped_images` is how many the history policy left out.
    """

    kind: str
    usage: Usage
    latency_s: float
    dropped_images: int = 0


@dataclass(slots=True)
class Decision:
    """What a planner decided at one step, with everything needed to audit it later."""

    skill: Skill | None
    magnitude: Magnitude | None
    progress: bool | None = None
    reasoning: str = ""
    plan: list[tuple[Skill, Magnitude]] = field(default_factory=list)
    raw: list[str] = field(default_factory=list)
    usage: Usage = field(default_factory=Usage)
    latency_s: float = 0.0
    error: str | None = None
    calls: list[CallRecord] = field(default_factory=list)

    @property
    def is_motion(self) -> bool:
        return self.skill is not None and self.magnitude is not None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form, spelled as the prompts spell skills ("Crawl", "Small")."""
        return {
            "skill": self.skill.value if self.skill else None,
            "magnitude": self.magnitude.value if self.magnitude else None,
            "progress": self.progress,
            "plan": [[s.value, m.value] for s, m in self.plan],
            "reasoning": self.reasoning,
            "raw": list(self.raw),
            "usage": asdict(self.usage),
            "latency_s": self.latency_s,
            "error": self.error,
            "calls": [asdict(call) for call in self.calls],
        }


class Planner(abc.ABC):
    """One episode's decision maker. Not shared between episodes: call `reset()` to reuse.

    `decide()` must be safe to cancel at any await (the runner cancels it when the operator
    stops the robot during a model call).
    """

    #: the method name users select (`vlm-pc`, `random`, `offline`, ...)
    method: str = ""
    #: True when decisions come from a vision-language model
    uses_model: bool = False

    @abc.abstractmethod
    async def decide(self, observation: Observation) -> Decision: ...

    def observe_result(self, result: ExecutionResult) -> None:  # noqa: B027 - optional hook
        """Told what was actually executed (it may differ from the decision: operator override,
        clamping, a stop). The default ignores it."""

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget the episode's history."""
