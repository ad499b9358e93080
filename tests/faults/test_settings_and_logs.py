"""`vlmpc config show` (effective settings, secrets masked), a bad setting refused at start-up
with its name, and structured logs that carry the episode and step ids."""

from __future__ import annotations

import asyncio
import io
import json
import logging
from collections.abc import Iterator
from pathlib import Path

import pytest
from typer.testing import CliRunner

from server.cli.main import app
from server.logs import bind_episode, configure, episode_context
from server.settings import get_settings
from tests.faults.conftest import PLANTED_KEY


@pytest.fixture
def fresh_settings(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Iterator[None]:
    monkeypatch.chdir(tmp_path)  # no stray ./vlmpc.toml
    for name in ("VLMPC_CONFIG", "VLMPC_TOKEN", "VLMPC_DATABASE_URL"):
        monkeypatch.delenv(name, raising=False)
    get_settings.cache_clear()
    yield
    get_settings.cache_clear()


def invoke(*args: str, env: dict[str, str] | None = None) -> tuple[int, str, str]:
    result = CliRunner().invoke(app, list(args), env=env)
    return result.exit_code, result.stdout, result.stderr


def test_config_show_prints_effective_settings_with_secrets_masked(
    fresh_settings: None, tmp_path: Path
) -> None:
    toml = tmp_path / "site.toml"
    toml.write_text("[runner]\nbudget_s = 42.5\n[server]\nport = 9100\n", encoding="utf-8")
    env = {
        "VLMPC_CONFIG": str(toml),
        "VLMPC_SERVER__PORT": "9200",
        "VLMPC_TOKEN": "tok-planted-0123456789",
        "VLMPC_MODELS__OPENAI_API_KEY": PLANTED_KEY,
        "VLMPC_DATABASE_URL": "postgresql+asyncpg://vlmpc:hunter2pass@db:5432/vlmpc",
        "VLMPC_LOG_FORMAT": "json",
    }
    code, out, err = invoke("config", "show", env=env)
    assert code == 0, err
    assert "budget_s = 42.5" in out  # from the TOML file
    assert "port = 9200" in out  # the environment beats the file
    assert 'log_format = "json"' in out
    for secret in (PLANTED_KEY, "tok-planted-0123456789", "hunter2pass"):
        assert secret not in out
    assert 'openai_api_key = "**********"' in out
    code, out, _ = invoke("config", "show", "--json", env=env)
    data = json.loads(out)
    assert data["token"] == "**********" and data["models"]["anthropic_api_key"] is None
    assert data["database_url"] == "postgresql+asyncpg://vlmpc:***@db:5432/vlmpc"


@pytest.mark.parametrize(
    ("env", "named"),
    [
        ({"VLMPC_RUNNER__BUDGET_S": "-1"}, "runner.budget_s (VLMPC_RUNNER__BUDGET_S)"),
        ({"VLMPC_LOG_FORMAT": "xml"}, "log_format (VLMPC_LOG_FORMAT)"),
        ({"VLMPC_SERVER__PORT": "http"}, "server.port (VLMPC_SERVER__PORT)"),
        ({"VLMPC_CAMERA__KIND": "webcam"}, "camera.kind (VLMPC_CAMERA__KIND)"),
    ],
)
@pytest.mark.parametrize("command", [["config", "show"], ["serve"]])
def test_a_bad_setting_stops_start_up_naming_it(
    fresh_settings: None, env: dict[str, str], named: str, command: list[str]
) -> None:
    code, out, err = invoke(*command, env=env)
    assert code == 2, out + err
    assert f"bad setting {named}" in err
    assert "Traceback" not in err + out and "Uvicorn" not in out


def test_a_bad_setting_in_the_toml_file_is_named(fresh_settings: None, tmp_path: Path) -> None:
    toml = tmp_path / "vlmpc.toml"
    toml.write_text('[runner]\nmax_steps = "many"\n[go1]\nrate_hz = 5\n', encoding="utf-8")
    code, _, err = invoke("config", "show", env={"VLMPC_CONFIG": str(toml)})
    assert code == 2
    assert "bad setting runner.max_steps" in err and "bad setting go1.rate_hz" in err
    assert str(toml) in err


@pytest.fixture(autouse=True)
def root_level() -> Iterator[None]:
    level = logging.getLogger().level
    yield
    logging.getLogger().setLevel(level)


def restore(handler: logging.Handler) -> None:
    logging.getLogger().removeHandler(handler)


def test_json_logs_carry_episode_and_step_and_mask_secrets() -> None:
    stream = io.StringIO()
    handler = configure("debug", "json", secrets=[PLANTED_KEY], stream=stream)
    log = logging.getLogger("vlmpc.test")
    try:
        log.info("outside any episode")
        with episode_context("ep123", 4):
            log.warning("model said %s", f"bad key {PLANTED_KEY}", extra={"attempt": 2})
            try:
                raise RuntimeError(f"failed with {PLANTED_KEY}")
            except RuntimeError:
                log.exception("call failed")
    finally:
        restore(handler)
    lines = [json.loads(line) for line in stream.getvalue().splitlines()]
    assert lines[0]["message"] == "outside any episode"
    assert lines[0]["episode_id"] is None and lines[0]["step"] is None
    assert lines[1]["episode_id"] == "ep123" and lines[1]["step"] == 4
    assert lines[1]["level"] == "warning" and lines[1]["attempt"] == 2
    assert lines[1]["message"] == "model said bad key [redacted]"
    assert "RuntimeError" in lines[2]["exc"]
    assert PLANTED_KEY not in stream.getvalue()


def test_text_logs_show_the_ids() -> None:
    stream = io.StringIO()
    handler = configure("info", "text", stream=stream)
    try:
        with episode_context("ep9", 0):
            logging.getLogger("vlmpc.test").info("hello")
    finally:
        restore(handler)
    assert "[ep9/0] hello" in stream.getvalue()


def test_log_lines_of_an_episode_name_its_robot() -> None:
    stream = io.StringIO()
    handler = configure("info", "text", stream=stream)
    log = logging.getLogger("vlmpc.test")

    async def episode() -> None:
        bind_episode("ep7", "go1-lab")
        log.info("walking")

    try:
        asyncio.run(episode())  # a task's context, as the runner's
        log.info("after it")
    finally:
        restore(handler)
    first, second = stream.getvalue().splitlines()
    assert first.endswith("[go1-lab ep7/-] walking") and second.endswith("[-/-] after it")
