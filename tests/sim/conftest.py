"""Shared helpers for the sim tests: a robot factory and a runner for written skill plans."""

from __future__ import annotations

from collections.abc import AsyncIterator, Awaitable, Callable
from typing import Any

import pytest

from planner.skills import SkillTable, load_skill_table
from robot_driver.sim import SimRobot
from vlmpc_types import ExecutionResult, Magnitude, Skill, SkillCommand

SKILLS = {
    "W": Skill.WALK,
    "C": Skill.CRAWL,
    "K": Skill.CLIMB,
    "L": Skill.LEFT,
    "R": Skill.RIGHT,
    "B": Skill.BACKWARD,
}
MAGNITUDES = {"S": Magnitude.SMALL, "M": Magnitude.MEDIUM, "L": Magnitude.LARGE}
MakeRobot = Callable[..., Awaitable[SimRobot]]


@pytest.fixture(scope="session")
def table() -> SkillTable:
    return load_skill_table("paper")


def command(table: SkillTable, word: str) -> SkillCommand:
    """'CL' -> the paper's Crawl Large command."""
    return table.command(SKILLS[word[0]], MAGNITUDES[word[1]])


async def run_plan(robot: SimRobot, table: SkillTable, plan: str) -> list[ExecutionResult]:
    """Run skills written as 'CL WS' (Crawl Large, Walk Small); stops once the goal is reached."""
    results = []
    for word in plan.split():
        result = await robot.execute(command(table, word))
        results.append(result)
        if result.goal_reached:
            break
    return results


@pytest.fixture
async def make_robot() -> AsyncIterator[MakeRobot]:
    """Connected `SimRobot`s (nominal layout unless told), all closed after the test."""
    robots: list[SimRobot] = []

    async def make(course: str, seed: int = 0, **options: Any) -> SimRobot:
        options.setdefault("randomize", False)
        robot = SimRobot(course, seed, **options)
        await robot.connect()
        robots.append(robot)
        return robot

    yield make
    for robot in robots:
        await robot.close()
