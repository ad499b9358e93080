"""The start form offers the course folder's files (dropped in, uploaded or generated) by name,
with their titles, beside the shipped courses."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

from playwright.sync_api import Page, expect

from robot_driver.sim.course import load_course_file
from tests.web.conftest import LiveService, screenshot

GENERATED = sorted((Path(__file__).parents[1] / "sim" / "data" / "generated").glob("*.toml"))[0]
COURSE = """name = "web-room"
title = "A room with a cushion"
setting = "indoor"
[goal]
x = 2.6
y = 0.0
[[obstacles]]
kind = "cushion"
x = 1.2
y = 0.0
size = [0.4, 3.0, 0.1]
"""


def test_start_form_lists_folder_and_uploaded_courses(page: Page, service: LiveService) -> None:
    folder = service.data_dir / "courses"
    folder.mkdir(exist_ok=True)
    generated = load_course_file(GENERATED).name
    shutil.copy(GENERATED, folder / f"{generated}.toml")
    with service.client() as client:
        made = client.post(
            "/api/courses", content=COURSE, headers={"Content-Type": "application/toml"}
        )
    assert made.status_code == 201, made.text
    page.goto("/#/start")
    expect(page.locator('#in-course option[value="indoor-1"]')).to_have_count(1)
    expect(page.locator('#in-course option[value="web-room"]')).to_have_text("web-room · your file")
    expect(page.locator(f'#in-course option[value="{generated}"]')).to_contain_text("generated")
    page.select_option("#in-course", "web-room")
    expect(page.locator("#hint-course")).to_contain_text("A room with a cushion")
    page.fill("#in-budget_s", "5")
    page.uncheck("#in-realtime")
    page.select_option("#in-method", "random")
    page.click("#start-submit")
    expect(page).to_have_url(re.compile(r"#/episodes/[0-9a-f]{32}"))
    screenshot(page, "start-folder-course")
    episode_id = page.url.rsplit("/", 1)[-1]
    ended = service.wait_for(episode_id, lambda e: e["state"] not in ("created", "running"))
    assert ended["course"] == "web-room" and ended["state"] in ("succeeded", "timed_out")
