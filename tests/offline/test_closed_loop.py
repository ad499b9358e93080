"""The offline planner closed-loop in the paper's five MuJoCo courses, seeds 0-4 (it was tuned
on seeds 100-104). Prints the success rate and median skill time per course next to VLM-PC's.

The 25 episodes run once per session in two spawned worker processes (the machine's two cores);
each course's test then judges its five.
"""

from __future__ import annotations

import pytest

from tests.offline.closed_loop import BUDGET_S, COURSES, Episode, run_all, summary

SEEDS = list(range(5))
#: paper Table 1, VLM-PC (5 real trials): success rate, median seconds
PAPER_VLM_PC = {
    "indoor-1": (0.6, 46.7),
    "indoor-2": (0.8, 35.3),
    "outdoor-1": (0.6, 17.0),
    "outdoor-2": (0.6, 65.5),
    "outdoor-3": (0.6, 50.5),
}


@pytest.fixture(scope="module")
def episodes() -> dict[str, list[Episode]]:
    return run_all(list(COURSES), SEEDS)


@pytest.mark.slow
@pytest.mark.parametrize("course", COURSES)
def test_offline_planner_gets_through_the_course(
    course: str, episodes: dict[str, list[Episode]]
) -> None:
    runs = episodes[course]
    assert sorted(e.seed for e in runs) == SEEDS
    rate, median = summary(runs)
    paper_rate, paper_median = PAPER_VLM_PC[course]
    print(
        f"{course}: offline {rate:.0%} success, median {median:.1f} s "
        f"(paper VLM-PC {paper_rate:.0%}, {paper_median} s); "
        f"seeds ok: {[e.seed for e in runs if e.success]}"
    )
    assert all(e.seconds <= BUDGET_S + 1e-6 for e in runs)
    assert sum(e.success for e in runs) >= 3, f"{course}: {rate:.0%} success"
