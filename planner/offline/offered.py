"""Keeping the offline planner to the skills its robot's table offers.

The rules (`strategy.py`) reason in the paper's six skills. On a robot whose table does not
offer some (the Go2 has no Crawl or Climb: `planner/data/skills/go2.toml`) a rule whose choice
needs one does not answer, so the next rule does; plan steps with such a skill are dropped. When
no rule is left, `substitute` gives the nearest offered skill: Walk for Climb (a robot without a
climbing gait still steps over what its own gait can), a turn for Crawl (go around).
"""

from __future__ import annotations

from dataclasses import replace

from planner.offline.choice import Choice, side_skill
from planner.skills import SkillTable
from vlmpc_types import Magnitude, Skill


def fit(choice: Choice, table: SkillTable) -> Choice | None:
    """`choice` with only offered plan steps, or None when its own skill is not offered."""
    if not table.offers(choice.skill):
        return None
    plan = [step for step in choice.plan if table.offers(step.skill)]
    follow = choice.follow
    if follow is not None and not table.offers(follow[0]):
        follow = None
    if len(plan) == len(choice.plan) and follow == choice.follow:
        return choice
    return replace(choice, plan=plan, follow=follow)


def substitute(choice: Choice, table: SkillTable, turn_side: int) -> Choice:
    """The nearest offered skill to a choice the table does not offer."""
    candidates: list[tuple[Skill, str]] = []
    if choice.skill is Skill.CLIMB:
        candidates.append((Skill.WALK, "this robot has no Climb; walk on, its gait steps over"))
    candidates.append((side_skill(turn_side or 1), "go around instead"))
    candidates += [(s, "the only skill left") for s in table.offered]
    for skill, why in candidates:
        if table.offers(skill):
            magnitude = choice.magnitude if skill is Skill.WALK else Magnitude.SMALL
            reason = f"{choice.reason}; but {choice.skill.value} is not offered: {why}"
            return Choice(skill, magnitude, reason)
    raise AssertionError("a skill table offers at least one skill")
