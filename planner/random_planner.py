"""The Random baseline: no model, a uniformly random skill each step.

The paper says it "randomly selects a skill and magnitude"; the authors' code always used
Small. `magnitude="uniform"` (default) follows the paper, a fixed `Magnitude` the code.
"""

from __future__ import annotations

import random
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

    def __init__(self, seed: int | None = None, magnitude: MagnitudePolicy = "uniform") -> None:
        self.seed = seed
        self.magnitude = magnitude
        self._rng = random.Random(seed)

    def reset(self) -> None:
        self._rng = random.Random(self.seed)

    async def decide(self, observation: Observation) -> Decision:
        skill = self._rng.choice(list(Skill))
        magnitude = (
            self._rng.choice(list(Magnitude)) if self.magnitude == "uniform" else self.magnitude
        )
        return Decision(
            skill=skill,
            magnitude=magnitude,
            reasoning=f"random choice (seed {self.seed}, magnitude {self.magnitude})",
        )
