"""`vlmpc serve`: the service on the sim with the default planner; prints the URL, and the
token only when it generated it."""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any

import typer

from planner.clients.providers import KEY_ENV_VARS
from server.cli.config import load_settings
from server.errors import DatabaseBehindError
from server.settings import Settings


def settings_with(
    *,
    host: str | None = None,
    port: int | None = None,
    data_dir: Path | None = None,
    foxglove_port: int | None = None,
    robots: Path | None = None,
) -> Settings:
    """The configured settings with the command-line overrides on top."""
    base = load_settings()
    overrides: dict[str, Any] = {}
    if data_dir is not None:
        overrides["data_dir"] = data_dir
    if robots is not None:
        overrides["robots_file"] = robots
    given = (("host", host), ("port", port), ("foxglove_port", foxglove_port))
    server = {k: v for k, v in given if v is not None}
    updated = base.model_copy(update=overrides)
    if server:
        updated = updated.model_copy(update={"server": base.server.model_copy(update=server)})
    return updated


def serve(
    host: str = typer.Option(None, help="Bind address (default 127.0.0.1)."),
    port: int = typer.Option(None, help="Port (default 8000)."),
    data_dir: Path = typer.Option(None, "--data-dir", help="Database, frames and token."),
    foxglove_port: int = typer.Option(
        None, "--foxglove-port", help="Also serve a live Foxglove view on this port (off).", min=0
    ),
    robots: Path = typer.Option(
        None, "--robots", help="Robots file: named robots (default DATA_DIR/robots.toml)."
    ),
) -> None:
    """Run the service: REST + WebSocket API, the dashboard and the MCP tools at /mcp."""
    import uvicorn

    from server.api.app import create_app
    from server.api.ws import UVICORN_WS_OPTIONS
    from server.logs import configure

    settings = settings_with(
        host=host, port=port, data_dir=data_dir, foxglove_port=foxglove_port, robots=robots
    )
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    named = check_robots(settings)
    token, notice = token_notice(settings)
    configure(settings.log_level, settings.log_format, secrets=secrets_of(settings, token))
    check_database(settings)
    shown_host = "127.0.0.1" if settings.server.host in ("0.0.0.0", "") else settings.server.host
    url = f"http://{shown_host}:{settings.server.port}/"
    typer.echo(f"vlmpc dashboard: {url}   API docs: {url}docs")
    typer.echo(notice)
    if named:
        typer.echo(f"robots from {settings.resolved_robots_file}: {', '.join(named)}")
    if settings.server.foxglove_port:
        typer.echo(f"Foxglove live view: ws://{shown_host}:{settings.server.foxglove_port}")
    config = uvicorn.Config(
        create_app(settings),
        host=settings.server.host,
        port=settings.server.port,
        log_level=settings.log_level,
        log_config=None,
        lifespan="on",
        **UVICORN_WS_OPTIONS,
    )
    prioritise_loop(settings)
    uvicorn.Server(config).run()


def prioritise_loop(settings: Settings) -> bool:
    """Run the calling thread — the one that will run the event loop — at real-time priority
    where the OS grants it (`server.loop_rt_priority`), so a stop request is read as soon as it
    arrives, not after a share of the cores given to whatever else runs on the machine. Threads
    and processes started from it (the thread pool, the Go1 link process) get normal
    scheduling; the link process asks for its own, higher, priority."""
    from robot_driver.link.realtime import try_realtime

    return try_realtime(
        settings.server.loop_rt_priority,
        "event loop",
        reset_on_fork=True,
        logger=logging.getLogger("server.cli.serve"),
        who="vlmpc serve",
    )


def token_notice(settings: Settings) -> tuple[str, str]:
    """(the API token, the line `serve` prints about it).

    The token is printed only when this start generated it; a token the operator supplied, or
    one generated on an earlier start, is named by where it comes from and never echoed.
    """
    from server.api.services import TOKEN_FILE, load_or_create_token

    path = settings.data_dir / TOKEN_FILE
    if settings.token is not None and settings.token.get_secret_value():
        source = "VLMPC_TOKEN" if os.environ.get("VLMPC_TOKEN") else _config_file()
        return load_or_create_token(settings), f"API token: from {source} (not shown)"
    existed = path.is_file() and bool(path.read_text(encoding="utf-8").strip())
    token = load_or_create_token(settings)
    if existed:
        return token, f"API token: from {path} (not shown)"
    return token, f"API token generated into {path} (Authorization: Bearer …): {token}"


def _config_file() -> str:
    from server.settings import CONFIG_ENV, DEFAULT_CONFIG_FILE

    return f"the settings file {os.environ.get(CONFIG_ENV, DEFAULT_CONFIG_FILE)}"


def secrets_of(settings: Settings, token: str) -> list[str]:
    """Every secret the process knows: masked in every log line."""
    found = [token, *(k.get_secret_value() for k in settings.models.api_keys())]
    # the providers' own key variables, read when the settings give no key
    found += [os.environ.get(name, "") for name in KEY_ENV_VARS]
    return [s for s in found if s]


def check_robots(settings: Settings) -> list[str]:
    """The robots file's robots as `name (kind)`, or exit 2 with what is wrong in it."""
    from server.backends.robots_file import RobotsFileError, load_robots

    path = settings.resolved_robots_file
    if path is None:
        return []
    try:
        return [f"{r.name} ({r.kind})" for r in load_robots(path)]
    except RobotsFileError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc


def check_database(settings: Settings) -> None:
    """Migrate the default SQLite database, or refuse a database that is behind (exit 2)."""
    import asyncio

    from server.db.engine import is_sqlite, make_engine
    from server.db.migrate import ensure_schema

    async def check() -> None:
        url = settings.resolved_database_url
        engine = make_engine(url)
        try:
            await ensure_schema(engine, auto_upgrade=is_sqlite(url))
        finally:
            await engine.dispose()

    try:
        asyncio.run(check())
    except DatabaseBehindError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from exc
