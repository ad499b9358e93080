"""`vlmpc eval` (sweeps, `compare`, `report`), `vlmpc replay` (re-asks) and `vlmpc export`.

    vlmpc eval --courses indoor-1,outdoor-2 --methods random,offline --trials 5 --out runs/t1
    vlmpc eval --courses my-course.toml,indoor-1 --trials 3 --out runs/mine
    vlmpc eval --suite generated --count 50 --seed-base 1000 --trials 1 --out runs/gen
    vlmpc eval compare runs/a runs/b [--json]
    vlmpc eval report runs/t1
    vlmpc eval verify docs/results/reference/results.json [--trials 4] [--json]
    vlmpc replay EPISODE --method vlm-pc --model openai:gpt-4o
    vlmpc export EPISODE --format mp4 -o episode.mp4   (jsonl, mp4, rrd, mcap)
    vlmpc export OUT_DIR --format rrd -o sweep.rrd     (every episode of a sweep)

All three use the database the settings name (`--data-dir` for the default SQLite one);
`eval verify` re-runs a results file's trials into a scratch database of its own.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer

from server.cli.serve import settings_with
from server.eval.paper import PAPER_COURSES


def register(app: typer.Typer) -> None:
    """Add the three commands to the main app (`eval` with `compare`, `report`, `verify`)."""
    group = typer.Typer(
        invoke_without_command=True,
        no_args_is_help=False,
        help="Run a sweep (no subcommand), compare two sweeps, re-render a report, or "
        "verify that this machine reproduces a results file.",
    )
    group.callback()(eval_sweep)
    group.command("compare")(compare)
    group.command("report")(report)
    group.command("verify")(verify)
    app.add_typer(group, name="eval")
    app.command("replay")(replay)
    app.command("export")(export)


def _split(text: str | None) -> tuple[str, ...]:
    return tuple(p.strip() for p in (text or "").split(",") if p.strip())


def eval_sweep(
    ctx: typer.Context,
    courses: str = typer.Option(
        None, help="Comma-separated course names or files (default: the paper's five)."
    ),
    suite: str = typer.Option(None, help="paper (the five), or generated (see --count)."),
    count: int = typer.Option(50, help="--suite generated: how many courses."),
    seed_base: int = typer.Option(
        1000, help="--suite generated: first generator seed (1000-1999 are reporting seeds)."
    ),
    setting: str = typer.Option(None, help="--suite generated: indoor or outdoor (or drawn)."),
    methods: str = typer.Option("random,offline", help="Comma-separated planner methods."),
    models: str = typer.Option(None, help="Comma-separated model specs (VLM methods)."),
    history: str = typer.Option("full", help="Comma-separated history policies (VLM methods)."),
    trials: int = typer.Option(5, help="Trials per course and method."),
    repeats: int = typer.Option(
        1, help="Runs of each layout, with other planner seeds (pass^k is reported when > 1)."
    ),
    budget: float = typer.Option(100.0, help="Executed skill seconds per trial (paper: 100)."),
    seed: int = typer.Option(0, help="Trial i uses seed + i (the same layouts for all methods)."),
    workers: int = typer.Option(2, help="Local worker processes (or Ray CPUs with --ray local)."),
    ray: str = typer.Option(None, "--ray", help="Run on Ray: a cluster ADDRESS, or 'local'."),
    out: Path = typer.Option(None, "--out", help="Folder for the report, plots and manifest."),
    plots: bool = typer.Option(True, help="Write the PNG plots."),
    data_dir: Path = typer.Option(None, "--data-dir", help="Database and frames folder."),
    backend: str = typer.Option(
        "sim",
        help="sim (MuJoCo headless), emulator (a course emulator per worker: the real "
        "driver, UDP and camera path in real time, scored by the emulator's referee) or "
        "go2-emulator (the same through the Go2 driver, DDS and videohub; skill table go2).",
    ),
    robots: str = typer.Option(
        None,
        "--robots",
        help="Comma-separated named robots (the robots file's emulator or go2-emulator "
        "robots): one worker per robot, one trial per robot at a time, each trial's course "
        "emulator served where its robot is; --backend follows their kind.",
    ),
    record_replies: Path = typer.Option(
        None, "--record-replies", help="Store every model reply in DIR (a reply cache)."
    ),
    replay_replies: Path = typer.Option(
        None, "--replay-replies", help="Answer every model request from DIR; never call."
    ),
) -> None:
    """Run every course × method × model × trial as episodes; report Table 1."""
    if ctx.invoked_subcommand is not None:
        return
    if out is None:
        typer.echo(
            "error: give --out DIR (the folder for the report, plots and manifest)", err=True
        )
        raise typer.Exit(2)
    from server.eval.plan import SweepError, SweepSpec
    from server.eval.suites import expand_suite, resolve_courses
    from server.eval.sweep import robots_kind, run_sweep

    settings = settings_with(data_dir=data_dir)
    try:
        if suite is not None and courses is not None:
            raise SweepError("give --courses or --suite, not both")
        if suite is not None:
            chosen = expand_suite(
                suite,
                settings,
                count=count,
                seed_base=seed_base,
                setting=setting,
                on_course=lambda seed, path, fresh: typer.echo(
                    f"{'generated' if fresh else 'kept'} {path} (seed {seed})", err=True
                ),
            )
        else:
            chosen = resolve_courses(settings, list(_split(courses)) or list(PAPER_COURSES))
        if robots is not None and backend == "sim":  # the default: the robots' kind instead
            backend = robots_kind(_split(robots), chosen.settings)
    except SweepError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc
    settings = chosen.settings
    spec = SweepSpec(
        courses=chosen.courses,
        methods=_split(methods),
        models=_split(models),
        histories=_split(history) or ("full",),
        trials=trials,
        budget_s=budget,
        seed=seed,
        backend=backend,
        repeats=repeats,
        suite=chosen.info,
        robots=_split(robots),
    )
    if record_replies is not None and replay_replies is not None:
        typer.echo("error: give --record-replies or --replay-replies, not both", err=True)
        raise typer.Exit(2)
    cache = record_replies or replay_replies
    if cache is not None:
        mode = "record" if record_replies is not None else "replay"
        if mode == "replay" and not cache.is_dir():
            typer.echo(f"error: --replay-replies {cache}: no such folder", err=True)
            raise typer.Exit(2)
        models = settings.models.model_copy(
            update={"reply_cache_dir": cache.resolve(), "reply_cache_mode": mode}
        )
        settings = settings.model_copy(update={"models": models})
    try:
        result = run_sweep(settings, spec, out, workers=workers, ray_address=ray)
    except SweepError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc
    except KeyboardInterrupt:
        typer.echo(
            "interrupted: finished trials are kept; run the same command to resume", err=True
        )
        raise typer.Exit(130) from None
    failed = [o for o in result.outcomes if not o.done]
    typer.echo(
        f"{len(result.trials)} trials: {result.skipped} already done, {result.ran} run"
        + (f", {len(failed)} did not finish (run again to retry)" if failed else "")
        + f"; report in {out / 'results.md'}"
    )
    if failed:
        raise typer.Exit(1)


def compare(
    a: Path = typer.Argument(..., metavar="A", help="Sweep A's out folder (or results.json)."),
    b: Path = typer.Argument(..., metavar="B", help="Sweep B's out folder (may be A's)."),
    a_label: str = typer.Option(None, help="A's arm label when A holds several."),
    b_label: str = typer.Option(None, help="B's arm label when B holds several."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Compare two arms on the same layouts: success difference, McNemar p, median times."""
    from server.eval.compare import CompareError, compare_markdown
    from server.eval.compare import compare as run_compare

    try:
        result = run_compare(a, b, a_label, b_label)
    except CompareError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc
    if as_json:
        sys.stdout.write(json.dumps(result) + "\n")
        return
    typer.echo(compare_markdown(result))


def report(
    folder: Path = typer.Argument(
        ..., metavar="DIR", help="A sweep's out folder holding results.json."
    ),
    plots: bool = typer.Option(True, help="Write the PNG plots."),
    data_dir: Path = typer.Option(
        None, "--data-dir", help="Data folder whose course folder the sweep's courses are in."
    ),
) -> None:
    """Re-render results.md, results.csv and the plots from the folder's results.json."""
    from server.eval.document import DocumentError, rerender

    try:
        written = rerender(folder, plots=plots, settings=settings_with(data_dir=data_dir))
    except DocumentError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc
    typer.echo(f"wrote {written}")


def verify(
    results: Path = typer.Argument(
        ..., metavar="RESULTS", help="A results.json written by `vlmpc eval` (or its out folder)."
    ),
    trials: int = typer.Option(
        None, "--trials", help="Re-run only the first N trials (the file's order)."
    ),
    replay_replies: Path = typer.Option(
        None, "--replay-replies", help="Re-run model methods from this reply cache (else skip)."
    ),
    data_dir: Path = typer.Option(
        None, "--data-dir", help="Data folder whose course folder the file's courses are in."
    ),
    workers: int = typer.Option(2, help="Local worker processes."),
    out: Path = typer.Option(
        None, "--out", help="Keep the re-run's database and frames in DIR (default: removed)."
    ),
    as_json: bool = typer.Option(False, "--json", help="End with one JSON object."),
) -> None:
    """Re-run a results file's trials here; exit 0 when all match, 1 on a difference."""
    from rich.console import Console

    from server.eval.machine import machine_info
    from server.eval.rerun import passed, run_checks, totals, verify_result
    from server.eval.verify import VerifyError, plan_verify
    from server.eval.verify_view import machine_lines, note_lines, summary_line, verify_table

    try:
        plan = plan_verify(
            results, settings_with(data_dir=data_dir), limit=trials, replay=replay_replies
        )
        checks = run_checks(plan, workers=workers, out=out)
    except VerifyError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc
    except KeyboardInterrupt:
        typer.echo("interrupted: nothing verified", err=True)
        raise typer.Exit(130) from None
    here = machine_info()
    # a log or a pipe gets whole rows, not a table squeezed into 80 columns
    console = Console(width=None if sys.stdout.isatty() else 120)
    for line in machine_lines(plan.recorded_machine, here):
        console.print(line, highlight=False, markup=False, soft_wrap=True)
    console.print(verify_table(checks, f"vlmpc eval verify {results}"))
    for line in note_lines(checks):
        console.print(line, highlight=False, markup=False, soft_wrap=True)
    ok = passed(checks)
    console.print(summary_line(totals(checks), ok), highlight=False, markup=False, soft_wrap=True)
    if as_json:
        sys.stdout.flush()
        sys.stdout.write(json.dumps(verify_result(plan, checks, here)) + "\n")
    if not ok:
        raise typer.Exit(1)


def replay(
    episode: str = typer.Argument(..., help="The logged episode's id."),
    method: str = typer.Option("vlm-pc", help="The method to ask instead."),
    model: str = typer.Option(None, help="The model to ask (VLM methods)."),
    history: str = typer.Option("full", help="History policy of the re-asked method."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    data_dir: Path = typer.Option(None, "--data-dir", help="Database and frames folder."),
) -> None:
    """Re-ask another method or model at every decision point of a logged episode."""
    import asyncio

    from server.eval.replay import ReplayError, replay_episode, replay_table

    settings = settings_with(data_dir=data_dir)
    try:
        result = asyncio.run(replay_episode(settings, episode, method, model, history))
    except ReplayError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc
    if as_json:
        sys.stdout.write(json.dumps(result.to_dict()) + "\n")
        return
    from rich.console import Console

    Console().print(replay_table(result))


def export(
    episode: str = typer.Argument(..., help="The episode's id, or a sweep's out folder (rrd)."),
    fmt: str = typer.Option("jsonl", "--format", help="jsonl, mp4, rrd or mcap."),
    output: Path = typer.Option(..., "-o", "--output", help="The file to write."),
    seconds_per_step: float = typer.Option(1.5, help="mp4: how long each step is shown."),
    data_dir: Path = typer.Option(None, "--data-dir", help="Database and frames folder."),
) -> None:
    """Write an episode as JSON lines + images, an H.264 MP4, a Rerun .rrd or an MCAP file."""
    import asyncio

    from server.eval.export import ExportError, export_episode, export_sweep

    settings = settings_with(data_dir=data_dir)
    folder = Path(episode)
    try:
        if folder.is_dir():
            if fmt != "rrd":
                raise ExportError("a sweep's out folder exports as --format rrd")
            written = asyncio.run(export_sweep(settings, folder, output))
        else:
            written = asyncio.run(
                export_episode(settings, episode, fmt, output, seconds_per_step=seconds_per_step)
            )
    except ExportError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc
    typer.echo(f"wrote {written}")
