"""`vlmpc config show`: the effective settings (every source applied), secrets masked; and the
one place that turns a bad setting into a message naming it (exit 2) instead of a traceback.

Masking: `SecretStr` fields print as `**********` and a password inside `database_url` as
`***`; nothing else in the settings is secret.
"""

from __future__ import annotations

import json
import os
from typing import Any

import typer
from pydantic import ValidationError
from sqlalchemy.engine import make_url

from server.settings import CONFIG_ENV, DEFAULT_CONFIG_FILE, Settings, get_settings

config_app = typer.Typer(help="Inspect the service's settings.", no_args_is_help=True)


def describe_errors(exc: ValidationError) -> str:
    """One line per bad setting: its dotted name, its environment variable, what is wrong."""
    lines = []
    for error in exc.errors():
        loc = [str(part) for part in error["loc"]]
        name = ".".join(loc) or "settings"
        env = "VLMPC_" + "__".join(loc).upper()
        got = f" (got {error['input']!r})" if "input" in error and loc else ""
        lines.append(f"bad setting {name} ({env}): {error['msg']}{got}")
    source = os.environ.get(CONFIG_ENV, DEFAULT_CONFIG_FILE)
    lines.append(f"settings come from VLMPC_* environment variables and {source} (if present)")
    return "\n".join(lines)


def load_settings() -> Settings:
    """The process settings, or exit 2 with a message naming every bad one."""
    try:
        return get_settings()
    except ValidationError as exc:
        typer.echo(f"error: {describe_errors(exc)}", err=True)
        raise typer.Exit(2) from exc


def masked(settings: Settings) -> dict[str, Any]:
    """The settings as plain data with secrets masked (safe to print or log)."""
    data: dict[str, Any] = settings.model_dump(mode="json")
    if settings.database_url:
        data["database_url"] = make_url(settings.database_url).render_as_string(hide_password=True)
    data["resolved_database_url"] = make_url(settings.resolved_database_url).render_as_string(
        hide_password=True
    )
    return data


def _without_none(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _without_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_without_none(v) for v in value]
    return value


@config_app.command("show")
def show(
    as_json: bool = typer.Option(False, "--json", help="JSON (with nulls) instead of TOML."),
) -> None:
    """Print the effective settings, secrets masked (TOML: unset values are left out)."""
    data = masked(load_settings())
    if as_json:
        typer.echo(json.dumps(data, indent=2, sort_keys=True))
        return
    import tomli_w

    typer.echo(tomli_w.dumps(_without_none(data)), nl=False)
