"""`vlmpc courses generate` and `vlmpc courses check`: new courses, and proof they can be done.

    vlmpc courses generate --seed 1000 --setting indoor -o my.toml
    vlmpc courses check my.toml --json

`check` prints one JSON object with `--json`: `solvable`, `witness`, `witness_skill_seconds`,
`naive` (walk/climb/crawl only reach the toy?), and `stored_witness_reaches` when the file
carries a witness for the layout checked. It exits 1 when the course is not solvable.
Both join the `courses` group in `server.cli.sim.register`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from server.cli.course_source import resolve

if TYPE_CHECKING:
    from robot_driver.sim.witness import Skills


def _skills(table: str) -> Skills:
    from planner.skills import SkillTableError, load_skill_table

    try:
        loaded = load_skill_table(table)
    except SkillTableError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc
    return loaded.in_order()


def courses_generate(
    seed: int = typer.Option(..., help="generator seed (0-999 tuning, 1000-1999 reporting)"),
    setting: str | None = typer.Option(None, help="indoor or outdoor (default: drawn)"),
    challenges: str | None = typer.Option(
        None, help="comma-separated: dead-end,crawl,climb,narrow-gap,hidden-goal (in order)"
    ),
    output: Path = typer.Option(..., "-o", "--output", help="the course file to write"),
    table: str = typer.Option("paper", help="skill table the witness uses"),
) -> None:
    """Compose a course from challenges; only solvable ones where naive strategies fail."""
    from robot_driver.sim.generator import GeneratorError, generate

    names = [c.strip() for c in challenges.split(",") if c.strip()] if challenges else None
    try:
        made = generate(seed, _skills(table), setting, names)
    except (ValueError, GeneratorError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(made.text, encoding="utf-8")
    typer.echo(
        f"wrote {output}: {made.spec.title}; witness {made.result.witness_skill_seconds:.1f} s "
        f"({len(made.result.witness)} skills), candidate {made.candidates}"
    )


def courses_check(
    course: str = typer.Argument(..., help="a shipped course or a course file"),
    seed: int | None = typer.Option(
        None, help="layout seed (default: the file's witness layout, else the nominal layout)"
    ),
    table: str = typer.Option("paper", help="skill table to search with"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Prove a course can be done: search a witness skill sequence, try the naive strategies."""
    from robot_driver.sim import CourseError
    from robot_driver.sim.course import load_course_file
    from robot_driver.sim.witness import check

    try:
        spec = load_course_file(resolve(course))
    except CourseError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc
    if seed is None and spec.witness is not None:
        seed = spec.witness.layout_seed
    result = check(spec, _skills(table), seed)
    if as_json:
        sys.stdout.write(json.dumps(result.to_dict()) + "\n")
    else:
        layout = "nominal layout" if seed is None else f"layout seed {seed}"
        if result.solvable:
            typer.echo(
                f"{spec.name} ({layout}): solvable in {result.witness_skill_seconds:.1f} s: "
                + ", ".join(result.witness)
            )
        else:
            typer.echo(f"{spec.name} ({layout}): not shown solvable: {result.reason}")
        typer.echo(
            "naive: "
            + ", ".join(f"{k} only {'reaches' if v else 'fails'}" for k, v in result.naive.items())
        )
        if result.stored_witness_reaches is not None:
            typer.echo(f"stored witness reaches the toy: {result.stored_witness_reaches}")
    if not result.solvable:
        raise typer.Exit(1)
