"""The offline planner closed-loop in the paper's five MuJoCo courses, seeds 0-4 (it was tuned
on seeds 100-119), and on a small generated suite: the first ten of the generator's tuning
courses kept in tests/sim/data/generated (generator seeds 0-9, episode seed 0). Prints the
success rate and median skill time per course next to VLM-PC's.

The 35 episodes run once per session in two spawned worker processes (the machine's two cores);
each course's test then judges its five, the generated test its ten. The held-out figures
(generator seeds 1000-1999) come from `vlmpc eval`, see docs/offline-planner.md.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from robot_driver.sim.generator import GENERATOR_VERSION
from tests.offline.closed_loop import BUDGET_S, COURSES, Episode, run_all, summary

SEEDS = list(range(5))
GENERATED_DIR = Path(__file__).resolve().parents[1] / "sim" / "data" / "generated"
#: generator tuning seeds 0-9 (both settings), one episode each with episode seed 0
GENERATED = sorted(
    (
        p
        for p in GENERATED_DIR.glob(f"gen{GENERATOR_VERSION}-*.toml")
        if int(p.stem.rsplit("-", 1)[1]) < 10
    ),
    key=lambda p: int(p.stem.rsplit("-", 1)[1]),
)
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


@pytest.fixture(scope="module")
def generated() -> list[Episode]:
    runs = run_all([str(p) for p in GENERATED], [0])
    return [episode for course in runs.values() for episode in course]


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


@pytest.mark.slow
def test_offline_planner_gets_through_generated_courses(generated: list[Episode]) -> None:
    assert len(generated) == 10
    rate, median = summary(generated)
    failed = [Path(e.course).stem for e in generated if not e.success]
    print(
        f"generated seeds 0-9: offline {rate:.0%} success, median {median:.1f} s; failed {failed}"
    )
    assert all(e.seconds <= BUDGET_S + 1e-6 for e in generated)
    assert sum(e.success for e in generated) >= 7, f"generated: {rate:.0%} success ({failed})"
