"""An episode on the largest course a file may describe (200 obstacles, 3000 MuJoCo geoms)
starts and runs to its budget through a real server (its world builds in 2-4 s here, on the
sim's thread; bench/soak.py prints the time from create to running)."""

from __future__ import annotations

from pathlib import Path

from server.settings import CourseSettings
from tests.server.big_courses import largest_course
from tests.server.harness import live_server, make_settings

WITHIN = 120.0  # a bound only a hang crosses


async def test_an_episode_on_the_largest_allowed_course_runs_to_its_budget(
    tmp_path: Path,
) -> None:
    folder = tmp_path / "courses"
    folder.mkdir()
    (folder / "largest.toml").write_text(largest_course(), encoding="utf-8")
    settings = make_settings(tmp_path).model_copy(
        update={"courses": CourseSettings(folders=[folder])}
    )
    async with live_server(settings) as live:
        created = await live.create(
            backend="sim",
            course="largest",
            method="scripted",
            seed=1,
            budget_s=1.0,
            realtime=False,
        )
        assert created["state"] == "created"
        ended = await live.wait_ended(created["id"], within=WITHIN)
        assert ended["state"] == "timed_out", ended["end_reason"]
        assert ended["step_count"] >= 1 and ended["started_at"] is not None
