"""Control from the browser: STOP on the keyboard, override mode, a dropped socket, the token."""

from __future__ import annotations

import re
from datetime import datetime
from typing import Any

import pytest
from playwright.sync_api import Page, WebSocketRoute, expect

from tests.web.conftest import STOPPED_WITHIN_S, LiveService, screenshot, stop_sent

LIVE_SOCKET = re.compile(r"/ws/episodes/")


def open_live(page: Page, episode_id: str) -> None:
    page.goto(f"/#/episodes/{episode_id}")
    expect(page.locator("#live-video")).to_have_attribute(
        "data-drawn", re.compile(r"\d"), timeout=20_000
    )


@pytest.mark.parametrize("key", ["Space", "Escape"])
def test_stop_key_stops_the_episode(page: Page, service: LiveService, key: str) -> None:
    episode = service.start_episode(course="outdoor-1", budget_s=60)
    open_live(page, episode["id"])
    with stop_sent(page) as sent:
        page.keyboard.press(key)
    # The page may take a moment to show it on a loaded machine; the episode itself must have
    # ended soon after the browser sent the stop (the server's clock and the browser's are the
    # same clock). How fast the robot itself stops is bounded where it can be measured without
    # a browser and another test worker sharing two cores: tests/server/test_control.py
    # (robot still within 100 ms) and bench/stop_e2e.py. Here it once took 1.5 s, with the
    # second xdist worker busy.
    expect(page.locator("#episode-state")).to_have_text("stopped", timeout=5_000)
    shown = service.episode(episode["id"])
    assert shown["state"] == "stopped"
    assert datetime.fromisoformat(shown["ended_at"]).timestamp() - sent[0] < STOPPED_WITHIN_S


def test_space_in_a_text_field_types_a_space_but_escape_still_stops(
    page: Page, service: LiveService
) -> None:
    episode = service.start_episode(course="indoor-2", budget_s=60)
    page.goto("/#/start")
    expect(page.locator("#stop-scope")).to_have_text("1 running")
    page.fill("#in-task", "red")
    page.locator("#in-task").press("Space")
    expect(page.locator("#in-task")).to_have_value("red ")
    assert service.episode(episode["id"])["state"] in ("created", "running")
    page.locator("#in-task").press("Escape")
    service.wait_for(episode["id"], lambda e: e["state"] == "stopped", within=2)
    expect(page.locator("#stop-scope")).to_have_text("nothing running")


def test_stop_outside_an_episode_page_stops_every_running_episode(
    page: Page, service: LiveService
) -> None:
    service.stop_all()
    first = service.start_episode(course="indoor-1", budget_s=60)
    second = service.start_episode(course="outdoor-2", budget_s=60)
    posts: list[str] = []
    page.on("request", lambda r: posts.append(r.url) if r.method == "POST" else None)
    page.goto("/#/episodes")
    expect(page.locator("#stop-scope")).to_have_text("all 2 running")
    page.click("#stop-global")
    for episode in (first, second):
        stopped = service.wait_for(episode["id"], lambda e: e["state"] == "stopped", within=2)
        assert stopped["end_reason"] == "operator stop"
    assert [url.removeprefix(service.url) for url in posts] == ["/api/stop-all"]
    expect(page.locator("#stop-scope")).to_have_text("nothing running")
    expect(page.locator("#toasts")).to_contain_text(f"Stopped {first['id'][:8]}")


def test_override_approve_then_replace(page: Page, service: LiveService) -> None:
    episode = service.start_episode(course="indoor-1", budget_s=60, override=True)
    page.goto(f"/#/episodes/{episode['id']}")
    expect(page.locator("#override-toggle")).to_be_checked()
    expect(page.locator("#proposal")).to_contain_text("Step 0: model proposes", timeout=20_000)
    screenshot(page, "override")
    page.click("#approve")
    first = service.wait_for(episode["id"], lambda e: len(e["steps"]) >= 1, within=30)
    assert first["steps"][0]["source"] == "approved"
    expect(page.locator("#proposal")).to_contain_text("Step 1: model proposes", timeout=20_000)
    page.click('#skill-grid button[data-skill="Crawl"][data-magnitude="Small"]')
    second = service.wait_for(episode["id"], lambda e: len(e["steps"]) >= 2, within=30)
    step = second["steps"][1]
    assert (step["source"], step["skill"], step["magnitude"]) == ("replaced", "Crawl", "Small")
    expect(page.locator('.tl-step[data-index="1"]')).to_contain_text("CS")
    page.click("#stop-episode")
    expect(page.locator("#episode-state")).to_have_text("stopped")


def test_socket_drop_is_reported_and_stop_still_works(page: Page, service: LiveService) -> None:
    state: dict[str, Any] = {"route": None, "dropped": False}

    def handler(ws: WebSocketRoute) -> None:
        if state["dropped"]:
            ws.close(code=4000, reason="test: link down")
            return
        ws.connect_to_server()
        state["route"] = ws

    page.route_web_socket(LIVE_SOCKET, handler)
    episode = service.start_episode(course="outdoor-2", budget_s=60)
    open_live(page, episode["id"])
    expect(page.locator("#link-status")).to_have_text("live link")
    state["dropped"] = True
    with page.expect_request(re.compile(rf"/api/episodes/{episode['id']}\?since=-?\d+$")):
        state["route"].close(code=4000, reason="test: link down")
    expect(page.locator("#link-status")).to_have_text("link lost")
    expect(page.locator("#live-banner")).to_contain_text("Controls still work")
    screenshot(page, "link-lost")
    page.click("#stop-episode")
    expect(page.locator("#episode-state")).to_have_text("stopped")
    assert service.episode(episode["id"])["state"] == "stopped"


def test_token_comes_from_the_page_and_never_appears_in_a_url(
    page: Page, service: LiveService
) -> None:
    urls: list[str] = []
    page.on("request", lambda request: urls.append(request.url))
    page.on("websocket", lambda ws: urls.append(ws.url))
    episode = service.start_episode(course="indoor-1", budget_s=60)
    open_live(page, episode["id"])
    meta = page.locator('meta[name="vlmpc-token"]')
    assert meta.get_attribute("content") == service.token
    page.click("#stop-episode")
    expect(page.locator("#episode-state")).to_have_text("stopped")
    assert any("/stop" in url for url in urls)
    assert not [url for url in urls if service.token in url]
    assert service.token not in page.url


def test_without_a_token_the_page_asks_once_then_stops(page: Page, service: LiveService) -> None:
    episode = service.start_episode(course="indoor-1", budget_s=60)
    open_live(page, episode["id"])
    # As served to a client that is not on loopback: the page carries no token.
    page.evaluate("document.querySelector('meta[name=\"vlmpc-token\"]').remove()")
    page.click("#token-button")
    page.keyboard.press("Escape")
    expect(page.locator("#token-button")).to_have_text("token needed")
    assert service.episode(episode["id"])["state"] in ("created", "running")
    page.click("#stop-episode")
    expect(page.locator("#token-dialog")).to_be_visible()
    page.fill("#token-input", service.token)
    page.click("#token-save")
    expect(page.locator("#episode-state")).to_have_text("stopped", timeout=2_000)
    assert page.evaluate("sessionStorage.getItem('vlmpc-token')") == service.token
    expect(page.locator("#token-button")).to_have_text("token ✓")


def test_pause_resume_then_mark_success(page: Page, service: LiveService) -> None:
    episode = service.start_episode(course="indoor-2", budget_s=60)
    open_live(page, episode["id"])
    page.click("#pause-episode")
    expect(page.locator("#pause-episode")).to_have_text("Resume")
    service.wait_for(episode["id"], lambda e: e["state"] == "paused", within=15)
    expect(page.locator("#episode-state")).to_have_text("paused")
    page.click("#pause-episode")
    expect(page.locator("#episode-state")).to_have_text("running")
    assert service.episode(episode["id"])["state"] == "running"
    success = page.locator("#success-episode")
    success.click()
    expect(success).to_have_text("Confirm success?")
    assert service.episode(episode["id"])["state"] == "running"
    success.click()
    expect(page.locator("#episode-state")).to_have_text("succeeded", timeout=2_000)
    assert service.episode(episode["id"])["end_reason"] == "operator marked success"


def test_estop_ends_the_episode(page: Page, service: LiveService) -> None:
    episode = service.start_episode(course="outdoor-1", budget_s=60)
    open_live(page, episode["id"])
    with stop_sent(page, "estop") as sent:
        page.click("#estop-episode")
    # As with the STOP key: the page may lag on a loaded machine, the episode may not.
    expect(page.locator("#episode-state")).to_have_text("stopped", timeout=5_000)
    shown = service.episode(episode["id"])
    assert shown["end_reason"] == "e-stop"
    assert datetime.fromisoformat(shown["ended_at"]).timestamp() - sent[0] < STOPPED_WITHIN_S
