"""Start a trial in the browser, watch it live, stop it: the operator's main path."""

from __future__ import annotations

import re
from datetime import datetime

from playwright.sync_api import Page, expect

from tests.web.conftest import STOPPED_WITHIN_S, LiveService, screenshot, stop_sent

EPISODE_URL = re.compile(r"#/episodes/([0-9a-f]+)$")


def frames_drawn(page: Page) -> int:
    return int(page.evaluate("window.vlmpc.live ? window.vlmpc.live.frames.drawn : 0"))


def test_start_from_form_watch_frames_and_reasoning_then_stop(
    page: Page, service: LiveService
) -> None:
    page.goto("/#/start")
    expect(page.locator("#in-course option")).not_to_have_count(0)
    page.select_option("#in-course", "indoor-1")
    page.fill("#in-budget_s", "60")
    page.fill("#in-seed", "3")
    page.click("#start-submit")
    page.wait_for_url(EPISODE_URL)
    match = EPISODE_URL.search(page.url)
    assert match is not None
    episode_id = match.group(1)

    expect(page.locator("#link-status")).to_have_text("live link")
    expect(page.locator("#live-video")).to_have_attribute(
        "data-drawn", re.compile(r"^([3-9]|\d\d+)$"), timeout=20_000
    )
    expect(page.locator("#reasoning-step")).to_have_text(re.compile(r"step \d+"), timeout=20_000)
    expect(page.locator("#reasoning")).not_to_have_class(re.compile("thinking"))
    stats = page.evaluate("window.vlmpc.live.frames")
    assert stats["received"] >= stats["drawn"] >= 3
    expect(page.locator("#stop-scope")).to_have_text("this episode")
    screenshot(page, "live")

    with stop_sent(page) as sent:
        page.click("#stop-global")
    expect(page.locator("#episode-state")).to_have_text("stopped", timeout=5_000)
    episode = service.episode(episode_id)
    assert episode["state"] == "stopped"
    # measured from the browser's request to the server's end, as the STOP key tests do
    assert datetime.fromisoformat(episode["ended_at"]).timestamp() - sent[0] < STOPPED_WITHIN_S
    assert episode["end_reason"] == "operator stop"
    shown_step = int(page.locator("#reasoning-step").inner_text().split()[-1])
    recorded = {step["index"]: step["reasoning"] for step in episode["steps"]}
    if shown_step in recorded:  # a reply whose step the stop cut short is never recorded
        assert page.locator("#reasoning").inner_text().strip() == recorded[shown_step].strip()
    else:
        assert shown_step == len(recorded)
    expect(page.locator("#end-banner")).to_contain_text("operator stop")
    expect(page.locator("#stop-episode")).to_be_disabled()


def test_a_late_joiner_sees_the_step_in_flight_and_the_chase_camera(
    page: Page, service: LiveService
) -> None:
    episode = service.start_episode(course="indoor-2", budget_s=60, seed=2, override=True)
    waiting = service.wait_for(
        episode["id"],
        lambda e: e["current"] is not None and e["current"]["phase"] == "awaiting_operator",
        within=30,
    )
    current = waiting["current"]
    page.goto(f"/#/episodes/{episode['id']}")
    # Shown from the snapshot's `current`: nothing about step 0 has been recorded yet.
    expect(page.locator("#reasoning-step")).to_have_text("step 0")
    expect(page.locator("#reasoning")).to_have_text(current["reply"]["reasoning"])
    expect(page.locator("#reasoning")).not_to_have_class(re.compile("thinking"))
    expect(page.locator("#now-skill")).to_have_text("awaiting you")
    expect(page.locator(".tl-step.current")).to_have_attribute("data-index", "0")
    assert service.episode(episode["id"])["steps"] == []

    chase = page.locator("#chase")
    expect(chase).to_be_visible(timeout=10_000)
    expect(page.locator("#follow")).to_be_hidden()
    expect(page.locator("#chase-note")).to_have_text("sim chase camera")
    page.wait_for_function("() => document.querySelector('#chase').naturalWidth === 480")
    screenshot(page, "live-chase")
    page.click("#stop-episode")
    expect(page.locator("#episode-state")).to_have_text("stopped")
    expect(page.locator("#chase-note")).to_have_text("chase camera · last picture")
