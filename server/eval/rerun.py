"""Re-running a verify plan's trials on this machine and comparing them with the file.

The trials run through the sweep's own machinery — `LocalPool` worker processes, each a
`TrialRuntime` on the service's episode runner, headless — with the sweep's progress view and
manifest, into a scratch data folder (a temporary one, removed afterwards, or `--out DIR` to
keep the re-run's database and frames for `vlmpc export`), so the database of the machine
being checked is not touched. Each re-run episode is read back as a sweep reads its episodes
(`load_records`) and compared with the recorded trial: success, steps, executed skill seconds
(to the file's 3 decimals) and the executed skill sequence.
"""

from __future__ import annotations

import asyncio
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

from rich.console import Console

from server.eval.local import LocalPool
from server.eval.machine import machine_info
from server.eval.plan import Manifest, SweepError, Trial, TrialOutcome
from server.eval.progress import SweepProgress
from server.eval.results import TrialRecord, load_records, open_sessions
from server.eval.sweep import ensure_database
from server.eval.verify import (
    DIFFERS,
    MATCH,
    NOT_FINISHED,
    SKIPPED,
    Outcome,
    TrialCheck,
    VerifyError,
    VerifyPlan,
    skill_word,
)
from server.settings import Settings

#: the re-run's manifest folder inside the scratch data folder
MANIFEST_FOLDER = "verify"


@contextmanager
def _scratch(out: Path | None) -> Iterator[Path]:
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        yield out.resolve()
        return
    with tempfile.TemporaryDirectory(prefix="vlmpc-verify-") as folder:
        yield Path(folder)


async def _records(
    settings: Settings, trials: list[Trial], manifest: Manifest
) -> list[TrialRecord]:
    async with open_sessions(settings) as sessions:
        return await load_records(sessions, trials, manifest.episode_ids(trials))


def _divergence(recorded: tuple[str, ...], rerun: tuple[str, ...]) -> str:
    for step, (a, b) in enumerate(zip(recorded, rerun, strict=False)):
        if a != b:
            return f"skills part at step {step}: recorded {a}, re-run {b}"
    return f"skills: recorded {len(recorded)} steps, re-run {len(rerun)}"


def judge(check: TrialCheck, outcome: TrialOutcome, record: TrialRecord | None) -> TrialCheck:
    """The check with its re-run's outcome: match, differs, or not finished."""
    if record is None or not outcome.done:
        why = outcome.reason or "no finished episode"
        return replace(check, status=NOT_FINISHED, reason=f"{outcome.state}: {why}")
    skills = tuple(skill_word(p.skill, p.magnitude) for p in record.path)
    rerun = Outcome(record.success, record.steps, record.skill_seconds, skills)
    differences = check.recorded.differences(rerun)
    reason = None
    if "skills" in differences and check.recorded.skills is not None:
        reason = _divergence(check.recorded.skills, skills)
    return replace(
        check,
        status=DIFFERS if differences else MATCH,
        rerun=rerun,
        differences=differences,
        reason=reason,
    )


def run_checks(
    plan: VerifyPlan, *, workers: int = 2, out: Path | None = None, console: Console | None = None
) -> list[TrialCheck]:
    """Re-run the plan's pending trials; every selected check, judged, in the file's order."""
    pending = plan.pending
    if not pending:
        return list(plan.checks)
    if workers < 1:
        raise VerifyError("--workers must be at least 1")
    trials = [c.trial for c in pending]
    with _scratch(out) as folder:
        settings = plan.settings.model_copy(update={"data_dir": folder})
        asyncio.run(ensure_database(settings))
        manifest = Manifest.open(folder / MANIFEST_FOLDER)
        lost = "no finished episode"
        with SweepProgress(manifest, len(trials), console=console, label="verify") as progress:
            try:
                ran = LocalPool(settings, workers).run(trials, progress)
            except SweepError as exc:  # every worker died; the manifest has what they finished
                ran, lost = [], str(exc)
        records = {r.trial.key: r for r in asyncio.run(_records(settings, trials, manifest))}
    outcomes = {o.key: o for o in ran}
    for key, record in records.items():  # finished, though the pool did not return it
        outcomes.setdefault(key, TrialOutcome(key, record.episode_id, record.state))
    judged = {
        c.position: judge(
            c,
            outcomes.get(c.trial.key, TrialOutcome(c.trial.key, None, "error", reason=lost)),
            records.get(c.trial.key),
        )
        for c in pending
    }
    return [judged.get(c.position, c) for c in plan.checks]


def totals(checks: list[TrialCheck]) -> dict[str, int]:
    count = {s: sum(1 for c in checks if c.status == s) for s in (MATCH, DIFFERS, NOT_FINISHED)}
    skipped = sum(1 for c in checks if c.status == SKIPPED)
    return {
        "trials": len(checks),
        "rerun": len(checks) - skipped,
        "matched": count[MATCH],
        "differed": count[DIFFERS],
        "not_finished": count[NOT_FINISHED],
        "skipped": skipped,
    }


def passed(checks: list[TrialCheck]) -> bool:
    """Every re-run trial matched (skipped ones do not count against it)."""
    return all(c.status in (MATCH, SKIPPED) for c in checks)


def verify_result(
    plan: VerifyPlan, checks: list[TrialCheck], here: dict[str, Any] | None = None
) -> dict[str, Any]:
    """What `vlmpc eval verify --json` prints as its last line (`here`: this machine, as
    `machine_info()` describes it)."""
    return {
        "file": str(plan.source),
        "ok": passed(checks),
        "totals": totals(checks),
        "machine": {"recorded": plan.recorded_machine, "here": here or machine_info()},
        "trials": [c.to_dict() for c in checks],
    }
