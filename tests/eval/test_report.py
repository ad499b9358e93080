"""The report's arithmetic and the sweep plan, on hand-made records (no simulator)."""

from __future__ import annotations

from pathlib import Path

import pytest

from server.eval.cost import cost_rows, percentile
from server.eval.paper import paper_average
from server.eval.plan import Arm, Manifest, SweepError, SweepSpec, Trial, TrialOutcome
from server.eval.report import average_rows, table_rows
from server.eval.results import TrialRecord


def record(course: str, method: str, index: int, success: bool, seconds: float) -> TrialRecord:
    trial = Trial(course, Arm(method), index, index, 100.0)
    return TrialRecord(
        trial,
        f"e{course}{method}{index}",
        "succeeded" if success else "timed_out",
        success,
        seconds,
        1.0,
        0.0,
        3,
        None,
    )


def test_a_failure_counts_as_the_budget() -> None:
    records = [
        record("indoor-2", "vlm-pc", 0, True, 12.0),
        record("indoor-2", "vlm-pc", 1, True, 30.0),
        record("indoor-2", "vlm-pc", 2, False, 64.0),  # timed out early: still the budget
    ]
    (row,) = table_rows(records, ["indoor-2"])
    assert (row.trials, row.successes) == (3, 2)
    assert row.avg_s == pytest.approx((12 + 30 + 100) / 3)
    assert row.median_s == 30.0
    assert row.success_pct == pytest.approx(200 / 3)
    assert (row.paper and row.paper.success_pct) == 80


def test_averages_are_the_mean_of_the_courses() -> None:
    records = [
        record("indoor-1", "random", 0, True, 20.0),
        record("indoor-1", "random", 1, False, 5.0),
        record("outdoor-1", "random", 0, False, 100.0),
    ]
    rows = table_rows(records, ["indoor-1", "outdoor-1"])
    (average,) = average_rows(rows)
    assert average.courses == 2 and average.trials == 3
    assert average.success_pct == pytest.approx((50 + 0) / 2)
    assert average.avg_s == pytest.approx(((20 + 100) / 2 + 100) / 2)


def test_the_papers_averages_are_its_headline_figures() -> None:
    def success(method: str, courses: list[str] | None = None) -> float | None:
        cell = paper_average(method, courses)
        return None if cell is None else cell.success_pct

    assert (success("vlm-pc"), success("no-multistep")) == (64, 36)
    assert success("vlm-pc+ic") is None  # run on two courses only
    assert success("vlm-pc+ic", ["indoor-2", "outdoor-1"]) == 100
    assert success("offline") is None


def test_plan_pairs_seeds_across_methods_and_models() -> None:
    spec = SweepSpec(
        courses=("indoor-1",),
        methods=("random", "vlm-pc"),
        models=("openai:a", "openai:b"),
        histories=("full", "last-3"),
        trials=2,
        seed=10,
    )
    trials = spec.plan({"vlm-pc"})
    assert len(trials) == 2 * (1 + 2 * 2)
    assert {t.seed for t in trials if t.index == 1} == {11}
    assert len({t.key for t in trials}) == len(trials)
    labels = {t.arm.label for t in trials}
    assert labels == {
        "random",
        "vlm-pc [a]",
        "vlm-pc [b]",
        "vlm-pc [a, last-3]",
        "vlm-pc [b, last-3]",
    }
    with pytest.raises(SweepError, match="give --models"):
        SweepSpec(courses=("indoor-1",), methods=("vlm-pc",)).plan({"vlm-pc"})


def test_manifest_keeps_finished_trials_and_ignores_a_torn_line(tmp_path: Path) -> None:
    spec = SweepSpec(courses=("indoor-1",), methods=("random",), trials=3)
    trials = spec.plan(set())
    manifest = Manifest.open(tmp_path)
    manifest.record_started(trials[0], "ep0")
    manifest.record_finished(trials[0], TrialOutcome(trials[0].key, "ep0", "timed_out"))
    manifest.record_started(trials[1], "ep1")
    manifest.record_finished(trials[1], TrialOutcome(trials[1].key, "ep1", "stopped"))
    manifest.record_started(trials[2], "ep2")
    with (tmp_path / "trials.jsonl").open("a", encoding="utf-8") as out:
        out.write('{"event": "finished", "key": "cut sh')
    again = Manifest.open(tmp_path)
    assert again.episode_ids(trials) == {trials[0].key: "ep0"}
    assert again.unfinished_started() == {trials[1].key: "ep1", trials[2].key: "ep2"}


def test_percentiles_and_cost_of_model_free_methods() -> None:
    assert percentile([], 95) == 0.0
    assert percentile([1.0, 2.0, 3.0, 4.0], 50) == 2.0
    assert percentile([float(i) for i in range(1, 101)], 95) == 95.0
    (row,) = cost_rows([record("indoor-1", "random", 0, False, 1.0)])
    assert (row.prompt_tokens, row.decisions, row.latency_p95_s) == (0, 0, 0.0)
