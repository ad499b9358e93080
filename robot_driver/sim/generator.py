"""Course generator: new courses composed from the existing obstacle kinds, one per seed.

A course is a corridor along +x (walls indoors, hedges outdoors) crossed by a few *challenges*
(`generator_challenges.py`), each forcing one piece of reasoning, in a drawn order, laid out on
a drawing board of size ranges (`generator_layout.py`). Every draw comes from one RNG seeded by
(seed, candidate): the same seed and GENERATOR_VERSION give the same TOML bytes. `generate`
keeps only candidates the referee (`witness.check`) proves solvable and where every naive
strategy fails, and writes the witness into the file.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import tomli_w

from robot_driver.sim.course import CourseFile
from robot_driver.sim.generator_challenges import (
    CHALLENGE_BUILDERS,
    CHALLENGES,
    DESCRIPTIONS,
    hidden_goal,
)
from robot_driver.sim.generator_ground import LIGHT_JITTER, rugs, sun
from robot_driver.sim.generator_layout import RANGES, Layout, boundary, rounded
from robot_driver.sim.witness import CheckResult, Skills, check

GENERATOR_VERSION = 2  # 2: rugs, a sun per course and per trial; every drawn part collides
SETTINGS = ("indoor", "outdoor")
MAX_CANDIDATES = 12  # candidates tried per seed before giving up
LAYOUT_SEED = 0  # the layout the witness is found for: an eval's first trial (seed 0)
JITTER = {"x": 0.05, "y": 0.05, "yaw_deg": 2.0, "colour": 0.04}


class GeneratorError(RuntimeError):
    """No candidate for this seed passed the check; the message says why they failed."""


def compose(
    seed: int, candidate: int, setting: str | None = None, challenges: Sequence[str] | None = None
) -> dict[str, Any]:
    """One candidate course as TOML-ready data (not yet checked)."""
    rng = np.random.default_rng([GENERATOR_VERSION, seed, candidate])
    drawn = str(rng.choice(SETTINGS))  # drawn even when given: the same draws follow
    setting = setting or drawn
    if challenges is None:
        body = [str(c) for c in rng.permutation([c for c in CHALLENGES if c != "hidden-goal"])]
        count = int(rng.integers(2, 4))  # two or three challenges, the hidden goal included
        chosen = [*body[: count - 1], "hidden-goal"] if rng.uniform() < 0.4 else body[:count]
    else:
        chosen = list(challenges)
    lay = Layout(
        rng,
        setting,
        rounded(float(rng.uniform(*RANGES["corridor_width"]))),
        float(rng.uniform(*RANGES["first_x"])),
    )
    goal: tuple[float, float] | None = None
    for name in chosen:
        if name == "hidden-goal":
            goal = hidden_goal(lay)
            lay.x = goal[0]
            continue
        CHALLENGE_BUILDERS[name](lay)
        lay.x += float(rng.uniform(*RANGES["spacing"])) + (0.5 if name == "dead-end" else 0.0)
    if goal is None:
        lay.x += float(rng.uniform(*RANGES["goal_ahead"])) - RANGES["spacing"][0]
        half = lay.width / 2
        goal = (lay.x, float(np.clip(lay.line + rng.uniform(-0.4, 0.4), -half + 0.5, half - 0.5)))
    far = goal[0] + 1.0
    boundary(lay, far)
    rugs(lay, far)
    light = sun(lay)
    half = lay.width / 2
    name = f"gen{GENERATOR_VERSION}-{setting}-{seed}"
    if challenges is not None:  # not the seed's own draw: a name of its own
        name += "-" + "-".join(chosen)
    return {
        "name": name,
        "title": f"Generated {setting} course {seed}: {', '.join(chosen)}",
        "description": _describe(chosen, setting),
        "setting": setting,
        "success_radius": 0.4,
        "budget_s": 100.0,
        "bounds": [-1.2, rounded(far + 0.3), rounded(-half - 0.3), rounded(half + 0.3)],
        "random": {**JITTER, **LIGHT_JITTER},
        "light": light,
        "origin": {
            "kind": "generated",
            "generator_version": GENERATOR_VERSION,
            "seed": seed,
            "challenges": chosen,
        },
        "start": {"x": 0.0, "y": 0.0, "random": {"y": 0.05, "yaw_deg": 3.0}},
        "goal": {"x": rounded(goal[0]), "y": rounded(goal[1]), "random": {"x": 0.1, "y": 0.1}},
        "obstacles": lay.obstacles,
    }


def _describe(chosen: Sequence[str], setting: str) -> str:
    return f"A generated {setting} course: " + "; then ".join(DESCRIPTIONS[c] for c in chosen) + "."


@dataclass(frozen=True, slots=True)
class Generated:
    """A generated course file and how it was found."""

    text: str
    spec: CourseFile
    result: CheckResult
    candidates: int
    rejections: dict[str, int]


def rejection(result: CheckResult) -> str | None:
    """Why a checked candidate cannot be emitted (None: it can)."""
    if not result.solvable:
        return "no witness"
    failed = [name for name, reached in result.naive.items() if reached]
    return f"naive {'+'.join(failed)} reaches the toy" if failed else None


def generate(
    seed: int, skills: Skills, setting: str | None = None, challenges: Sequence[str] | None = None
) -> Generated:
    """The course for `seed`: the first candidate that is solvable and beats every naive
    strategy, with its witness (found for layout seed LAYOUT_SEED) written in."""
    for name in challenges or ():
        if name not in CHALLENGES:
            raise ValueError(f"unknown challenge {name!r}; choose from {list(CHALLENGES)}")
    if setting is not None and setting not in SETTINGS:
        raise ValueError(f"unknown setting {setting!r}; choose from {list(SETTINGS)}")
    rejections: Counter[str] = Counter()
    for candidate in range(MAX_CANDIDATES):
        data = compose(seed, candidate, setting, challenges)
        spec = CourseFile.model_validate(data)
        result = check(spec, skills, LAYOUT_SEED)
        why = rejection(result)
        if why is not None:
            rejections[why] += 1
            continue
        data["witness"] = {
            "skills": result.witness,
            "skill_seconds": result.witness_skill_seconds,
            "layout_seed": LAYOUT_SEED,
        }
        text = _header(seed) + tomli_w.dumps(data)
        return Generated(
            text, CourseFile.model_validate(data), result, candidate + 1, dict(rejections)
        )
    raise GeneratorError(
        f"seed {seed}: none of {MAX_CANDIDATES} candidates passed the check ({dict(rejections)})"
    )


def _header(seed: int) -> str:
    return (
        f"# Generated by `vlmpc courses generate --seed {seed}` (generator version "
        f"{GENERATOR_VERSION}).\n# Checked by the referee: solvable by the [witness] skills, and "
        "walking, climbing or crawling\n# straight ahead alone do not reach the toy.\n"
    )
