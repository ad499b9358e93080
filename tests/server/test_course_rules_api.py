"""Course rules over the API and the CLI: uploads that break a rule are 422 naming the field, a
bad file in the course folder is left out of the list (logged) and asked for by name is a 404
that says why, `DELETE /api/courses/{name}` removes uploaded files only, and `vlmpc courses
check FILE` names the field. The upload path is also fuzzed (`tests/sim/course_strategies.py`).
"""

from __future__ import annotations

import logging
import tempfile
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import pytest
import tomli_w
from hypothesis import given, settings
from typer.testing import CliRunner

from server import courses
from server.cli.main import app
from server.courses import CourseCatalog
from server.errors import BadRequestError
from server.settings import CourseSettings
from tests.server.harness import TOML, LiveServer, live_server, make_settings
from tests.sim.course_strategies import PROFILE, loads_and_builds
from tests.sim.course_strategies import courses as course_data

COURSE = """name = "{name}"
setting = "indoor"
bounds = [-1.0, 4.0, -1.5, 1.5]
[goal]
x = 2.5
y = 0.0
[[obstacles]]
kind = "log"
x = 1.2
y = 0.0
size = [0.1, 3.0, 0.1]
"""
SPINNING = COURSE.format(name="spinning").replace("y = 0.0\nsize", "y = 0.0\nyaw_deg = inf\nsize")
FAT_LOG = COURSE.format(name="fat-log").replace("[0.1, 3.0, 0.1]", "[0.3, 3.0, 0.1]")


@pytest.fixture
async def served(tmp_path: Path) -> AsyncIterator[LiveServer]:
    folder, other = tmp_path / "courses", tmp_path / "library"
    folder.mkdir()
    other.mkdir()
    (folder / "dropped.toml").write_text(COURSE.format(name="dropped-in"), encoding="utf-8")
    (folder / "spinning.toml").write_text(SPINNING, encoding="utf-8")
    (folder / "logs.toml").write_text(FAT_LOG, encoding="utf-8")
    deep = COURSE.format(name="deep") + "[origin]\nchallenges = " + "[" * 500 + "]" * 500
    (folder / "deep.toml").write_text(deep, encoding="utf-8")
    (folder / "latin.toml").write_bytes(COURSE.format(name="latin").encode() + b"# caf\xe9\n")
    (other / "shared.toml").write_text(COURSE.format(name="shared"), encoding="utf-8")
    settings = make_settings(tmp_path).model_copy(
        update={"courses": CourseSettings(folders=[folder, other])}
    )
    async with live_server(settings) as live:
        yield live


async def _names(server: LiveServer) -> list[str]:
    response = await server.client.get("/api/courses")
    assert response.status_code == 200, response.text
    return [c["name"] for c in response.json()]


async def test_bad_folder_files_are_left_out_and_named_404s(
    served: LiveServer, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.WARNING, logger="server.courses"):
        names = await _names(served)
    assert {"dropped-in", "shared", "indoor-1"} <= set(names)
    assert not {"spinning", "fat-log", "deep", "latin"} & set(names), "each was a 500 before"
    logged = caplog.text
    assert "spinning.toml" in logged and "obstacles.0.yaw_deg" in logged
    assert "logs.toml" in logged and "obstacles.0.size.2" in logged and "nest 500 deep" in logged
    for name, words in (
        ("spinning", "obstacles.0.yaw_deg: Input should be a finite number"),
        ("fat-log", "a log is round"),  # asked for by the name it declares, in logs.toml
        ("logs", "a log is round"),
        ("deep", "nest 500 deep"),
        ("latin", "utf-8"),
    ):
        response = await served.client.get(f"/api/courses/{name}")
        assert response.status_code == 404, (name, response.text)
        reason = response.json()["detail"]
        assert "is not offered" in reason and words in reason, reason
        assert str(served.settings.data_dir) not in reason, "no server paths in answers"
        picture = await served.client.get(f"/api/courses/{name}/map.png")
        assert picture.status_code == 404 and words in picture.json()["detail"]
    assert (await served.client.get("/api/courses/atlantis")).status_code == 404


@pytest.mark.parametrize(
    ("change", "field", "words"),
    [
        (("[0.1, 3.0, 0.1]", "[0.1, inf, 0.1]"), "obstacles.0.size.1", "finite number"),
        (("x = 1.2", "x = nan"), "obstacles.0.x", "finite number"),
        (("x = 1.2", "x = 1e308"), "obstacles.0.x", "less than or equal to 50"),
        (("[-1.0, 4.0, -1.5, 1.5]", "[4.0, -1.0, -1.5, 1.5]"), "bounds.1", "at least 1 m above"),
        (('setting = "indoor"', 'setting = "indoor"\nsuccess_radius = inf'), "success_radius", ""),
        (("[0.1, 3.0, 0.1]", "[0.3, 3.0, 0.1]"), "obstacles.0.size.2", "a log is round"),
        (("[0.1, 3.0, 0.1]", "[0.1, 3.0, 0.1]\ngap = 0.05"), "obstacles.0.gap", "does not apply"),
        (("x = 2.5", "x = 2.5\nrandom = { yaw_deg = 5 }"), "goal.random.yaw_deg", "not drawn"),
        (("y = 0.0\n[[", "y = 0.0\nq = " + "[" * 400 + "]" * 400 + "\n[["), "body", "nest 400"),
    ],
)
async def test_uploads_breaking_a_rule_are_422_naming_the_field(
    served: LiveServer, change: tuple[str, str], field: str, words: str
) -> None:
    text = COURSE.format(name="mine").replace(*change)
    response = await served.client.post(
        "/api/courses", content=text, headers={**served.auth, **TOML}
    )
    assert response.status_code == 422, response.text
    detail = response.json()["detail"][0]
    assert detail["loc"] == ["body", field] and words in detail["msg"], detail
    assert "mine" not in await _names(served)


async def test_delete_removes_uploaded_courses_only(served: LiveServer) -> None:
    client, auth = served.client, served.auth
    made = await client.post(
        "/api/courses", content=COURSE.format(name="mine"), headers={**auth, **TOML}
    )
    assert made.status_code == 201, made.text
    stored = served.settings.data_dir / "courses" / "mine.toml"
    assert stored.is_file()
    assert (await client.delete("/api/courses/mine")).status_code == 401
    wrong = await client.delete("/api/courses/mine", headers={"Authorization": "Bearer nope"})
    assert wrong.status_code == 401 and stored.is_file()
    gone = await client.delete("/api/courses/mine", headers=auth)
    assert gone.status_code == 204, gone.text
    assert not stored.exists() and "mine" not in await _names(served)
    assert (await client.get("/api/courses/mine")).status_code == 404
    assert (await client.delete("/api/courses/mine", headers=auth)).status_code == 404
    again = await client.post(
        "/api/courses", content=COURSE.format(name="mine"), headers={**auth, **TOML}
    )
    assert again.status_code == 201, "the name is free again"
    for name, words in (("indoor-1", "ships with vlmpc"), ("shared", "other than the upload")):
        refused = await client.delete(f"/api/courses/{name}", headers=auth)
        assert refused.status_code == 409 and words in refused.json()["detail"], refused.text
        assert name in await _names(served)
    assert (await client.delete("/api/courses/atlantis", headers=auth)).status_code == 404
    path_like = await client.delete("/api/courses/..%2Fcourses%2Fdropped", headers=auth)
    assert path_like.status_code in (404, 422)
    assert (served.settings.data_dir / "courses" / "dropped.toml").is_file()
    # a folder file that is no longer a valid course can be cleared away by its name
    broken = served.settings.data_dir / "courses" / "spinning.toml"
    assert (await client.delete("/api/courses/spinning", headers=auth)).status_code == 204
    assert not broken.exists()
    dropped = await client.delete("/api/courses/dropped-in", headers=auth)
    assert dropped.status_code == 204 and "dropped-in" not in await _names(served)


def test_courses_check_names_the_field_and_the_rule(tmp_path: Path) -> None:
    path = tmp_path / "fat.toml"
    path.write_text(FAT_LOG, encoding="utf-8")
    result = CliRunner().invoke(app, ["courses", "check", str(path)])
    assert result.exit_code == 2, result.output
    assert "obstacles.0.size.2" in result.stderr and "a log is round" in result.stderr
    deep = tmp_path / "deep.toml"
    deep.write_text(COURSE.format(name="d") + "x = " + "[" * 600 + "]" * 600, encoding="utf-8")
    result = CliRunner().invoke(app, ["courses", "check", str(deep)])
    assert result.exit_code == 2 and "nest 600 deep" in result.stderr, result.output


@pytest.fixture(autouse=True)
def no_course_files_left_behind(monkeypatch: pytest.MonkeyPatch) -> None:
    """`courses check FILE` offers the file to this process (`server.courses._cli_files`)."""
    monkeypatch.setattr(courses, "_cli_files", [])


@settings(PROFILE, max_examples=30)
@given(course_data())
def test_any_upload_is_stored_or_answered_422(data: dict[str, Any]) -> None:
    with tempfile.TemporaryDirectory() as folder:
        catalog = CourseCatalog([Path(folder)])
        try:
            entry = catalog.store(tomli_w.dumps(data), 256 * 1024)
        except BadRequestError as exc:
            assert exc.status_code == 422 and exc.field, exc.reason
            return
        assert Path(entry.source).is_file() and entry.name in catalog.names()
        loads_and_builds(entry.spec, 0)
