"""`vlmpc eval verify RESULTS.json`: which of a results file's trials to re-run, and how.

A seed must mean the same course and the same episode on every machine. Verifying reads a
results.json that `vlmpc eval` wrote, takes its trials in the file's order (the sweep's plan
order, so the first N hold a little of every course and arm), and prepares them to run again
exactly as recorded: the same course files (their sha256 must match the files offered here,
else the same seed places another layout), seeds, methods, budget, skill table (its sha256
too; the prompt set's too for model trials), task, step cap and caps. Model methods run
only from a reply cache (`--replay-replies DIR`), otherwise they are skipped; emulator trials
(real time, a referee over UDP) are skipped.

What cannot be verified is refused with the reason (`VerifyError`, exit 2): a file that is not
a results document of this schema version, a trial missing a field, a course or skill table
this machine does not have, or has with another hash. `server.eval.rerun` runs the plan.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from server.errors import ServiceError
from server.eval.document import DocumentError, course_info, data_file_hash, load
from server.eval.plan import Trial
from server.eval.sweep import model_methods
from server.planners import default_planners
from server.settings import DefaultSettings, RunnerSettings, Settings

PENDING = "pending"
MATCH = "match"
DIFFERS = "differs"
NOT_FINISHED = "not finished"
SKIPPED = "skipped"
#: results.json keeps skill seconds to 3 decimals: they match when equal to that precision
SECONDS_DIGITS = 3
#: a trial's fields and the types they must have (bool is refused where an int is wanted)
REQUIRED_FIELDS: dict[str, tuple[type, ...]] = {
    "course": (str,),
    "method": (str,),
    "index": (int,),
    "seed": (int,),
    "budget_s": (int, float),
    "success": (bool,),
    "steps": (int,),
    "skill_seconds": (int, float),
}
OPTIONAL_FIELDS: dict[str, tuple[type, ...]] = {
    "model": (str, type(None)),
    "history": (str, type(None)),
    "repeat": (int,),
    "backend": (str,),
}
RUNNER_FIELDS = ("max_steps", "max_consecutive_failures")
CAP_FIELDS = ("max_tokens", "max_cost_usd", "max_images_per_request")


class VerifyError(ValueError):
    """A results file that cannot be verified on this machine (the CLI exits 2 with it)."""


def skill_word(skill: str | None, magnitude: str | None) -> str:
    """A step's executed skill as the comparison reads it (`Walk Small`; `-` for none)."""
    return f"{skill or '-'} {magnitude or '-'}"


@dataclass(frozen=True, slots=True)
class Outcome:
    """What an episode came to, as far as verifying compares it."""

    success: bool
    steps: int
    skill_seconds: float
    #: each step's skill and magnitude; None when the file holds no step path
    skills: tuple[str, ...] | None = None

    def differences(self, other: Outcome) -> tuple[str, ...]:
        """The compared fields on which `other` differs from this one."""
        found = []
        if self.success != other.success:
            found.append("success")
        if self.steps != other.steps:
            found.append("steps")
        if round(self.skill_seconds, SECONDS_DIGITS) != round(other.skill_seconds, SECONDS_DIGITS):
            found.append("skill_seconds")
        if self.skills is not None and other.skills is not None and self.skills != other.skills:
            found.append("skills")
        return tuple(found)

    def to_dict(self) -> dict[str, Any]:
        return {
            "success": self.success,
            "steps": self.steps,
            "skill_seconds": round(self.skill_seconds, SECONDS_DIGITS),
            "skills": None if self.skills is None else list(self.skills),
        }


@dataclass(frozen=True, slots=True)
class TrialCheck:
    """One trial of the file and what verifying found: pending, match, differs, not finished
    (the re-run did not end as a finished episode) or skipped."""

    position: int  # 1-based, in the file's order
    trial: Trial
    recorded: Outcome
    status: str = PENDING
    rerun: Outcome | None = None
    differences: tuple[str, ...] = ()
    reason: str | None = None

    @property
    def name(self) -> str:
        """`indoor-1 offline #0 (seed 0)`: how the table and messages name the trial."""
        t = self.trial
        again = f" repeat {t.repeat}" if t.repeat else ""
        return f"{t.course} {t.arm.label} #{t.index} (seed {t.seed}{again})"

    def to_dict(self) -> dict[str, Any]:
        t = self.trial
        return {
            "position": self.position,
            "key": t.key,
            "name": self.name,
            "course": t.course,
            "label": t.arm.label,
            "method": t.arm.method,
            "model": t.arm.model,
            "index": t.index,
            "seed": t.seed,
            "repeat": t.repeat,
            "status": self.status,
            "differences": list(self.differences),
            "reason": self.reason,
            "recorded": self.recorded.to_dict(),
            "rerun": None if self.rerun is None else self.rerun.to_dict(),
        }


@dataclass(frozen=True, slots=True)
class VerifyPlan:
    """The selected trials (pending or skipped) and the settings their re-run uses (its data
    folder, the scratch database and frames, is set by the runner)."""

    source: Path
    document: dict[str, Any]
    checks: list[TrialCheck]
    settings: Settings

    @property
    def pending(self) -> list[TrialCheck]:
        return [c for c in self.checks if c.status == PENDING]

    @property
    def recorded_machine(self) -> dict[str, Any]:
        machine = (self.document.get("provenance") or {}).get("machine")
        return machine if isinstance(machine, dict) else {}


def _typed(path: Path, position: int, data: dict[str, Any]) -> None:
    fields = [(n, t, True) for n, t in REQUIRED_FIELDS.items()]
    fields += [(n, t, False) for n, t in OPTIONAL_FIELDS.items()]
    for name, types, required in fields:
        if name not in data:
            if required:
                raise VerifyError(f"{path}: trial #{position} has no {name!r}")
            continue
        value = data[name]
        wrong_bool = isinstance(value, bool) and bool not in types
        if wrong_bool or not isinstance(value, types):
            wanted = " or ".join("null" if t is type(None) else t.__name__ for t in types)
            raise VerifyError(f"{path}: trial #{position}: {name!r} is {value!r}, not {wanted}")


def _check_of(path: Path, position: int, data: Any) -> TrialCheck:
    if not isinstance(data, dict):
        raise VerifyError(f"{path}: trial #{position} is not an object")
    _typed(path, position, data)
    steps = data.get("path")
    skills = None
    if isinstance(steps, list) and all(isinstance(p, dict) for p in steps):
        skills = tuple(skill_word(p.get("skill"), p.get("magnitude")) for p in steps)
    recorded = Outcome(data["success"], data["steps"], float(data["skill_seconds"]), skills)
    trial = Trial.from_dict({**data, "budget_s": float(data["budget_s"])})
    return TrialCheck(position, trial, recorded)


def _skip_reason(trial: Trial, model_methods: set[str], replay: Path | None) -> str | None:
    if trial.backend != "sim":
        return f"{trial.backend} trial: runs in real time against a course emulator, not re-run"
    if trial.arm.method in model_methods and replay is None:
        return "asks a model: give --replay-replies DIR to re-run it from recorded replies"
    return None


def _recorded_settings(document: dict[str, Any]) -> dict[str, Any]:
    recorded = (document.get("provenance") or {}).get("settings")
    return recorded if isinstance(recorded, dict) else {}


def rerun_settings(base: Settings, document: dict[str, Any], replay: Path | None) -> Settings:
    """`base` (its course folders, keys, price table) under the file's recorded settings: skill
    table, task, step cap, caps, the random planner's magnitudes; its own scratch database;
    model replies from `replay` only."""
    recorded = _recorded_settings(document)
    folders = base.courses.folders
    folders = [base.data_dir / "courses"] if folders is None else folders
    courses = base.courses.model_copy(update={"folders": [Path(f).resolve() for f in folders]})
    caps: dict[str, Any] = recorded["caps"] if isinstance(recorded.get("caps"), dict) else {}
    runner = {k: recorded[k] for k in RUNNER_FIELDS if k in recorded}
    runner |= {k: caps[k] for k in CAP_FIELDS if k in caps}
    defaults = {k: recorded[k] for k in ("skill_table", "task") if k in recorded}
    try:
        runner_settings = RunnerSettings.model_validate({**base.runner.model_dump(), **runner})
        default_settings = DefaultSettings.model_validate(
            {**base.defaults.model_dump(), **defaults}
        )
    except ValidationError as exc:
        raise VerifyError(f"provenance.settings: {exc.errors()[0]['msg']}") from exc
    models: dict[str, Any] = {
        "reply_cache_dir": None if replay is None else replay.resolve(),
        "reply_cache_mode": None if replay is None else "replay",
    }
    if isinstance(recorded.get("random_magnitude"), str):
        models["random_magnitude"] = recorded["random_magnitude"]
    return base.model_copy(
        update={
            "database_url": None,
            "courses": courses,
            "runner": runner_settings,
            "defaults": default_settings,
            "models": base.models.model_copy(update=models),
        }
    )


def _check_skill_table(path: Path, document: dict[str, Any]) -> None:
    recorded = _recorded_settings(document)
    name, digest = recorded.get("skill_table"), recorded.get("skill_table_sha256")
    if not isinstance(name, str) or not isinstance(digest, str):
        raise VerifyError(
            f"{path} records no skill table and its sha256 (provenance.settings."
            "skill_table_sha256): the re-run could execute other skills"
        )
    here = data_file_hash("planner", "data/skills", name)
    if here is None:
        raise VerifyError(f"skill table {name!r} that {path} was made with is not available here")
    if here != digest:
        raise VerifyError(
            f"skill table {name!r} here (sha256 {here[:12]}…) is not the one {path} was made "
            f"with ({digest[:12]}…): the same skill would move the robot differently"
        )


def _check_prompts(path: Path, document: dict[str, Any]) -> None:
    """The model trials' prompt set: other prompts make other requests, which a reply cache
    does not hold (each would end as a cache miss)."""
    recorded = _recorded_settings(document)
    name, digest = recorded.get("prompts"), recorded.get("prompts_sha256")
    if not isinstance(name, str) or not isinstance(digest, str):
        return  # not recorded: a changed prompt set shows as reply cache misses
    here = data_file_hash("planner", "data/prompts", name)
    if here != digest:
        raise VerifyError(
            f"prompt set {name!r} here (sha256 {str(here)[:12]}…) is not the one {path} was "
            f"made with ({digest[:12]}…): the model trials would ask other questions"
        )


def _not_offered(name: str, course: dict[str, Any], reason: str) -> str:
    origin: dict[str, Any] = course["origin"] if isinstance(course.get("origin"), dict) else {}
    hint = ""
    if origin.get("kind") == "generated" and origin.get("seed") is not None:
        hint = (
            f" (generated: `vlmpc courses generate --seed {origin['seed']}` at generator "
            f"version {origin.get('generator_version')}, then check its sha256)"
        )
    return (
        f"course {name!r} is not offered here: {reason}; put its file{hint} into the data "
        "folder's course folder (see --data-dir)"
    )


def _check_courses(
    path: Path, document: dict[str, Any], names: list[str], settings: Settings
) -> None:
    recorded = {c.get("name"): c for c in document.get("courses") or [] if isinstance(c, dict)}
    for name in names:
        course = recorded.get(name)
        digest = course.get("sha256") if course is not None else None
        if course is None or not isinstance(digest, str):
            raise VerifyError(
                f"{path} records no file hash for course {name!r} (courses[].sha256): "
                "cannot tell this machine has the same course"
            )
        try:
            here = course_info(name, settings)
        except ServiceError as exc:
            raise VerifyError(_not_offered(name, course, exc.reason)) from exc
        if here["sha256"] != digest:
            raise VerifyError(
                f"course {name!r}: the file offered here ({here['source']}, sha256 "
                f"{str(here['sha256'])[:12]}…) is not the one {path} was made with (sha256 "
                f"{digest[:12]}…): the same seed would place another layout; refusing to verify"
            )


def _generate_missing(document: dict[str, Any], names: list[str], settings: Settings) -> Settings:
    """Settings that also offer the generated courses this machine lacks, made here from their
    seeds as `--suite generated` makes them: the hash check after it then also proves that
    the generator gives this machine the same file."""
    from robot_driver.sim.generator import GENERATOR_VERSION, SETTINGS
    from server.eval.suites import expand_suite

    recorded = {c.get("name"): c for c in document.get("courses") or [] if isinstance(c, dict)}
    for name in names:
        origin = (recorded.get(name) or {}).get("origin") or {}
        seed = origin.get("seed")
        own_draw = name in {f"gen{GENERATOR_VERSION}-{kind}-{seed}" for kind in SETTINGS}
        if origin.get("kind") != "generated" or not isinstance(seed, int) or not own_draw:
            continue
        try:
            course_info(name, settings)
        except ServiceError:
            try:
                settings = expand_suite("generated", settings, count=1, seed_base=seed).settings
            except Exception as exc:  # SweepError: the generator failed for this seed
                raise VerifyError(f"course {name!r}: generating seed {seed} failed: {exc}") from exc
    return settings


def plan_verify(
    path: Path, base: Settings, *, limit: int | None = None, replay: Path | None = None
) -> VerifyPlan:
    """The trials of `path` to verify (the first `limit` in the file's order), checked."""
    if limit is not None and limit < 1:
        raise VerifyError("--trials must be at least 1")
    if replay is not None and not replay.is_dir():
        raise VerifyError(f"--replay-replies {replay}: no such folder")
    try:
        document = load(path)
    except DocumentError as exc:
        raise VerifyError(str(exc)) from exc
    trials = document.get("trials")
    if not isinstance(trials, list) or not trials:
        raise VerifyError(f"{path}: holds no trials")
    checks = [_check_of(path, i, data) for i, data in enumerate(trials, start=1)]
    keys = [c.trial.key for c in checks]
    twice = sorted({k for k in keys if keys.count(k) > 1})
    if twice:
        raise VerifyError(f"{path}: trial {twice[0]!r} appears more than once")
    known = default_planners().names()
    asks = model_methods()
    selected = []
    for check in checks[:limit]:
        if check.trial.arm.method not in known:
            raise VerifyError(
                f"{path}: trial #{check.position} uses method {check.trial.arm.method!r}, "
                f"which this vlmpc does not have ({known})"
            )
        reason = _skip_reason(check.trial, asks, replay)
        selected.append(replace(check, status=SKIPPED, reason=reason) if reason else check)
    settings = rerun_settings(base, document, replay)
    pending = [c for c in selected if c.status == PENDING]
    if any(c.trial.arm.method in asks for c in pending):
        _check_prompts(path, document)
    if pending:
        _check_skill_table(path, document)
        courses = list(dict.fromkeys(c.trial.course for c in pending))
        settings = _generate_missing(document, courses, settings)
        _check_courses(path, document, courses, settings)
    return VerifyPlan(path, document, selected, settings)
