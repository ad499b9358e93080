"""Course files over the API: folder courses listed, uploads validated and stored, maps drawn,
episodes run on them, and no request ever naming a path."""

from __future__ import annotations

from collections.abc import AsyncIterator
from pathlib import Path

import cv2
import numpy as np
import pytest

from server.settings import CourseSettings
from tests.server.harness import CUSHION_COURSE, TOML, LiveServer, live_server, make_settings

COURSE = CUSHION_COURSE


@pytest.fixture
async def served(tmp_path: Path) -> AsyncIterator[LiveServer]:
    folder = tmp_path / "courses"
    folder.mkdir()
    (folder / "dropped.toml").write_text(COURSE.format(name="dropped-in"), encoding="utf-8")
    (folder / "broken.toml").write_text('name = "broken"\nsetting = "indoor"\n', "utf-8")
    (folder / "notes.toml").write_text("this is [not toml", encoding="utf-8")
    settings = make_settings(tmp_path).model_copy(
        update={"courses": CourseSettings(max_upload_bytes=2048)}
    )
    async with live_server(settings) as live:
        yield live


async def _names(server: LiveServer) -> list[str]:
    return [c["name"] for c in (await server.client.get("/api/courses")).json()]


async def test_folder_courses_are_listed_and_invalid_files_skipped(served: LiveServer) -> None:
    courses = {c["name"]: c for c in (await served.client.get("/api/courses")).json()}
    assert {"indoor-1", "outdoor-3", "dropped-in"} <= set(courses)
    assert "broken" not in courses
    assert courses["dropped-in"]["source"] == "folder"
    assert courses["dropped-in"]["origin"] == {"kind": "hand-written"}
    assert courses["indoor-1"]["source"] == "shipped"
    backends = {b["name"]: b for b in (await served.client.get("/api/backends")).json()}
    assert "dropped-in" in backends["sim"]["courses"]
    detail = (await served.client.get("/api/courses/dropped-in")).json()["data"]
    assert detail["title"] == "My couch" and detail["goal"]["x"] == 2.5


async def test_upload_errors_name_the_problem(served: LiveServer) -> None:
    post = served.client.post
    no_token = await post("/api/courses", content=COURSE.format(name="mine"), headers=TOML)
    assert no_token.status_code == 401
    auth = {**served.auth, **TOML}
    bad_toml = await post("/api/courses", content="name = ", headers=auth)
    assert bad_toml.status_code == 422 and "not valid TOML" in bad_toml.text
    bad_size = COURSE.format(name="mine").replace("[0.4, 3.0, 0.1]", "[0.4, -3.0, 0.1]")
    bad = await post("/api/courses", content=bad_size, headers=auth)
    assert bad.status_code == 422
    detail = bad.json()["detail"][0]
    assert detail["loc"] == ["body", "obstacles.0.size.1"]
    assert "greater than or equal to 0.01" in detail["msg"]
    bad_kind = COURSE.format(name="mine").replace('"cushion"', '"trampoline"')
    kind = await post("/api/courses", content=bad_kind, headers=auth)
    assert kind.status_code == 422 and kind.json()["detail"][0]["loc"][-1] == "obstacles.0.kind"
    clash = await post("/api/courses", content=COURSE.format(name="indoor-1"), headers=auth)
    assert clash.status_code == 409 and "indoor-1" in clash.text
    big = COURSE.format(name="mine") + "#" * 3000
    assert (await post("/api/courses", content=big, headers=auth)).status_code == 413
    binary = await post("/api/courses", content=b"\xff\xfe\x00", headers=auth)
    assert binary.status_code == 422
    assert "mine" not in await _names(served)


async def test_upload_is_stored_listed_and_runs(served: LiveServer) -> None:
    auth = {**served.auth, **TOML}
    made = await served.client.post(
        "/api/courses", content=COURSE.format(name="mine"), headers=auth
    )
    assert made.status_code == 201, made.text
    assert made.json()["name"] == "mine" and made.json()["source"] == "folder"
    stored = served.settings.data_dir / "courses" / "mine.toml"
    assert stored.read_text(encoding="utf-8") == COURSE.format(name="mine")
    assert "mine" in await _names(served)
    again = await served.client.post(
        "/api/courses", content=COURSE.format(name="mine"), headers=auth
    )
    assert again.status_code == 409
    # an episode on the uploaded course, in the real simulator
    episode = await served.create(
        backend="sim", course="mine", method="random", budget_s=6, realtime=False, seed=1
    )
    ended = await served.wait_ended(episode["id"], within=120)
    assert ended["course"] == "mine" and ended["state"] in ("succeeded", "timed_out")
    assert ended["skill_seconds"] > 0


async def test_map_png_is_a_rendered_overhead_map(served: LiveServer) -> None:
    response = await served.client.get("/api/courses/dropped-in/map.png?width=240")
    assert response.status_code == 200 and response.headers["content-type"] == "image/png"
    image = cv2.imdecode(np.frombuffer(response.content, np.uint8), cv2.IMREAD_COLOR)
    assert image is not None and image.shape[1] == 240  # height: the course's aspect
    red = (image[:, :, 2] > 150) & (image[:, :, 1] < 60) & (image[:, :, 0] < 60)
    assert red.any(), "the toy is on the map"
    assert (await served.client.get("/api/courses/atlantis/map.png")).status_code == 404


async def test_no_request_opens_a_path(served: LiveServer, tmp_path: Path) -> None:
    outside = tmp_path / "outside.toml"
    outside.write_text(COURSE.format(name="outside"), encoding="utf-8")
    for name in (str(outside), "../courses/dropped", "courses/dropped.toml", "%2Fetc%2Fpasswd"):
        response = await served.client.get(f"/api/courses/{name}")
        assert response.status_code in (404, 422), (name, response.status_code)
        created = await served.client.post(
            "/api/episodes",
            json={"backend": "sim", "course": name, "realtime": False},
            headers=served.auth,
        )
        assert created.status_code == 422, (name, created.text)
        assert created.json()["detail"][0]["loc"][-1] == "course"


async def test_default_folder_is_data_dir_courses(tmp_path: Path) -> None:
    """Without settings the folder is DATA_DIR/courses, and it may not exist yet."""
    settings = make_settings(tmp_path / "data")
    async with live_server(settings) as live:
        assert "dropped-in" not in await _names(live)
        made = await live.client.post(
            "/api/courses", content=COURSE.format(name="fresh"), headers={**live.auth, **TOML}
        )
        assert made.status_code == 201, made.text
        assert (tmp_path / "data" / "courses" / "fresh.toml").is_file()
