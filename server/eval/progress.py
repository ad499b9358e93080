"""The sweep's observer: the manifest as trials start and end, and a Rich progress view.

The bar shows done / total, how many trials run now, the successes so far and an ETA from the
pace of finished trials; one line per finished trial goes above it (and is all that appears
when stderr is not a terminal, so logs and CI show the same facts).
"""

from __future__ import annotations

from types import TracebackType
from typing import Self

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from server.eval.plan import Manifest, Trial, TrialOutcome

REFRESH_S = 0.5


class SweepProgress:
    """Implements `SweepObserver`; `async`-free, used from the pool's waiting loop."""

    refresh_s = REFRESH_S

    def __init__(
        self,
        manifest: Manifest,
        total: int,
        already_done: int = 0,
        already_succeeded: int = 0,
        console: Console | None = None,
        label: str = "sweep",
    ) -> None:
        self.manifest = manifest
        self.console = console or Console(stderr=True)
        self.running = 0
        self.successes = already_succeeded
        self.count = 0
        self.errors = 0
        self._progress = Progress(
            TextColumn(f"[bold]{label}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("running {task.fields[running]}"),
            TextColumn("successes {task.fields[successes]}"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=self.console,
            transient=False,
        )
        self._task: TaskID = self._progress.add_task(
            "sweep", total=total, completed=already_done, running=0, successes=self.successes
        )

    def __enter__(self) -> Self:
        self._progress.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._progress.stop()

    def _update(self, advance: int = 0) -> None:
        self._progress.update(
            self._task, advance=advance, running=self.running, successes=self.successes
        )

    def started(self, trial: Trial, episode_id: str | None) -> None:
        if episode_id:
            self.manifest.record_started(trial, episode_id)
        self.running += 1
        self._update()

    def finished(self, trial: Trial, outcome: TrialOutcome) -> None:
        self.manifest.record_finished(trial, outcome)
        self.running = max(0, self.running - 1)
        self.count += 1
        if outcome.success:
            self.successes += 1
        mark = "[green]✓" if outcome.success else "[yellow]·" if outcome.done else "[red]✗"
        if not outcome.done:
            self.errors += 1
        episode = (outcome.episode_id or "-")[:8]
        self._progress.console.print(
            f"{mark}[/] {trial.course} {trial.arm.label} #{trial.index}: {outcome.state} "
            f"{outcome.skill_seconds:.1f} s, {outcome.steps} steps, "
            f"{outcome.wall_seconds:.1f} s wall (episode {episode})"
            + (f" — {outcome.reason}" if not outcome.done and outcome.reason else ""),
            highlight=False,
        )
        self._update(advance=1 if outcome.done else 0)

    def tick(self) -> None:
        self._update()
