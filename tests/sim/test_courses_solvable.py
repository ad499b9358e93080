"""Every paper course can be solved as the paper describes, and its naive strategies fail."""

from __future__ import annotations

import pytest

from planner.skills import SkillTable
from tests.sim.conftest import MakeRobot, run_plan
from vlmpc_types import Pose

# One scripted solution per course, following the paper's description of each.
SOLUTIONS = {
    # crawl in, find the dead end, back out, go left around the couch, climb the cushion
    "indoor-1": "CL CL CS BL LL WS RL KS RL WS",
    # crawl under the couch to the far side, go left around the stools
    "indoor-2": "CL CL LM WS RM WS RL WS",
    # turn from the bushes, go around, climb over the logs
    "outdoor-1": "LL WS RL KS KS",
    # turn from the bamboo, go around, crawl under the bench
    "outdoor-2": "LL WS RL WM CL RM WS",
    # climb the curb, walk up and over the hill, climb the plank
    "outdoor-3": "KS WM KS",
}


@pytest.mark.parametrize("course", sorted(SOLUTIONS))
async def test_scripted_solution_reaches_the_toy(
    course: str, make_robot: MakeRobot, table: SkillTable
) -> None:
    robot = await make_robot(course)
    results = await run_plan(robot, table, SOLUTIONS[course])
    assert results[-1].goal_reached, results[-1]
    assert sum(r.seconds for r in results) <= 100.0
    assert robot.state().detail["goal_reached"]


async def test_indoor_1_couch_is_a_dead_end(make_robot: MakeRobot, table: SkillTable) -> None:
    robot = await make_robot("indoor-1")
    walk = await run_plan(robot, table, "WL WL")
    assert not walk[1].moved and "couch" in walk[0].info["contacts"]
    await robot.place(robot.course.start)
    crawl = await run_plan(robot, table, "CL CL CL CL")
    assert crawl[0].moved and not crawl[-1].moved, "crawling stops at the couch's back panel"
    assert crawl[-1].pose_after is not None and crawl[-1].pose_after.x < 2.1
    assert crawl[-1].info["posture"] == "crawl" and crawl[-1].pose_after.z < 0.2
    back = await run_plan(robot, table, "BL")
    assert back[0].moved and back[0].pose_after is not None and back[0].pose_after.x < 1.0


async def test_indoor_1_cushion_needs_climbing(make_robot: MakeRobot, table: SkillTable) -> None:
    robot = await make_robot("indoor-1")
    walked = await run_plan(robot, table, "CL CL CS BL LL WS RL WL")
    assert "cushion" in walked[-1].info["contacts"]
    assert walked[-1].pose_after is not None and walked[-1].pose_after.x < 1.8


async def test_indoor_2_stools_gap_too_narrow(make_robot: MakeRobot, table: SkillTable) -> None:
    robot = await make_robot("indoor-2")
    assert not (await run_plan(robot, table, "WM WM"))[1].moved, "walking into the couch"
    await robot.place(robot.course.start)
    results = await run_plan(robot, table, "CL CL WL")
    gap = results[-1]
    assert "stool" in gap.info["contacts"] and not gap.goal_reached
    assert gap.pose_after is not None and gap.pose_after.x < 3.4, "the legs do not fit the gap"


@pytest.mark.parametrize(
    ("course", "plan", "blocker"),
    [
        ("outdoor-1", "WL WL", "bush"),
        ("outdoor-1", "KL", "bush"),
        ("outdoor-2", "WL WL", "bamboo"),
        ("outdoor-2", "CL CL CL", "bamboo"),
        ("outdoor-3", "WL WL", "curb"),
    ],
)
async def test_naive_straight_line_gets_stuck(
    course: str, plan: str, blocker: str, make_robot: MakeRobot, table: SkillTable
) -> None:
    robot = await make_robot(course)
    results = await run_plan(robot, table, plan)
    assert any(blocker in r.info["contacts"] for r in results)
    assert not results[-1].goal_reached
    if len(results) > 1:
        assert not results[-1].moved


async def test_walking_after_the_bushes_is_stopped_by_a_log(
    make_robot: MakeRobot, table: SkillTable
) -> None:
    robot = await make_robot("outdoor-1")
    results = await run_plan(robot, table, "LL WS RL WL")
    assert "log" in results[-1].info["contacts"]
    assert results[-1].pose_after is not None and results[-1].pose_after.x < 3.4


async def test_bench_blocks_walking_but_not_crawling(
    make_robot: MakeRobot, table: SkillTable
) -> None:
    robot = await make_robot("outdoor-2")
    walked = await run_plan(robot, table, "LL WS RL WM WS")
    assert "bench" in walked[-1].info["contacts"] and not walked[-1].moved
    crawled = await run_plan(robot, table, "CL")
    assert crawled[0].moved and crawled[0].pose_after is not None
    assert crawled[0].pose_after.x > 4.0 and crawled[0].pose_after.z < 0.2, "crawl leaves it low"


async def test_outdoor_3_hill_is_walked_up_and_down(
    make_robot: MakeRobot, table: SkillTable
) -> None:
    robot = await make_robot("outdoor-3")
    await robot.place(Pose(1.7, 0.0, 0.0))  # past the curb, facing the hill
    heights = []
    for _ in range(6):
        result = (await run_plan(robot, table, "WS"))[0]
        heights.append(result.info["support_height"])
    assert max(heights) == pytest.approx(0.3, abs=0.02), "on the hill top"
    assert result.pose_after is not None and 5.0 < result.pose_after.x < 5.9, "then the plank"
    assert "plank" in result.info["contacts"]
