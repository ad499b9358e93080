"""Fingerprints of what a seed names: a generated course, a referee's check, a head render and
whole episodes, each reduced to a short summary and a SHA-256 of its exact values.

Two machines (or two kernel paths of one machine: NumPy's SIMD dispatch, OpenBLAS's core type,
Mesa's llvmpipe) that agree on these agree on the project's stored artefacts: the kept
generated courses and witnesses, the reference results file, trial-by-trial comparisons.
Floats enter the hashes as `float.hex`, so a last-bit difference shows. `vlmpc eval fingerprint`
prints them; `tests/eval/test_fingerprints.py` compares the default path, the baseline-kernel
path and the stored set (`tests/eval/data/fingerprints.json`).
"""

from __future__ import annotations

import asyncio
import hashlib
import json
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planner.skills import SkillTable, load_skill_table
from robot_driver.sim import generator
from robot_driver.sim.course import load_course, load_course_file
from robot_driver.sim.witness import check
from server.eval.machine import libraries

# The other kernel path: every run-time choice by CPU features turned down to what any x86-64
# CPU with AVX runs (MuJoCo's wheel is built for AVX, so no CPU without it runs vlmpc).
# NumPy's dispatch targets above the baseline (NumPy 2.4 names), OpenCV's dispatch, OpenBLAS's
# kernels and the code Mesa's llvmpipe generates for the head camera.
BASELINE_KERNELS_ENV = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR",
    "OPENCV_CPU_DISABLE": "AVX,FP16,AVX2,FMA3,AVX_VNNI,AVX512F,AVX512-SKX,AVX512-CLX,AVX512-ICL",
    "OPENBLAS_CORETYPE": "Prescott",
    "GALLIUM_OVERRIDE_CPU_CAPS": "avx",
}

GENERATOR_SEEDS = (20, 26)  # an indoor and an outdoor seed that once differed across CPUs
REFEREE_COURSES = ("indoor-2", "outdoor-1")
RENDER_COURSES = ("indoor-1", "outdoor-2")
# One episode per course kind (paper indoor, paper outdoor, generated) and per planner path
# (depth, colour only, random): (course, method, seed); `generated:N` is generator seed N.
EPISODES = (
    ("indoor-1", "offline", 3),
    ("outdoor-2", "offline-rgb", 1),
    ("generated:26", "offline", 0),
    ("outdoor-1", "random", 2),
)
# Step fields that are facts of the episode; times of day, wall and model latency are not.
STEP_FIELDS = (
    "index",
    "source",
    "proposed_skill",
    "proposed_magnitude",
    "skill",
    "magnitude",
    "progress",
    "reasoning",
    "plan",
    "error",
    "skill_seconds",
    "applied",
    "pose_before",
    "pose_after",
    "stopped",
    "moved",
    "goal_reached",
    "frame_sha256",
)


@dataclass(frozen=True, slots=True)
class Print:
    """One fingerprint: a readable summary and the hash of the exact values behind it."""

    summary: str
    sha256: str

    def to_dict(self) -> dict[str, str]:
        return {"summary": self.summary, "sha256": self.sha256}


def exact(value: Any) -> Any:
    """`value` with every float as its exact hex form, ready for a canonical JSON dump."""
    if isinstance(value, float):
        return value.hex()
    if isinstance(value, Mapping):
        return {str(k): exact(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [exact(v) for v in value]
    return value


def digest(value: Any) -> str:
    text = json.dumps(exact(value), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def generator_print(seed: int, table: SkillTable, keep: Path) -> Print:
    """The generated course for `seed`; its file is kept in the folder `keep`."""
    made = generator.generate(seed, table.in_order())
    (keep / f"{made.spec.name}.toml").write_text(made.text, encoding="utf-8")
    witness = made.spec.witness
    assert witness is not None
    summary = f"{made.spec.name}: {len(witness.skills)} skills, {witness.skill_seconds} s"
    return Print(summary, hashlib.sha256(made.text.encode()).hexdigest())


def referee_print(course: str, table: SkillTable) -> Print:
    result = check(load_course_file(course), table.in_order(), generator.LAYOUT_SEED)
    facts = {k: result.to_dict()[k] for k in ("solvable", "witness", "witness_skill_seconds")}
    facts["naive"] = result.naive
    summary = f"{course}: {', '.join(result.witness)} = {result.witness_skill_seconds} s"
    return Print(summary, digest(facts))


def render_print(course: str, seed: int = 0) -> Print:
    """The head camera's first RGB and depth image of one layout."""
    from robot_driver.sim.robot import SimRobot

    async def head() -> tuple[bytes, bytes]:
        robot = SimRobot(load_course(course, seed=seed))
        await robot.connect()
        try:
            rgb, depth, _ = await robot.head(depth=True)
        finally:
            await robot.close()
        assert depth is not None
        return rgb.tobytes(), depth.tobytes()

    rgb, depth = asyncio.run(head())
    hashed = hashlib.sha256(rgb + depth).hexdigest()
    return Print(f"{course} seed {seed}: rgb + depth", hashed)


async def _episode_steps(course: str, method: str, seed: int) -> tuple[list[Any], dict[str, Any]]:
    from server.api.app import open_services
    from server.cli.serve import settings_with
    from server.courses import resolve_cli_courses
    from server.events import StepRecordedEvent
    from server.schemas import EpisodeCreate

    with tempfile.TemporaryDirectory(prefix="vlmpc-print-") as data_dir:
        settings = settings_with(data_dir=Path(data_dir))
        settings, (course,) = resolve_cli_courses(settings, [course])
        async with open_services(settings) as services:
            request = EpisodeCreate(
                backend="sim", course=course, method=method, model=None, seed=seed, realtime=False
            )
            episode = await services.manager.create(request)
            subscription = services.bus.subscribe(episode.id)
            steps: list[Any] = []

            async def collect() -> None:
                async for event in subscription:
                    if isinstance(event, StepRecordedEvent):
                        steps.append({k: event.data.get(k) for k in STEP_FIELDS})

            collecting = asyncio.create_task(collect())
            runner = services.manager.runner(episode.id)
            await services.manager.wait(episode.id)
            subscription.close()
            await collecting
            assert runner is not None
            outcome = {
                "state": runner.state.value,
                "success": runner.success,
                "skill_seconds": runner.totals.skill_seconds,
                "steps": runner.totals.step_count,
            }
    outcome["course"] = course
    return steps, outcome


def episode_print(course: str, method: str, seed: int) -> Print:
    steps, outcome = asyncio.run(_episode_steps(course, method, seed))
    skills = " ".join(f"{s['skill'][0]}{s['magnitude'][0]}" for s in steps if s["skill"])
    summary = (
        f"{outcome['course']} {method} seed {seed}: {outcome['state']} in "
        f"{outcome['steps']} steps, {round(outcome['skill_seconds'], 3)} s ({skills})"
    )
    return Print(summary, digest({"steps": steps, "outcome": outcome}))


def fingerprints(
    parts: Iterable[str] = ("generator", "referee", "render", "episode"),
) -> dict[str, dict[str, str]]:
    """Every fingerprint of the chosen parts, keyed `part:what`."""
    chosen = set(parts)
    table = load_skill_table("paper")
    out: dict[str, Print] = {}
    made = Path(tempfile.mkdtemp(prefix="vlmpc-generated-"))
    if "generator" in chosen:
        for seed in GENERATOR_SEEDS:
            out[f"generator:{seed}"] = generator_print(seed, table, made)
    if "referee" in chosen:
        for course in REFEREE_COURSES:
            out[f"referee:{course}"] = referee_print(course, table)
    if "render" in chosen:
        for course in RENDER_COURSES:
            out[f"render:{course}"] = render_print(course)
    if "episode" in chosen:
        for course, method, seed in EPISODES:
            source = course
            if course.startswith("generated:"):
                number = int(course.split(":")[1])
                if not any(made.glob(f"*-{number}.toml")):
                    generator_print(number, table, made)
                source = str(next(made.glob(f"*-{number}.toml")))
            out[f"episode:{course}:{method}:{seed}"] = episode_print(source, method, seed)
    shutil.rmtree(made, ignore_errors=True)
    return {key: value.to_dict() for key, value in out.items()}


def versions() -> dict[str, str | None]:
    """The numeric libraries' versions, and Debian's Mesa (the head camera's rasterizer)."""
    try:
        mesa = subprocess.run(
            ["dpkg-query", "-W", "-f", "${Version}", "libgl1-mesa-dri"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        mesa = "unknown"
    return libraries() | {"mesa": mesa or "unknown"}


def main(argv: list[str] | None = None) -> None:
    """`python -m server.eval.fingerprint [PART,...]`: one JSON object of versions and prints."""
    parts = (argv if argv is not None else sys.argv[1:]) or ["generator,referee,render,episode"]
    document = {"versions": versions(), "prints": fingerprints(parts[0].split(","))}
    sys.stdout.write(json.dumps(document, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
