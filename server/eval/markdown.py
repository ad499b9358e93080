"""`results.md`: a sweep's figures as Markdown, in the paper's Table 1 layout and per course."""

from __future__ import annotations

import json

from server.eval import stats
from server.eval.cells import Row, course_title
from server.eval.cost import cost_markdown, cost_rows
from server.eval.plan import SweepSpec
from server.eval.results import TrialRecord


def _cell(value: float | None, suffix: str = "") -> str:
    return "—" if value is None else f"{value:g}{suffix}"


def success_text(row: Row) -> str:
    """`100% [57–100]`: the rate and its Wilson 95% interval, in per cent."""
    low, high = row.success_ci95
    return f"{row.success_pct:.0f}% [{100 * low:.0f}–{100 * high:.0f}]"


def median_text(row: Row) -> str:
    """`24.4 [18.0–30.1]`: the median time and its bootstrap 95% interval."""
    low, high = row.median_ci95
    return f"{row.median_s:.1f} [{low:.1f}–{high:.1f}]"


def _money(value: float | None) -> str:
    return "—" if value is None else f"${value:.4f}"


def robots_markdown(robots: tuple[str, ...], records: list[TrialRecord]) -> list[str]:
    """Which robot ran which trial, and each robot's share of the sweep."""
    out = [
        "",
        "## Robots",
        "",
        f"Trials spread over {', '.join(robots)}, one trial per robot at a time.",
        "",
        "| robot | trials | successes | skill time (s) | wall time (s) |",
        "|---|---:|---:|---:|---:|",
    ]
    for robot in robots:
        mine = [r for r in records if r.robot == robot]
        skill, wall = sum(r.skill_seconds for r in mine), sum(r.wall_seconds for r in mine)
        successes = sum(r.success for r in mine)
        out.append(f"| {robot} | {len(mine)} | {successes} | {skill:.1f} | {wall:.1f} |")
    out += ["", "| trial | robot | episode | outcome |", "|---|---|---|---|"]
    for r in records:
        trial = f"{r.trial.course} · {r.trial.arm.label} · seed {r.trial.seed}"
        outcome = "success" if r.success else r.end_reason or r.state
        out.append(f"| {trial} | {r.robot} | {r.episode_id[:8]} | {outcome} |")
    return out


def markdown(
    spec: SweepSpec,
    records: list[TrialRecord],
    rows: list[Row],
    averages: list[Row],
    cost_lines: list[str] | None = None,
) -> str:
    courses = [c for c in spec.courses if any(r.course == c for r in rows)]
    arms = list(dict.fromkeys(r.arm for r in rows))
    seeds = f"{spec.seed}–{spec.seed + spec.trials - 1}" if spec.trials > 1 else str(spec.seed)
    repeats = (
        f", each layout {spec.repeats} times with different planner seeds"
        if spec.repeats > 1
        else ""
    )
    with_pass = any(r.pass_k is not None for r in rows)
    with_eff = any(r.efficiency is not None for r in rows)
    with_usd = any(r.usd_per_episode is not None and r.arm.model for r in rows)
    out = [
        "# Sweep results",
        "",
        f"Courses {', '.join(spec.courses)}; methods {', '.join(spec.methods)}"
        + (f"; models {', '.join(spec.models)}" if spec.models else "")
        + f"; {spec.trials} trial(s) each (seeds {seeds}, the same layouts for every method"
        f"{repeats}); budget {spec.budget_s:g} s of executed skill time. Time is executed skill "
        f"seconds; a failure counts as the budget. {len(records)} episode(s), all in the "
        "database.",
        *(["", f"Suite: {json.dumps(spec.suite)}."] if spec.suite else []),
        "",
        "In brackets: 95% intervals — Wilson score for success rates, percentile bootstrap "
        f"({stats.RESAMPLES:,} resamples, seed {stats.SEED}) for median times.",
        "",
        "## Table 1 format",
        "",
        "| Method | "
        + " | ".join(f"{course_title(c)} avg / median (s) ↓, success %" for c in courses)
        + " |",
        "|---|" + "---|" * len(courses),
    ]
    index = {(r.course, r.arm): r for r in rows}
    for arm in arms:
        cells = []
        for c in courses:
            row = index.get((c, arm))
            cells.append(
                "—" if row is None else f"{row.avg_s:.1f} / {median_text(row)}, {success_text(row)}"
            )
        out.append(f"| {arm.label} | " + " | ".join(cells) + " |")
    extra = (["pass^k"] if with_pass else []) + (["efficiency"] if with_eff else [])
    extra += ["$/episode", "$/success"] if with_usd else []
    header = (
        "| method | {n} | avg (s) ↓ | median (s) ↓ [95% CI] | success (%) [95% CI] | "
        + "".join(f"{e} | " for e in extra)
        + "paper avg (s) | paper median (s) | paper success (%) |"
    )
    rule = "|---|---:|---:|---:|---:|" + "---:|" * len(extra) + "---:|---:|---:|"

    def line(row: Row, count: str) -> str:
        values = []
        if with_pass:
            values.append(
                "—" if row.pass_k is None else f"{100 * row.pass_k.value:.0f}% (k={row.pass_k.k})"
            )
        if with_eff:
            values.append("—" if row.efficiency is None else f"{row.efficiency:.2f}")
        if with_usd:
            values += [_money(row.usd_per_episode), _money(row.usd_per_success)]
        p = row.paper
        return (
            f"| {row.arm.label} | {count} | {row.avg_s:.1f} | {median_text(row)} "
            f"| {success_text(row)} | "
            + "".join(f"{v} | " for v in values)
            + f"{_cell(p.avg_s if p else None)} | {_cell(p.median_s if p else None)} "
            f"| {_cell(p.success_pct if p else None)} |"
        )

    out += ["", "## Per course, beside the paper (5 real trials each, GPT-4o)", ""]
    for c in courses:
        out += [f"### {course_title(c)}", "", header.format(n="trials"), rule]
        for row in (r for r in rows if r.course == c):
            out.append(line(row, str(row.trials)))
        out.append("")
    out += [
        "## Averages across courses",
        "",
        "Mean of the per-course figures; the intervals pool the arm's trials over its courses "
        "(the median's: a bootstrap within each course).",
        "",
        header.format(n="courses"),
        rule,
    ]
    out += [line(row, str(row.courses)) for row in averages]
    if spec.robots:
        out += robots_markdown(spec.robots, records)
    out += [
        "",
        "## Cost per episode",
        "",
        *(cost_lines if cost_lines is not None else cost_markdown(cost_rows(records))),
        "",
    ]
    out += [
        "## Plots",
        "",
        "![success and time per course and method](plots/summary.png)",
        "",
        "Trajectory maps, one per trial: `plots/trajectories/`; one sheet per course: "
        + ", ".join(f"[{c}](plots/course-{c}.png)" for c in courses)
        + ".",
        "",
    ]
    return "\n".join(out)
