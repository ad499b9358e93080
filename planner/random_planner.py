"""The Random baseline: no model, a uniformly random skill each step.

The paper says it "randomly selects a skill and magnitude"; the authors' code always used
Small. `magnitude="uniform"` (default) follows the paper, a fixed `Magnitude` the code.
`skills` is what the robot's skill table offers (every skill by default; the Go2 has no Crawl or
Climb), so a random choice is never one the robot cannot do.
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from typing import Literal

from planner.base import Decision, Planner
from vlmpc_types import Magnitude, Observation, Skill

MagnitudePolicy = Literal["uniform"] | Magnitude


def parse_magnitude_policy(text: str) -> MagnitudePolicy:
    """`uniform`, or a magnitude name (`small`) for a fixed one."""
    if text.strip().lower() == "uniform":
        return "uniform"
    try:
        return Magnitude.parse(text)
    except ValueError:
        raise ValueError(
            f"random magnitude {text!r}: expected uniform or one of {[m.value for m in Magnitude]}"
        ) from None


class RandomPlanner(Planner):
    method = "random"
    uses_model = False

    def __init__(
        self,
        seed: int | None = None,
        magnitude: MagnitudePolicy = "uniform",
        skills: Sequence[Skill] = tuple(Skill),
    ) -> None:
        if not skills:
            raise ValueError("the random planner needs at least one skill")
        self.seed = seed
        self.magnitude = magnitude
        self.skills = tuple(skills)
        self._rng = random.Random(seed)

    def reset(self) -> None:
        self._rng = random.Random(self.seed)

    async def decide(self, observation: Observation) -> Decision:
        skill = self._rng.choice(self.skills)
        magnitude = (
            self._rng.choice(list(Magnitude)) if self.magnitude == "uniform" else self.magnitude
        )
        return Decision(
            skill=skill,
            magnitude=magnitude,
            reasoning=f"random choice (seed {self.seed}, magnitude {self.magnitude})",
        )
