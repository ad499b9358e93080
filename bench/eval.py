"""Sweep throughput: the same small sweep with 1 and with 2 local worker processes.

Runs courses × (random, offline) × trials headless through `run_sweep` (the code behind
`vlmpc eval`), each worker count into its own fresh database, and prints wall seconds, episodes
per minute and the speed-up of 2 workers over 1 (whole sweep, worker start-up included), plus
the median episode wall time, the workers' CPU seconds per episode and the load average before
each run (other work on the machine takes cores from the sweep: read the speed-up beside it).
One JSON object on the last line. Never fails on timing.

    .venv/bin/python bench/eval.py [--courses indoor-1,outdoor-2] [--trials 3] [--budget 100]
"""

from __future__ import annotations

import argparse
import io
import json
import os
import resource
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from rich.console import Console

from server.eval.plan import SweepSpec
from server.eval.sweep import run_sweep
from server.settings import Settings


def sweep(spec: SweepSpec, workers: int, root: Path) -> dict[str, Any]:
    settings = Settings(data_dir=root / f"data-{workers}", database_url=None)
    cpu_before = _children_cpu()
    load = os.getloadavg()[0]
    started = time.perf_counter()
    result = run_sweep(
        settings,
        spec,
        root / f"out-{workers}",
        workers=workers,
        console=Console(file=io.StringIO()),
        plots=False,
    )
    wall = time.perf_counter() - started
    cpu = _children_cpu() - cpu_before
    episodes = result.ran
    return {
        "workers": workers,
        "episodes": episodes,
        "wall_seconds": wall,
        "episodes_per_minute": 60 * episodes / wall,
        "episode_wall_median_s": statistics.median(o.wall_seconds for o in result.outcomes),
        "successes": sum(o.success for o in result.outcomes),
        "worker_cpu_seconds_per_episode": cpu / max(episodes, 1),
        "load_average_before": load,
    }


def _children_cpu() -> float:
    """CPU seconds of this process's ended children (the joined worker processes)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--courses", default="indoor-1,outdoor-2")
    parser.add_argument("--methods", default="random,offline")
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--budget", type=float, default=100.0)
    args = parser.parse_args()
    spec = SweepSpec(
        courses=tuple(args.courses.split(",")),
        methods=tuple(args.methods.split(",")),
        trials=args.trials,
        budget_s=args.budget,
    )
    with tempfile.TemporaryDirectory(prefix="vlmpc-bench-eval-") as folder:
        runs = [sweep(spec, workers, Path(folder)) for workers in (1, 2)]
    one, two = runs
    speedup = one["wall_seconds"] / two["wall_seconds"]
    for run in runs:
        print(
            f"{run['workers']} worker(s): {run['episodes']} episodes in "
            f"{run['wall_seconds']:.1f} s = {run['episodes_per_minute']:.1f} episodes/min "
            f"(median episode {run['episode_wall_median_s']:.2f} s wall, "
            f"{run['worker_cpu_seconds_per_episode']:.2f} CPU s per episode in the workers, "
            f"load average {run['load_average_before']:.1f} before)"
        )
    print(f"speed-up with 2 workers: {speedup:.2f}x on {os.cpu_count()} CPUs")
    print(
        json.dumps(
            {
                "bench": "eval",
                "cpus": os.cpu_count(),
                "episodes": one["episodes"],
                "budget_s": args.budget,
                "wall_seconds": {str(r["workers"]): round(r["wall_seconds"], 2) for r in runs},
                "episodes_per_minute": {
                    str(r["workers"]): round(r["episodes_per_minute"], 1) for r in runs
                },
                "episode_wall_median_s": round(one["episode_wall_median_s"], 3),
                "worker_cpu_s_per_episode": {
                    str(r["workers"]): round(r["worker_cpu_seconds_per_episode"], 2) for r in runs
                },
                "load_average_before": {
                    str(r["workers"]): round(r["load_average_before"], 2) for r in runs
                },
                "speedup_2_workers": round(speedup, 2),
            }
        )
    )


if __name__ == "__main__":
    main()
