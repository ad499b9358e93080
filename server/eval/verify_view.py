"""What `vlmpc eval verify` prints: the two machines, a Rich table of the trials, a summary.

One row per selected trial: its place in the file, its name (course, arm, trial number), seed,
the result (match, DIFFERS, not finished, skipped) and the recorded value of each compared
figure — success, steps, skill seconds, the executed skill sequence — with the re-run's beside
it (`recorded → re-run`, in red) where they differ. A note under the table says why a trial
was skipped, did not finish, or where its skill sequence parted.
"""

from __future__ import annotations

from typing import Any

from rich.markup import escape
from rich.table import Table

from server.eval.machine import machine_summary
from server.eval.verify import DIFFERS, MATCH, NOT_FINISHED, SKIPPED, Outcome, TrialCheck

RESULT_STYLE = {
    MATCH: "[green]match[/]",
    DIFFERS: "[bold red]DIFFERS[/]",
    NOT_FINISHED: "[bold red]not finished[/]",
    SKIPPED: "[dim]skipped[/]",
}


def machine_lines(recorded: dict[str, Any], here: dict[str, Any]) -> list[str]:
    """`recorded on: …` and `this machine: …`, one line each."""
    return [
        f"recorded on:  {machine_summary(recorded)}",
        f"this machine: {machine_summary(here)}",
    ]


def _cell(check: TrialCheck, field: str, shown: str, rerun_shown: str | None) -> str:
    if field in check.differences and rerun_shown is not None:
        return f"[red]{shown} → {rerun_shown}[/]"
    return shown


def _figures(outcome: Outcome) -> dict[str, str]:
    return {
        "success": "yes" if outcome.success else "no",
        "steps": str(outcome.steps),
        "skill_seconds": f"{outcome.skill_seconds:.3f}",
        "skills": "—" if outcome.skills is None else f"{len(outcome.skills)} skills",
    }


def verify_table(checks: list[TrialCheck], title: str) -> Table:
    table = Table(title=title, title_justify="left")
    for column in ("#", "trial", "seed", "result", "success", "steps", "skill s", "skills"):
        right = column in ("#", "seed", "steps", "skill s")
        table.add_column(column, justify="right" if right else "left", no_wrap=column != "trial")
    for check in checks:
        recorded = _figures(check.recorded)
        rerun = _figures(check.rerun) if check.rerun is not None else {}
        if check.rerun is not None and check.recorded.skills is not None:
            recorded["skills"] = "different" if "skills" in check.differences else "same"
            rerun["skills"] = recorded["skills"]
        cells = [
            _cell(check, f, recorded[f], rerun.get(f))
            for f in ("success", "steps", "skill_seconds")
        ]
        skills = recorded["skills"]
        t = check.trial
        table.add_row(
            str(check.position),
            escape(f"{t.course} {t.arm.label} #{t.index}"),
            f"{t.seed}" + (f" r{t.repeat}" if t.repeat else ""),
            RESULT_STYLE.get(check.status, check.status),
            *cells,
            f"[red]{skills}[/]" if "skills" in check.differences else skills,
        )
    return table


def note_lines(checks: list[TrialCheck]) -> list[str]:
    """`#3 outdoor-2 offline #0 (seed 0): why` for each trial with something to say."""
    return [f"#{c.position} {c.name}: {c.reason}" for c in checks if c.reason]


def summary_line(counts: dict[str, int], ok: bool) -> str:
    """`4 trials: 3 re-run, 3 match, 0 differ, 0 did not finish, 1 skipped — verified`."""
    verdict = "verified" if ok else "DIFFERENT on this machine"
    if ok and counts["rerun"] == 0:
        verdict = "nothing re-run"
    return (
        f"{counts['trials']} trials: {counts['rerun']} re-run, {counts['matched']} match, "
        f"{counts['differed']} differ, {counts['not_finished']} did not finish, "
        f"{counts['skipped']} skipped — {verdict}"
    )
