"""The offline planner closed-loop in the paper's five MuJoCo courses, seeds 0-4 (it was tuned
on seeds 100-104). Prints the success rate and median skill time per course next to VLM-PC's.

Courses where the planner does not yet reach 3 of 5 are marked strict xfail with the reason, so
the shortfall stays visible and the mark must go once the planner gets there.
"""

from __future__ import annotations

import pytest

from tests.offline.closed_loop import COURSES, run_episode, summary

SEEDS = range(5)
#: paper Table 1, VLM-PC (5 real trials): success rate, median seconds
PAPER_VLM_PC = {
    "indoor-1": (0.6, 46.7),
    "indoor-2": (0.8, 35.3),
    "outdoor-1": (0.6, 17.0),
    "outdoor-2": (0.6, 65.5),
    "outdoor-3": (0.6, 50.5),
}
SHORT = {
    "indoor-1": "the closed couch is rightly seen as a dead end, but going round it the robot "
    "meets the couch side at close range with no passable heading in view and turns to and fro",
    "indoor-2": "after crawling under the couch it stops 0.15 m from the stools; with 42-degree "
    "turns and a 69-degree view it rarely finds the 0.85 m passage on the left",
    "outdoor-3": "on some seeds the hill's ramp is judged a blocking obstacle (its first depth "
    "bins are not flat), so the robot detours instead of walking up",
}


@pytest.mark.slow
@pytest.mark.parametrize(
    "course",
    [
        pytest.param(c, marks=pytest.mark.xfail(strict=True, reason=SHORT[c])) if c in SHORT else c
        for c in COURSES
    ],
)
async def test_offline_planner_gets_through_the_course(course: str) -> None:
    episodes = [await run_episode(course, seed) for seed in SEEDS]
    rate, median = summary(episodes)
    paper_rate, paper_median = PAPER_VLM_PC[course]
    print(
        f"{course}: offline {rate:.0%} success, median {median:.1f} s "
        f"(paper VLM-PC {paper_rate:.0%}, {paper_median} s); "
        f"seeds ok: {[e.seed for e in episodes if e.success]}"
    )
    assert all(e.seconds <= 100.0 + 1e-6 for e in episodes)
    assert sum(e.success for e in episodes) >= 3, f"{course}: {rate:.0%} success"
