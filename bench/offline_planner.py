"""Decision time of the offline planner per step, at 320x240 and 640x480.

Synthetic head-camera frames (free path, wall, step, bench, toy; see tests/offline/synthetic.py)
are fed to one planner in turn, with a moving pose so the progress tracker and strategy memory
do their full work; at 320x240 also with the depth image withheld (`offline-rgb`, heights
judged from colour). Prints p50/p99/max per resolution and one JSON object on the last line.
`--sim COURSE` also replays a MuJoCo episode of that course (320x240 head frames, the map
filling as it goes); with `--no-depth` that episode is the colour-only planner's, recorded and
replayed without the depth image (real frames hold more colour edges than the synthetic ones).
Aim (issue 6): p99 <= 20 ms at 320x240. Never fails on timing.

    .venv/bin/python bench/offline_planner.py [--steps 300] [--sim indoor-1 ...] [--no-depth]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planner.offline import OfflinePlanner, OfflineSettings
from planner.skills import load_skill_table
from tests.offline import synthetic as syn
from vlmpc_types import ExecutionResult, Observation, Pose

SCENES = {
    "free": [],
    "wall": [syn.wall(0.9)],
    "step": [syn.step(0.9, 0.08)],
    "bench": [syn.overhang(0.8, underside=0.28)],
    "toy": [syn.toy(2.0)],
    "stools": [
        syn.Box(0.9, 1.2, 0.11, 0.5, 0.0, 0.45),
        syn.Box(0.9, 1.2, -0.5, -0.11, 0.0, 0.45),
    ],
}


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def run(width: int, height: int, steps: int, depth: bool = True) -> dict[str, float]:
    """Decision times over the synthetic scenes; `depth=False` withholds the depth image (the
    `offline-rgb` method: heights judged from colour)."""
    camera = syn.intrinsics(width, height)
    frames = [syn.observation(boxes, camera=camera) for boxes in SCENES.values()]
    planner = OfflinePlanner(None if depth else OfflineSettings(use_depth=False))
    for frame in frames:  # warm-up: first calls allocate
        planner.decide_sync(frame)
    planner.reset()
    times, cpu = [], []
    for i in range(steps):
        frame = frames[i % len(frames)]
        pose = Pose(0.1 * i, 0.0, 0.05 * (i % 7))
        seen = frame.depth if depth else None
        observation = Observation(frame.rgb, float(i), i, seen, pose, camera)
        started, started_cpu = time.perf_counter(), time.thread_time()
        planner.decide_sync(observation)
        times.append((time.perf_counter() - started) * 1000)
        cpu.append((time.thread_time() - started_cpu) * 1000)
    figures = figures_of(times)
    # CPU time of the deciding thread: what the decision costs, whatever else shares the cores
    figures["cpu_p50_ms"] = round(percentile(cpu, 0.5), 3)
    figures["cpu_p99_ms"] = round(percentile(cpu, 0.99), 3)
    return figures


def figures_of(times: list[float]) -> dict[str, float]:
    return {
        "p50_ms": round(percentile(times, 0.5), 3),
        "p99_ms": round(percentile(times, 0.99), 3),
        "max_ms": round(max(times), 3),
        "mean_ms": round(statistics.fmean(times), 3),
    }


def sim_settings(depth: bool) -> OfflineSettings | None:
    """The planner's settings for sim episodes: defaults, or the depth image withheld."""
    return None if depth else OfflineSettings(use_depth=False)


async def record(
    course: str, seed: int, depth: bool = True
) -> list[tuple[Observation, ExecutionResult]]:
    """One episode of the planner in the sim: each observation and the result that followed."""
    from robot_driver.sim import SimRobot

    table = load_skill_table("paper")
    planner = OfflinePlanner(sim_settings(depth))
    steps: list[tuple[Observation, ExecutionResult]] = []
    seconds = 0.0
    async with SimRobot(course, seed=seed) as robot:
        while seconds < 100.0:
            observation = await robot.observe()
            decision = planner.decide_sync(observation)
            assert decision.skill is not None and decision.magnitude is not None
            result = await robot.execute(table.command(decision.skill, decision.magnitude))
            planner.observe_result(result)
            steps.append((observation, result))
            seconds += result.seconds
            if result.goal_reached:
                break
    return steps


def replay(
    steps: list[tuple[Observation, ExecutionResult]], rounds: int, depth: bool = True
) -> dict[str, float]:
    """Decision times over `rounds` replays of a recorded episode (same decisions each time)."""
    planner = OfflinePlanner(sim_settings(depth))
    times = []
    for _ in range(rounds):
        planner.reset()
        for observation, result in steps:
            started = time.perf_counter()
            planner.decide_sync(observation)
            times.append((time.perf_counter() - started) * 1000)
            planner.observe_result(result)
    return figures_of(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--sim", action="append", default=[], help="also replay this course")
    parser.add_argument(
        "--no-depth", action="store_true", help="the sim episodes without depth (offline-rgb)"
    )
    parser.add_argument(
        "--seed", type=int, default=100, help="the sim episodes' seed (a tuning seed: 100)"
    )
    args = parser.parse_args()
    results: dict[str, dict[str, float]] = {}
    for width, height, depth in ((320, 240, True), (640, 480, True), (320, 240, False)):
        figures = run(width, height, args.steps, depth)
        name = f"{width}x{height}" + ("" if depth else " no depth")
        results[name] = figures
        print(
            f"{name}: decide p50 {figures['p50_ms']:.2f} ms, "
            f"p99 {figures['p99_ms']:.2f} ms, max {figures['max_ms']:.2f} ms "
            f"over {args.steps} steps (thread CPU time p50 {figures['cpu_p50_ms']:.2f} ms, "
            f"p99 {figures['cpu_p99_ms']:.2f} ms)"
        )
    depth = not args.no_depth
    for course in args.sim:
        steps = asyncio.run(record(course, args.seed, depth))
        figures = replay(steps, max(1, args.steps // len(steps)), depth)
        name = f"sim {course}" + ("" if depth else " no depth")
        results[name] = figures
        print(
            f"{name} seed {args.seed} ({len(steps)} steps): decide p50 {figures['p50_ms']:.2f} ms, "
            f"p99 {figures['p99_ms']:.2f} ms, max {figures['max_ms']:.2f} ms"
        )
    target = results["320x240"]["p99_ms"]
    print(f"p99 at 320x240 is {target / 20.0:.2f}x the 20 ms aim")
    print(json.dumps({"bench": "offline_planner", "steps": args.steps, **results}))


if __name__ == "__main__":
    main()
