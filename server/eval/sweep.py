"""`run_sweep`: plan the trials, skip the finished ones, run the rest, write report and plots.

Before anything runs the sweep is checked whole (courses, methods, model specs, history
policies), so a typo fails in a second, not after an hour. The database schema is brought to
head once here (SQLite) or checked (others), then the workers run. Episodes an earlier,
interrupted run of this sweep left open are marked interrupted (they are this sweep's own,
named in its manifest); no other episode in the database is touched.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rich.console import Console

from server.db import repository as repo
from server.db.engine import is_sqlite, make_engine
from server.db.migrate import ensure_schema
from server.eval.local import LocalPool
from server.eval.plan import (
    DONE_STATES,
    UNKNOWN_REVISION,
    Manifest,
    SweepError,
    SweepSpec,
    Trial,
    TrialOutcome,
)
from server.eval.progress import SweepProgress
from server.eval.ray_pool import RayPool
from server.eval.report import write_report
from server.eval.results import TrialRecord, existing_states, load_records, open_sessions
from server.settings import Settings

STALE_REASON = "interrupted: the sweep running it was interrupted"
#: sim: MuJoCo headless; emulator: a course emulator per worker, the real driver/UDP/camera path;
#: go2-emulator: a Go2 course emulator per worker, the real Go2 driver/link/DDS/videohub path
EVAL_BACKENDS = ("sim", "emulator", "go2-emulator")
#: the kinds of named robot a sweep can spread trials over: it serves each trial's course
#: emulator where the robot is, so only emulators on this machine
ROBOT_KINDS = ("emulator", "go2-emulator")
LOOPBACK = ("127.0.0.1", "localhost", "::1")


@dataclass(slots=True)
class SweepResult:
    spec: SweepSpec
    trials: list[Trial]
    skipped: int
    outcomes: list[TrialOutcome]
    records: list[TrialRecord] = field(default_factory=list)
    report: dict[str, Any] = field(default_factory=dict)
    out: Path = Path()

    @property
    def ran(self) -> int:
        return len(self.outcomes)


def model_methods() -> set[str]:
    from server.planners import default_planners

    return {e.name for e in default_planners().entries() if e.uses_model}


def validate(spec: SweepSpec, settings: Settings | None = None) -> list[Trial]:
    """The sweep's trials, or a SweepError that names what is wrong."""
    from planner.clients.spec import ModelSpec
    from planner.errors import ModelSpecError
    from planner.history import HistoryPolicy
    from server.backends.sim import sim_courses
    from server.planners import default_planners

    known = sim_courses(settings)
    for course in spec.courses:
        if course not in known:
            raise SweepError(f"unknown course {course!r}; choose from {known}")
    methods = default_planners().names()
    for method in spec.methods:
        if method not in methods:
            raise SweepError(f"unknown method {method!r}; choose from {methods}")
    for model in spec.models:
        try:
            ModelSpec.parse(model)
        except ModelSpecError as exc:
            raise SweepError(str(exc)) from exc
    for history in spec.histories:
        try:
            HistoryPolicy.parse(history)
        except ValueError as exc:
            raise SweepError(str(exc)) from exc
    if spec.backend not in EVAL_BACKENDS:
        raise SweepError(f"unknown backend {spec.backend!r}; choose from {list(EVAL_BACKENDS)}")
    if spec.robots:
        check_robots(spec, settings)
    if spec.trials < 1:
        raise SweepError("--trials must be at least 1")
    if spec.repeats < 1:
        raise SweepError("--repeats must be at least 1")
    if not 0 < spec.budget_s <= 3600:
        raise SweepError("--budget must be in (0, 3600] seconds")
    return spec.plan(model_methods())


def robots_kind(robots: tuple[str, ...], settings: Settings | None) -> str:
    """The one kind of the named robots (emulator or go2-emulator), or a SweepError that says
    which robot is unknown, of another kind, or not on this machine."""
    from server.backends import default_backends
    from server.backends.robots_file import RobotsFileError
    from server.errors import ServiceError

    if len(set(robots)) != len(robots):
        raise SweepError(f"--robots names a robot twice: {','.join(robots)}")
    try:
        registry = default_backends(settings)
        entries = [registry.get(name) for name in robots]
    except RobotsFileError as exc:
        raise SweepError(str(exc)) from exc
    except ServiceError as exc:
        raise SweepError(f"--robots: {exc.reason}") from exc
    for entry in entries:
        if entry.kind not in ROBOT_KINDS:
            raise SweepError(
                f"robot {entry.name!r} is a {entry.kind}: a sweep serves each trial's course "
                f"emulator where its robot is, so --robots takes {' or '.join(ROBOT_KINDS)} robots"
            )
        if entry.kind == "emulator" and settings is not None:
            host = entry.settings_for(settings).go1.robot_host
            if host not in LOOPBACK:
                raise SweepError(
                    f"robot {entry.name!r} is at {host}: the sweep serves its emulator on "
                    "this machine, so its host must be loopback"
                )
    kinds = sorted({entry.kind for entry in entries})
    if len(kinds) > 1:
        raise SweepError(f"--robots mixes kinds {kinds}: one kind per sweep (its trial keys)")
    return kinds[0]


def check_robots(spec: SweepSpec, settings: Settings | None) -> None:
    kind = robots_kind(spec.robots, settings)
    if spec.backend != kind:
        raise SweepError(f"--robots are {kind} robots but --backend is {spec.backend!r}")


def absolute(settings: Settings) -> Settings:
    """The settings with the data folder made absolute (workers may start elsewhere)."""
    return settings.model_copy(update={"data_dir": settings.data_dir.resolve()})


async def ensure_database(settings: Settings) -> None:
    """Bring the schema to head (SQLite) or check it is there (others)."""
    url = settings.resolved_database_url
    engine = make_engine(url)
    try:
        await ensure_schema(engine, auto_upgrade=is_sqlite(url))
    finally:
        await engine.dispose()


async def prepare(settings: Settings, trials: list[Trial], manifest: Manifest) -> set[str]:
    """Bring the schema to head, close this sweep's stale episodes; return the finished keys."""
    await ensure_database(settings)
    keys = {t.key for t in trials}
    async with open_sessions(settings) as sessions:
        finished = manifest.episode_ids(trials)
        stale = manifest.unfinished_started()
        states = await existing_states(sessions, [*finished.values(), *stale.values()])
        done = {k for k, e in finished.items() if states.get(e) in DONE_STATES}
        open_ids = [
            e for k, e in stale.items() if states.get(e) in ("created", "running", "paused")
        ]
        if open_ids:
            async with sessions() as session:
                for episode_id in open_ids:
                    await repo.update_episode(
                        session,
                        episode_id,
                        state="interrupted",
                        end_reason=STALE_REASON,
                        ended_at=repo.utcnow(),
                    )
                await session.commit()
    return done & keys


def run_sweep(
    settings: Settings,
    spec: SweepSpec,
    out: Path,
    *,
    workers: int = 2,
    ray_address: str | None = None,
    console: Console | None = None,
    plots: bool = True,
) -> SweepResult:
    """Run what is missing of `spec`, then report on all of it into `out`."""
    trials = validate(spec, settings)
    settings = absolute(settings)
    from server.eval.document import git_revision

    manifest = Manifest.open(out)
    manifest.revision = git_revision()
    manifest.write_spec(spec, trials)
    done = asyncio.run(prepare(settings, trials, manifest))
    kept = manifest.revisions(done, others_only=True)
    if kept:
        older = ", ".join(f"{count} by {revision}" for revision, count in kept.items())
        (console or Console(stderr=True)).print(
            f"{out}: kept {sum(kept.values())} finished trials run by other code ({older}); "
            f"this code is {manifest.revision or UNKNOWN_REVISION}. A fresh --out runs them "
            "again.",
            highlight=False,
            markup=False,
        )
    todo = [t for t in trials if t.key not in done]
    if spec.robots and ray_address:
        raise SweepError("--robots runs one local worker per robot; give it without --ray")
    pool: LocalPool | RayPool = (
        RayPool(settings, ray_address, workers)
        if ray_address
        else LocalPool(settings, workers, spec.robots)
    )
    succeeded = sum(1 for k in done if manifest.finished[k].get("success"))
    with SweepProgress(manifest, len(trials), len(done), succeeded, console) as progress:
        outcomes = pool.run(todo, progress)
    result = SweepResult(spec, trials, len(done), outcomes, out=out)
    write_results(settings, result, manifest, plots=plots)
    return result


def write_results(
    settings: Settings, result: SweepResult, manifest: Manifest, *, plots: bool = True
) -> None:
    """Read the sweep's finished episodes back and write the report (and plots)."""

    async def load() -> list[TrialRecord]:
        async with open_sessions(settings) as sessions:
            return await load_records(sessions, result.trials, manifest.episode_ids(result.trials))

    from planner.pricing import load_price_table
    from server.eval.cost import record_usd
    from server.eval.document import course_info, document_extra, provenance, witness_seconds

    result.records = asyncio.run(load())
    courses = [course_info(c, settings) for c in result.spec.courses]
    prices = load_price_table(settings.models.price_table)
    produced = provenance(settings, result.spec, prices)
    finished = {t.key for t in result.trials if t.key in manifest.finished}
    produced["trial_revisions"] = manifest.revisions(finished)
    result.report = write_report(
        result.spec,
        result.records,
        result.out,
        witnesses=witness_seconds(courses),
        prices=record_usd(prices.cost),
        extra=document_extra(produced, courses),
    )
    if plots:
        from server.eval.plots import write_plots

        write_plots(result.spec, result.records, result.out / "plots", settings)
