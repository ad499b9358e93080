"""Course suites for sweeps: `paper` (the five paper courses) and `generated` (one course per
generator seed), plus the `--courses` list of names and files, resolved in one place.

A generated suite is reproducible: course k is `vlmpc courses generate --seed SEED_BASE+k` at
this GENERATOR_VERSION. Its files are written into the first course folder
(`DATA_DIR/courses` by default) as `NAME.toml`, so the service offers them too (their maps show
in the dashboard's replays), and a file already there from the same version and seed is used
again instead of generated anew. What the suite was (generator version, seeds, setting) is
recorded in the sweep's spec, so in results.json and results.md.

Seeds: generator seeds 0-999 are the project's tuning seeds, 1000-1999 its reporting seeds
(docs/courses.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from robot_driver.sim.course import load_course_file
from server.courses import CourseCatalog, resolve_cli_courses, with_course_files
from server.eval.paper import PAPER_COURSES
from server.eval.plan import SweepError
from server.settings import Settings

SUITES = ("paper", "generated")


@dataclass(frozen=True, slots=True)
class Suite:
    """The courses a sweep runs, the settings that offer them, and what to record about it."""

    courses: tuple[str, ...]
    settings: Settings
    info: dict[str, Any] | None = None
    generated: list[Path] = field(default_factory=list)


def resolve_courses(settings: Settings, values: list[str]) -> Suite:
    """`--courses a.toml,indoor-1`: names or files; files are offered to the sweep's workers."""
    try:
        offered, names = resolve_cli_courses(settings, values)
    except Exception as exc:  # a ServiceError naming the course
        raise SweepError(getattr(exc, "reason", str(exc))) from exc
    return Suite(tuple(names), offered)


def expand_suite(
    name: str,
    settings: Settings,
    *,
    count: int = 50,
    seed_base: int = 1000,
    setting: str | None = None,
    on_course: Callable[[int, Path, bool], None] | None = None,
) -> Suite:
    """The named suite's courses (generating what is missing); SweepError on bad arguments."""
    if name == "paper":
        return Suite(tuple(PAPER_COURSES), settings, {"suite": "paper"})
    if name != "generated":
        raise SweepError(f"unknown suite {name!r}; choose from {list(SUITES)}")
    if count < 1:
        raise SweepError("--count must be at least 1")
    from planner.skills import load_skill_table
    from robot_driver.sim.generator import GENERATOR_VERSION, GeneratorError, generate

    table = load_skill_table("paper")
    skills = table.in_order()
    folder = CourseCatalog.from_settings(settings).upload_folder
    folder.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    names: list[str] = []
    seeds = list(range(seed_base, seed_base + count))
    for seed in seeds:
        path = _kept(folder, seed, setting, GENERATOR_VERSION)
        fresh = path is None
        if path is None:
            try:
                made = generate(seed, skills, setting)
            except GeneratorError as exc:
                raise SweepError(str(exc)) from exc
            path = folder / f"{made.spec.name}.toml"
            path.write_text(made.text, encoding="utf-8")
        files.append(path)
        names.append(load_course_file(path).name)
        if on_course is not None:
            on_course(seed, path, fresh)
    info = {
        "suite": "generated",
        "generator_version": GENERATOR_VERSION,
        "seeds": [seeds[0], seeds[-1]],
        "count": count,
        "setting": setting or "drawn per seed",
    }
    return Suite(tuple(names), with_course_files(settings, files), info, files)


def _kept(folder: Path, seed: int, setting: str | None, version: int) -> Path | None:
    """A course file in `folder` that `generate(seed, setting=setting)` would write: its data
    without the witness is one of the seed's candidates, byte-equal after a TOML round trip."""
    import tomllib

    import tomli_w

    from robot_driver.sim.generator import MAX_CANDIDATES, compose

    for path in sorted(folder.glob(f"gen{version}-*-{seed}.toml")):
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError):
            continue
        if "witness" not in data:
            continue
        data.pop("witness")
        for candidate in range(MAX_CANDIDATES):
            expected = tomllib.loads(tomli_w.dumps(compose(seed, candidate, setting)))
            if expected == data:
                return path
    return None
