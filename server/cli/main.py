"""The `vlmpc` command: one Typer app; each command group lives in its own module."""

from __future__ import annotations

import typer

from planner.skills import PRESETS, SkillTableError, load_skill_table
from server.cli import config, db, go1, go2, mcp, plan, run, serve, sim
from server.cli import eval as evaluation
from vlmpc_types import Magnitude, Skill

app = typer.Typer(
    name="vlmpc",
    help="VLM-PC: a vision-language model plans a legged robot's way through obstacles.",
    no_args_is_help=True,
    add_completion=False,
)
skills_app = typer.Typer(help="Inspect skill tables.", no_args_is_help=True)
app.add_typer(skills_app, name="skills")
app.command("plan")(plan.plan)
app.command("serve")(serve.serve)
app.command("run")(run.run)
app.command("mcp")(mcp.mcp)
app.add_typer(db.db_app, name="db")
app.add_typer(config.config_app, name="config")
app.add_typer(go1.go1_app, name="go1")
app.add_typer(go2.go2_app, name="go2")
sim.register(app)
evaluation.register(app)


@skills_app.command("show")
def skills_show(
    table: str = typer.Argument("paper", help=f"a preset {list(PRESETS)} or a TOML file"),
) -> None:
    """Print a skill table (validated) as the backends will execute it."""
    from rich.console import Console
    from rich.table import Table

    try:
        loaded = load_skill_table(table)
    except SkillTableError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc
    out = Table(title=f"skill table {loaded.name!r}: {loaded.description}")
    for column in ("skill", "magnitude", "vx m/s", "vy m/s", "yaw rad/s", "gait", "height m", "s"):
        out.add_column(column)
    for skill in Skill:
        why = loaded.unavailable.get(skill)
        if why is not None:
            out.add_row(skill.value, "-", f"not offered: {why}", *[""] * 5)
            continue
        for magnitude in Magnitude:
            c = loaded.command(skill, magnitude)
            out.add_row(
                skill.value,
                magnitude.value,
                f"{c.vx:g}",
                f"{c.vy:g}",
                f"{c.yaw_speed:g}",
                str(int(c.gait)),
                f"{c.body_height:g}",
                f"{c.duration:g}",
            )
    Console().print(out)


if __name__ == "__main__":
    app()
