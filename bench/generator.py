"""Course generator speed: generate (with its referee check) and a fresh check, per course.

For each generator seed: the wall seconds `generate` takes (candidates composed and checked
until one is solvable and beats every naive strategy), the candidates it needed and why the
others were rejected, then the wall seconds of a fresh `check` of the written file (what
`vlmpc courses check` does), the witness's skill seconds, and the CPU seconds of both (on a
machine shared with other work the wall seconds mostly wait for a core; CPU seconds are what
the work costs). Prints percentiles and one JSON object on the last line. Never fails on
timing. `--write DIR` keeps the files (`NAME.toml`, as `vlmpc eval --suite generated` finds
them in a course folder).

    .venv/bin/python bench/generator.py [--seeds 0-9] [--setting indoor] [--write DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections import Counter
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault(
    "MESA_SHADER_CACHE_DIR", str(Path(__file__).resolve().parents[1] / "data" / "mesa-shader-cache")
)

from planner.skills import load_skill_table
from robot_driver.sim.generator import GENERATOR_VERSION, GeneratorError, generate
from robot_driver.sim.witness import check


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        low, _, high = part.partition("-")
        out += list(range(int(low), int(high or low) + 1))
    return out


def _pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))] if ordered else 0.0


def _summary(values: list[float]) -> dict[str, float]:
    return {"p50": round(_pct(values, 0.5), 2), "p90": round(_pct(values, 0.9), 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", default="0-9", help="e.g. 0-9 or 1000-1049 or 3,7")
    parser.add_argument("--setting", default=None, choices=("indoor", "outdoor"))
    parser.add_argument("--write", type=Path, default=None, help="folder for the course files")
    args = parser.parse_args()
    table = load_skill_table("paper")
    skills = table.in_order()
    gen_s, check_s, witness_s, candidates, cpu_s = [], [], [], [], []
    rejections: Counter[str] = Counter()
    failed: list[int] = []
    for seed in _seeds(args.seeds):
        began, cpu = time.perf_counter(), time.process_time()
        try:
            made = generate(seed, skills, args.setting)
        except GeneratorError as exc:
            failed.append(seed)
            print(f"seed {seed}: {exc}")
            continue
        generated = time.perf_counter() - began
        rejections.update(made.rejections)
        if args.write is not None:
            args.write.mkdir(parents=True, exist_ok=True)
            (args.write / f"{made.spec.name}.toml").write_text(made.text, encoding="utf-8")
        began = time.perf_counter()
        fresh = check(made.spec, skills, made.spec.witness.layout_seed if made.spec.witness else 0)
        checked = time.perf_counter() - began
        cpu_s.append(time.process_time() - cpu)
        gen_s.append(generated)
        check_s.append(checked)
        witness_s.append(made.result.witness_skill_seconds or 0.0)
        candidates.append(made.candidates)
        print(
            f"seed {seed}: {made.spec.setting} {', '.join(made.spec.origin.challenges)}: "  # type: ignore[union-attr]
            f"generate {generated:.1f} s ({made.candidates} candidates), check {checked:.1f} s "
            f"(both: {cpu_s[-1]:.1f} s of CPU), "
            f"witness {made.result.witness_skill_seconds:.1f} s, fresh check "
            f"{'solvable' if fresh.solvable else 'NOT solvable'}",
            flush=True,
        )
    total = [g + c for g, c in zip(gen_s, check_s, strict=True)]
    print(
        f"{len(gen_s)} courses: generate p50 {_pct(gen_s, 0.5):.1f} s p90 {_pct(gen_s, 0.9):.1f} s;"
        f" check p50 {_pct(check_s, 0.5):.1f} s; generate+check p50 {_pct(total, 0.5):.1f} s "
        f"p90 {_pct(total, 0.9):.1f} s max {max(total, default=0):.1f} s wall, "
        f"CPU p50 {_pct(cpu_s, 0.5):.1f} s; load average {os.getloadavg()[0]:.1f}; "
        f"rejected candidates {dict(rejections)}"
    )
    print(
        json.dumps(
            {
                "bench": "generator",
                "generator_version": GENERATOR_VERSION,
                "seeds": args.seeds,
                "cpus": os.cpu_count(),
                "courses": len(gen_s),
                "failed_seeds": failed,
                "generate_s": _summary(gen_s),
                "check_s": _summary(check_s),
                "generate_plus_check_s": {
                    "p50": round(_pct(total, 0.5), 2),
                    "p90": round(_pct(total, 0.9), 2),
                    "max": round(max(total, default=0.0), 2),
                    "mean": round(statistics.fmean(total), 2) if total else 0.0,
                },
                "generate_plus_check_cpu_s": _summary(cpu_s),
                "load_average_1m": round(os.getloadavg()[0], 2),
                "candidates_mean": round(statistics.fmean(candidates), 2) if candidates else 0,
                "witness_skill_s_p50": round(_pct(witness_s, 0.5), 1),
                "rejections": dict(rejections),
            }
        )
    )


if __name__ == "__main__":
    main()
