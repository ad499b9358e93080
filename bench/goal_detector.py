"""Goal detector precision and recall of "reached" against the sim's ground truth.

Episodes run in MuJoCo headless with the detector in charge, as `success = "detector"` runs
them: the sim does not stop at the goal, every decision frame gets a verdict, and so does every
live frame during a skill (every 0.1 s of sim time, judged by the service's own
`GoalHook.judge_live`, which also asks for "reached" 5 cm inside the radius); a live "reached"
cuts the skill short. The episode ends when the detector says "reached" on either kind of
frame (or at the budget). Each frame is scored against the sim's truth at that moment (the
head within the course's success radius of the toy), so the figures are per observation,
decision and live frames apart; per episode it also counts detector successes that were
right, false successes (a live one is a false stop), and episodes whose robot reached the toy
without the detector noticing.

The frames of every false positive are saved (colour PNG, depth as 16-bit PNG in mm, a JSON
line with the verdict and the truth) under `--out`.

Seeds: the detector's thresholds were set on seeds 200-204 of each paper course (offline
planner) and are reported here on other seeds (default 0-9); pass `--seeds` to change.

    .venv/bin/python bench/goal_detector.py [--courses ...] [--seeds 0-9] [--methods offline random]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import cv2
import numpy as np

from planner.base import Planner
from planner.goal_detector import GoalDetector
from planner.offline import OfflinePlanner
from planner.random_planner import RandomPlanner
from planner.skills import load_skill_table
from robot_driver.sim import SimRobot
from server.runner.goal import GoalHook

PAPER = ["indoor-1", "indoor-2", "outdoor-1", "outdoor-2", "outdoor-3"]
BUDGET_S = 100.0
MAX_STEPS = 200


def seeds_of(text: str) -> list[int]:
    if "-" in text:
        first, last = text.split("-")
        return list(range(int(first), int(last) + 1))
    return [int(s) for s in text.split(",")]


def planner_for(method: str, seed: int) -> Planner:
    if method == "offline":
        return OfflinePlanner()
    if method == "random":
        return RandomPlanner(seed=seed)
    raise SystemExit(f"unknown method {method!r}")


async def episode(course: str, seed: int, method: str, out: Path) -> dict[str, Any]:
    skills = load_skill_table("paper")
    planner = planner_for(method, seed)
    detector = GoalDetector()
    hook = GoalHook("detector", detector=detector)
    counts = {"tp": 0, "fp": 0, "fn": 0, "tn": 0}
    live = {"live_tp": 0, "live_fp": 0, "live_fn": 0, "live_tn": 0}
    ended, truth_ever, seconds, steps = "budget", False, 0.0, 0
    async with SimRobot(course, seed, stop_at_goal=False) as robot:
        radius = robot.course.success_radius

        def judge(frame: Any) -> bool:
            reached = hook.judge_live(frame)
            truth = float(frame.extras["goal_distance"]) <= radius
            key = ("live_t" if reached == truth else "live_f") + ("p" if reached else "n")
            live[key] += 1
            if key == "live_fp":
                verdict = hook.seen
                save_false_positive(out, course, seed, method, steps, frame, verdict, live=True)
            return reached

        robot.judge_goal_during_skills(judge)
        while seconds < BUDGET_S - 1e-6 and steps < MAX_STEPS:
            observation = await robot.observe()
            truth = float(observation.extras["goal_distance"]) <= radius
            truth_ever = truth_ever or truth
            verdict = detector.detect(observation)
            key = ("t" if verdict.reached == truth else "f") + ("p" if verdict.reached else "n")
            counts[key] += 1
            if key == "fp":
                save_false_positive(out, course, seed, method, steps, observation, verdict)
            if verdict.reached:
                ended = "detector-right" if truth else "detector-wrong"
                break
            decision = await planner.decide(observation)
            steps += 1
            if not decision.is_motion:
                continue
            assert decision.skill is not None and decision.magnitude is not None
            command = skills.command(decision.skill, decision.magnitude)
            command = command.with_changes(duration=min(command.duration, BUDGET_S - seconds))
            result = await robot.execute(command)
            planner.observe_result(result)
            seconds += result.seconds
            truth_ever = truth_ever or result.goal_reached
            if result.info.get("goal_seen"):
                right = float(result.info["goal_distance"]) <= radius
                ended = "live-right" if right else "live-wrong"
                break
    if ended == "budget" and truth_ever:
        ended = "missed"
    return {"course": course, "seed": seed, "method": method, "ended": ended, **counts, **live}


def save_false_positive(
    out: Path,
    course: str,
    seed: int,
    method: str,
    step: int,
    observation: Any,
    verdict: Any,
    live: bool = False,
) -> None:
    out.mkdir(parents=True, exist_ok=True)
    stem = out / f"{course}-s{seed}-{method}-step{step:03d}{'-live' if live else ''}"
    cv2.imwrite(str(stem) + ".png", cv2.cvtColor(observation.rgb, cv2.COLOR_RGB2BGR))
    if observation.depth is not None:
        mm = np.clip(np.rint(observation.depth * 1000), 0, 65535).astype(np.uint16)
        cv2.imwrite(str(stem) + "-depth.png", mm)
    record = {
        "course": course,
        "seed": seed,
        "method": method,
        "step": step,
        "live": live,
        "verdict": verdict.reason,
        "estimated_m": verdict.distance,
        "true_m": observation.extras["goal_distance"],
    }
    with (out / "false_positives.jsonl").open("a") as f:
        f.write(json.dumps(record) + "\n")


def ratio(num: int, den: int) -> float | None:
    return round(num / den, 4) if den else None


async def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--courses", nargs="+", default=PAPER)
    parser.add_argument("--seeds", default="0-9")
    parser.add_argument("--methods", nargs="+", default=["offline", "random"])
    parser.add_argument("--out", type=Path, default=Path("data/goal-detector-fp"))
    args = parser.parse_args()
    rows = []
    t0 = time.monotonic()
    for method in args.methods:
        for course in args.courses:
            for seed in seeds_of(args.seeds):
                row = await episode(course, seed, method, args.out)
                rows.append(row)
                print(json.dumps(row), flush=True)
    keys = ("tp", "fp", "fn", "tn", "live_tp", "live_fp", "live_fn", "live_tn")
    total = {k: sum(r[k] for r in rows) for k in keys}
    kinds = ("detector-right", "detector-wrong", "live-right", "live-wrong")
    ends = {e: sum(r["ended"] == e for r in rows) for e in kinds}
    ends["missed"] = sum(r["ended"] == "missed" for r in rows)
    by_method = {}
    for method in args.methods:
        mine = [r for r in rows if r["method"] == method]
        tp, fp, fn, ltp, lfp, lfn = (
            sum(r[k] for r in mine) for k in ("tp", "fp", "fn", "live_tp", "live_fp", "live_fn")
        )
        by_method[method] = {
            "episodes": len(mine),
            "precision": ratio(tp, tp + fp),
            "recall": ratio(tp, tp + fn),
            "live_precision": ratio(ltp, ltp + lfp),
            "live_recall": ratio(ltp, ltp + lfn),
            **{e: sum(r["ended"] == e for r in mine) for e in ends},
        }
    print(f"{len(rows)} episodes in {time.monotonic() - t0:.0f} s", file=sys.stderr)
    summary = {
        "episodes": len(rows),
        "observations": sum(total[k] for k in ("tp", "fp", "fn", "tn")),
        "live_frames": sum(total[k] for k in ("live_tp", "live_fp", "live_fn", "live_tn")),
        **total,
        "precision": ratio(total["tp"], total["tp"] + total["fp"]),
        "recall": ratio(total["tp"], total["tp"] + total["fn"]),
        "live_precision": ratio(total["live_tp"], total["live_tp"] + total["live_fp"]),
        "live_recall": ratio(total["live_tp"], total["live_tp"] + total["live_fn"]),
        "false_stops": ends["live-wrong"],
        "episode_ends": ends,
        "by_method": by_method,
        "false_positive_frames": str(args.out),
    }
    print(json.dumps(summary))


if __name__ == "__main__":
    asyncio.run(main())
