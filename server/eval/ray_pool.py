"""Trials as Ray tasks (the optional `vlmpc[ray]` extra), on a cluster or a local Ray instance.

Each task runs one trial in a Ray worker process through the same `TrialRuntime` as the local
workers; Ray keeps its worker processes, so each one opens its runtime once (`BlockingRuntime`).
Every task writes to the database the settings name, so all workers must reach it: on one
machine the default SQLite file does, on a cluster give a shared PostgreSQL
(`VLMPC_DATABASE_URL`) and a data folder every node can see.

`address="local"` starts a private Ray instance with one CPU per worker and no dashboard, and
shuts it down afterwards; any other address is passed to `ray.init(address=...)`.
Ctrl-C cancels the tasks (force): their episodes stay open in the database until the next
`vlmpc serve` marks them interrupted, and a resumed sweep runs those trials again.
"""

from __future__ import annotations

import contextlib
import logging
import shutil
import tempfile
from collections import deque
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from server.eval.local import SweepObserver
from server.eval.plan import SweepError, Trial, TrialOutcome
from server.eval.runtime import BlockingRuntime
from server.settings import Settings

log = logging.getLogger(__name__)


def run_trial(settings: Settings, trial: Trial) -> TrialOutcome:
    """The Ray task body: one trial in this worker process's shared runtime."""
    return BlockingRuntime.shared(settings).run(trial)


class RayPool:
    def __init__(self, settings: Settings, address: str, workers: int) -> None:
        self.settings = settings
        self.address = address
        self.workers = workers
        self._temp_dir: Path | None = None

    def _init(self, ray: Any) -> bool:
        """Connect to (or start) Ray; True when this call started it and must shut it down."""
        if ray.is_initialized():
            return False
        if self.address == "local":
            # Ray's session folder holds Unix sockets, whose paths must stay short: /tmp, not
            # somewhere under the out folder.
            self._temp_dir = Path(tempfile.mkdtemp(prefix="vlmpc-ray-"))
            ray.init(
                num_cpus=self.workers,
                include_dashboard=False,
                log_to_driver=False,
                _temp_dir=str(self._temp_dir),
            )
        else:
            ray.init(address=self.address, log_to_driver=False)
        return True

    def run(self, trials: Iterable[Trial], observer: SweepObserver) -> list[TrialOutcome]:
        queue = deque(trials)
        if not queue:
            return []
        try:
            import ray
        except ImportError as exc:
            raise SweepError("--ray needs Ray: pip install 'vlmpc[ray]'") from exc
        started_here = self._init(ray)
        try:
            slots = max(1, int(ray.cluster_resources().get("CPU", self.workers)))
            task = ray.remote(num_cpus=1, max_retries=0)(run_trial)
            refs: dict[Any, Trial] = {task.remote(self.settings, t): t for t in queue}
            waiting = deque(refs.values())
            for _ in range(min(slots, len(waiting))):
                observer.started(waiting.popleft(), None)
            outcomes: list[TrialOutcome] = []
            try:
                while refs:
                    done, _ = ray.wait(list(refs), num_returns=1, timeout=observer.refresh_s)
                    if not done:
                        observer.tick()
                    for ref in done:
                        trial = refs.pop(ref)
                        outcome = self._result(ray, ref, trial)
                        outcomes.append(outcome)
                        observer.finished(trial, outcome)
                        if waiting:
                            observer.started(waiting.popleft(), None)
            except KeyboardInterrupt:
                for ref in refs:
                    with contextlib.suppress(Exception):
                        ray.cancel(ref, force=True)
                raise
            return outcomes
        finally:
            if started_here:
                ray.shutdown()
            if self._temp_dir is not None:
                shutil.rmtree(self._temp_dir, ignore_errors=True)
                self._temp_dir = None

    @staticmethod
    def _result(ray: Any, ref: Any, trial: Trial) -> TrialOutcome:
        try:
            outcome: TrialOutcome = ray.get(ref)
        except Exception as exc:  # a task that raised or a worker that died
            log.error("trial %s failed on Ray: %s", trial.key, exc)
            return TrialOutcome(trial.key, None, "error", reason=f"ray: {exc}")
        return outcome
