"""The container files are checked without a Docker engine (none runs on these machines):
the Dockerfile is parsed with Docker's own parser (PyPI `dockerfile`), the compose file as YAML,
and everything they name — files, CLI commands, settings, the health endpoint — must exist."""

from __future__ import annotations

import shlex
from pathlib import Path

import click
import dockerfile
import pytest
import typer.main
import yaml

from server.cli.main import app
from server.settings import Settings

ROOT = Path(__file__).resolve().parents[2]
DOCKERFILE = ROOT / "docker" / "Dockerfile"
COMPOSE = ROOT / "docker" / "compose.yml"


def _instructions() -> list[dockerfile.Command]:
    return list(dockerfile.parse_file(str(DOCKERFILE)))


def _resolves(argv: list[str]) -> bool:
    """True when argv (after `vlmpc`) names a real command of the CLI."""
    command: click.Command = typer.main.get_command(app)
    ctx = click.Context(command)
    for word in argv:
        if not isinstance(command, click.Group):
            return True
        sub = command.get_command(ctx, word)
        if sub is None:
            return False
        command = sub
    return not isinstance(command, click.Group)


def test_dockerfile_is_slim_non_root_and_healthchecked() -> None:
    instructions = _instructions()
    froms = [i.value[0] for i in instructions if i.cmd == "FROM"]
    assert froms and froms[0].startswith("python:3.11-slim")
    users = [i.value[0] for i in instructions if i.cmd == "USER"]
    assert users and users[-1] not in ("root", "0")
    health = [i for i in instructions if i.cmd == "HEALTHCHECK"]
    assert health and "/healthz" in health[0].original
    apt = " ".join(i.value[0] for i in instructions if i.cmd == "RUN" and "apt-get" in i.value[0])
    for library in ("libegl1", "libegl-mesa0", "libgl1-mesa-dri"):
        assert library in apt
    assert "rm -rf /var/lib/apt/lists" in apt


def test_dockerfile_copies_only_what_exists_and_runs_a_real_command() -> None:
    instructions = _instructions()
    for copy in (i for i in instructions if i.cmd == "COPY"):
        *sources, _dest = copy.value
        for source in sources:
            assert (ROOT / source).exists(), f"COPY {source}: not in the repository"
    cmd = [i for i in instructions if i.cmd == "CMD"][-1].value
    assert cmd[0] == "vlmpc" and _resolves(list(cmd[1:]))


def test_compose_services_use_real_commands_and_settings(monkeypatch: pytest.MonkeyPatch) -> None:
    compose = yaml.safe_load(COMPOSE.read_text())
    services = compose["services"]
    assert {"db", "migrate", "vlmpc"} <= set(services)
    for name in ("migrate", "vlmpc"):
        command = services[name]["command"]
        argv = command if isinstance(command, list) else shlex.split(command)
        assert argv[0] == "vlmpc" and _resolves(argv[1:]), f"{name}: {argv}"
    assert services["vlmpc"]["depends_on"]["migrate"]["condition"] == (
        "service_completed_successfully"
    )
    # Every VLMPC_ variable the image and compose set must land in a real settings field.
    env = {k: v for k, v in services["vlmpc"]["environment"].items() if k.startswith("VLMPC_")}
    for instruction in (i for i in _instructions() if i.cmd == "ENV"):
        pairs = dict(zip(instruction.value[::2], instruction.value[1::2], strict=True))
        env.update({k: v for k, v in pairs.items() if k.startswith("VLMPC_")})
    for key in env:
        monkeypatch.setenv(key, "1" if key.endswith("PORT") else f"value-of-{key.lower()}")
    settings = Settings()
    assert settings.database_url == "value-of-vlmpc_database_url"
    assert settings.token is not None
    assert settings.token.get_secret_value() == "value-of-vlmpc_token"
    assert settings.models.openai_api_key is not None
    assert settings.server.host == "value-of-vlmpc_server__host"
    assert str(settings.data_dir) == "value-of-vlmpc_data_dir"
