"""The dashboard's "Goal reached? Confirm / Not yet" banner answers the goal detector.

A headless sim episode in `operator` success mode: the sim does not stop at the toy, the goal
detector proposes "reached", the episode waits with the robot still, and the operator's click
on Confirm (in Chromium) ends it as a success. The course has the toy straight ahead, so the
first walk brings the head to it whatever the planner's tuning (on a paper course the route,
and with it whether a decision is ever taken beside the toy, changes with the planner).
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

from playwright.sync_api import Page, expect

from tests.web.conftest import LiveService, screenshot

REALPATH_DATA = Path(__file__).parents[1] / "realpath" / "data"


def test_the_operator_confirms_the_detectors_proposal_in_the_browser(
    page: Page, service: LiveService
) -> None:
    courses = service.data_dir / "courses"  # the service's course folder, read per request
    courses.mkdir(exist_ok=True)
    shutil.copy(Path(__file__).parent / "data" / "toy-ahead.toml", courses)
    episode = service.start_episode(
        backend="sim",
        course="toy-ahead",
        seed=0,
        method="offline",
        realtime=False,
        success="operator",
        budget_s=60,
    )
    episode_id = episode["id"]
    # Join once the proposal waits: it went out before this viewer subscribed, so only the
    # snapshot's step in flight can show it (the race a viewer joining at any time meets).
    waiting = service.wait_for(episode_id, lambda e: (e["current"] or {}).get("goal"))
    assert waiting["current"]["phase"] == "awaiting_goal"
    assert waiting["current"]["goal"]["source"] in ("depth", "colour")
    page.goto(f"/#/episodes/{episode_id}")
    banner = page.locator("#goal-banner")
    expect(banner).to_be_visible(timeout=60_000)
    expect(banner).to_contain_text("Goal reached?")
    expect(page.locator("#goal-text")).to_contain_text("standing still")
    assert service.episode(episode_id)["state"] == "running"
    screenshot(page, "goal-proposal")
    page.click("#goal-confirm")
    expect(page.locator("#episode-state")).to_have_text("succeeded", timeout=10_000)
    expect(banner).to_be_hidden()
    ended = service.episode(episode_id)
    assert ended["success"] and ended["end_reason"].startswith("operator confirmed the goal")


def test_the_dashboard_shows_a_skill_the_detector_cut_short(
    page: Page, service: LiveService
) -> None:
    """`success = detector`, the toy 2 m ahead on a lawn: the detector stops the first walk
    where it sees the toy; the live page says that the episode ended there and why, and the
    step's block says the goal cut it short."""
    courses = service.data_dir / "courses"
    courses.mkdir(exist_ok=True)
    shutil.copy(REALPATH_DATA / "lawn-2m.toml", courses)
    episode = service.start_episode(
        backend="sim",
        course="lawn-2m",
        seed=0,
        method="offline",
        realtime=False,
        success="detector",
        budget_s=30,
    )
    ended = service.wait_for(episode["id"], lambda e: e["state"] not in ("created", "running"))
    assert ended["state"] == "succeeded", ended["end_reason"]
    (step,) = [s for s in ended["steps"] if s["goal_seen"]]
    page.goto(f"/#/episodes/{episode['id']}")
    banner = page.locator("#end-banner")
    expect(banner).to_contain_text("Succeeded", timeout=20_000)
    expect(banner).to_contain_text(f"seen during {step['skill']} {step['magnitude']}")
    block = page.locator(f".tl-step[data-index='{step['index']}']")
    expect(block).to_have_attribute("title", re.compile("cut short: the goal detector saw the toy"))
    screenshot(page, "goal-cut-short")
