"""`vlmpc db upgrade|downgrade|current`: the schema of the configured database."""

from __future__ import annotations

import asyncio

import typer

from server.db.engine import make_engine
from server.db.migrate import current_revision, downgrade, head_revision, upgrade
from server.settings import get_settings

db_app = typer.Typer(help="Database schema (Alembic migrations).", no_args_is_help=True)

UrlOption = typer.Option(None, "--url", help="Database URL (default: the configured one).")


def _url(url: str | None) -> str:
    return url or get_settings().resolved_database_url


async def _apply(url: str, action: str, revision: str) -> str | None:
    engine = make_engine(url)
    try:
        if action == "upgrade":
            await upgrade(engine, revision)
        elif action == "downgrade":
            await downgrade(engine, revision)
        return await current_revision(engine)
    finally:
        await engine.dispose()


@db_app.command("upgrade")
def db_upgrade(revision: str = typer.Argument("head"), url: str | None = UrlOption) -> None:
    """Migrate the database up to REVISION (default: the newest)."""
    now = asyncio.run(_apply(_url(url), "upgrade", revision))
    typer.echo(f"database at revision {now}")


@db_app.command("downgrade")
def db_downgrade(
    revision: str = typer.Argument(..., help="Target revision, or 'base' for empty."),
    url: str | None = UrlOption,
) -> None:
    """Migrate the database down to REVISION."""
    now = asyncio.run(_apply(_url(url), "downgrade", revision))
    typer.echo(f"database at revision {now or 'base'}")


@db_app.command("current")
def db_current(url: str | None = UrlOption) -> None:
    """Print the database's revision and the newest one this vlmpc knows."""
    now = asyncio.run(_apply(_url(url), "current", ""))
    typer.echo(f"database at {now or 'base'}; head is {head_revision()}")
