"""A real-time sweep over named robots: `vlmpc eval --robots` with one robot, then with two.

Each run is the installed command as a user runs it: a robots file names N Go1 course
emulators on loopback (kind `emulator`), the sweep starts one worker per robot, and each
worker serves its trial's course emulator on its robot's ports and runs the trial as an
episode on that robot (Go1 driver over UDP, RGB-D camera over HTTP, in real time, scored by
the emulator's referee). The same trials (course, method, seeds) run in both; only the number
of robots differs. Prints each run's wall time and outcomes and the speed-up (one robot's wall
time over two robots'), then one JSON object on the last line. Never fails on timing.

    .venv/bin/python bench/robots_sweep.py [--course outdoor-3] [--trials 4] [--budget 30]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.realpath.robots import free_address, write_emulator_robots  # noqa: E402

VLMPC = str(Path(sys.executable).with_name("vlmpc"))


def sweep(folder: Path, robots: int, args: argparse.Namespace) -> dict[str, Any]:
    """One `vlmpc eval --robots` run over `robots` robots; its wall time and trials."""
    names = [f"emu-{i + 1}" for i in range(robots)]
    env = {k: v for k, v in os.environ.items() if not k.startswith("VLMPC_")}
    robots = write_emulator_robots(folder / "robots.toml", [(n, *free_address()) for n in names])
    env["VLMPC_ROBOTS_FILE"] = str(robots)
    out = folder / "out"
    command = [
        VLMPC, "eval", "--robots", ",".join(names), "--courses", args.course,
        "--methods", args.method, "--trials", str(args.trials), "--budget", str(args.budget),
        "--seed", str(args.seed), "--no-plots", "--out", str(out),
        "--data-dir", str(folder / "data"),
    ]  # fmt: skip
    began = time.monotonic()
    done = subprocess.run(command, capture_output=True, text=True, env=env, check=False)
    wall = time.monotonic() - began
    if done.returncode != 0:
        sys.exit(f"the sweep over {robots} robot(s) failed:\n{done.stderr[-2000:]}")
    trials = json.loads((out / "results.json").read_text("utf-8"))["trials"]
    return {
        "robots": robots,
        "wall_s": round(wall, 1),
        "trials": len(trials),
        "successes": sum(t["success"] for t in trials),
        "trial_wall_s": round(sum(t["wall_seconds"] for t in trials), 1),
        "per_robot": {name: sum(t["robot"] == name for t in trials) for name in names},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--course", default="outdoor-3")
    parser.add_argument("--method", default="offline")
    parser.add_argument("--trials", type=int, default=4)
    parser.add_argument("--budget", type=float, default=30.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    runs = []
    for robots in (1, 2):
        with tempfile.TemporaryDirectory(prefix=f"vlmpc-robots-sweep-{robots}-") as tmp:
            run = sweep(Path(tmp), robots, args)
        runs.append(run)
        print(
            f"{robots} robot(s): {run['wall_s']:.1f} s wall for {run['trials']} trials "
            f"({run['successes']} successes; trials' own wall time {run['trial_wall_s']:.1f} s; "
            f"per robot {run['per_robot']})"
        )
    one, two = runs
    speedup = one["wall_s"] / two["wall_s"] if two["wall_s"] else None
    print(f"speed-up, two robots over one: {speedup:.2f}x" if speedup else "speed-up: n/a")
    print(
        json.dumps(
            {
                "course": args.course,
                "method": args.method,
                "trials": args.trials,
                "budget_s": args.budget,
                "one_robot_wall_s": one["wall_s"],
                "two_robots_wall_s": two["wall_s"],
                "speedup": round(speedup, 2) if speedup else None,
                "one_robot_successes": one["successes"],
                "two_robots_successes": two["successes"],
                "load_avg_1m": round(os.getloadavg()[0], 2),
            }
        )
    )


if __name__ == "__main__":
    main()
