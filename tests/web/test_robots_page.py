"""The robots page (`#/robots`) in headless Chromium against a real service: a card per robot of
`GET /api/robots` with its status and checks, the simulator's card counting its episodes, and —
with named robots from a robots file and a Go1 course emulator on loopback — a trial's card with
its own STOP, which stops that trial alone.
"""

from __future__ import annotations

import re
import socket
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from playwright.sync_api import Browser, Page, expect

from robot_driver.go1.emulated_health import EmulatedHealth
from tests.realpath.robots import free_port
from tests.web.conftest import LiveService, open_page, screenshot, serve
from tests.web.test_robot_panel import EmulatorThread, robot_settings

#: the start request's field that names the robot
ROBOT_FIELD = "robot"
#: the robots file's name for the emulated Go1
NAMED = "bench-go1"
TERMINAL = ("succeeded", "timed_out", "stopped", "failed", "interrupted")


def robots_of(service: LiveService) -> list[dict[str, Any]]:
    """`GET /api/robots` without the token: reading it then probes no robot."""
    with httpx.Client(base_url=service.url, timeout=30.0) as plain:
        response = plain.get("/api/robots")
    response.raise_for_status()
    robots: list[dict[str, Any]] = response.json()
    return robots


def card(page: Page, name: str) -> Any:
    return page.locator(f'#robots-grid .robot-card[data-backend="{name}"]')


def test_the_page_lists_every_robot_with_its_status_and_counts_the_sim_episodes(
    page: Page, service: LiveService
) -> None:
    robots = robots_of(service)
    assert {"sim", "go1", "emulator"} <= {r["name"] for r in robots}
    page.goto("/#/robots")
    expect(page.locator('.nav a[data-nav="robots"]')).to_have_class(re.compile(r"\bactive\b"))
    expect(page.locator("#robots-grid .robot-card")).to_have_count(len(robots))
    for robot in robots:
        shown = card(page, robot["name"])
        expect(shown).to_have_attribute("data-status", robot["status"])
        expect(shown.locator(".robot-name")).to_have_text(robot["name"])
        for check in robot["checks"]:
            item = shown.locator(f'li[data-check="{check["name"]}"]')
            expect(item).to_have_attribute("data-status", check["status"])
        # no trial runs anywhere: no card has a STOP of its own
        expect(shown.locator("button.stop-card:visible")).to_have_count(0)
    sim = card(page, "sim")
    expect(sim.locator(".sim-count")).to_have_text("0 simulated episodes running")

    # a simulated episode is counted and linked on the sim card, with no STOP of its own there
    episode = service.start_episode(
        backend="sim", course="indoor-1", method="random", budget_s=60, seed=1
    )
    expect(sim.locator(".sim-count")).to_have_text("1 simulated episode running", timeout=15_000)
    expect(sim.locator(f'a[href="#/episodes/{episode["id"]}"]')).to_be_visible()
    expect(sim.locator("button.stop-card:visible")).to_have_count(0)
    screenshot(page, "robots")

    # the header's STOP on this page stops every episode (stop-all), and the count follows
    with page.expect_request(lambda r: r.url.endswith("/api/stop-all")):
        page.click("#stop-global")
    expect(sim.locator(".sim-count")).to_have_text("0 simulated episodes running", timeout=15_000)
    assert service.episode(episode["id"])["state"] == "stopped"


@pytest.fixture(scope="module")
def emulated_service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveService]:
    """A service whose robots file names a Go1 course emulator on loopback (this process)
    `bench-go1`, beside the shipped robots."""
    with EmulatorThread(EmulatedHealth(battery_soc=80)) as emu:
        data_dir = tmp_path_factory.mktemp("vlmpc-robots-page")
        robots = data_dir / "robots.toml"
        robots.write_text(
            f'[[robot]]\nname = "{NAMED}"\nkind = "emulator"\nport = {emu.port}\n'
            f'camera = "{emu.camera_url}"\ndepth = false\n',
            "utf-8",
        )
        # The shipped `emulator` robot points elsewhere: at the same address as bench-go1 it
        # would be a second name for one robot, and its idle probe would hold the robot's link
        # when bench-go1's trial starts (the link serves one service at a time).
        settings = robot_settings(data_dir, free_port(socket.SOCK_DGRAM), emu.camera_url)
        yield from serve(settings.model_copy(update={"robots_file": robots}))


@pytest.fixture
def emulated_page(browser: Browser, emulated_service: LiveService) -> Iterator[Page]:
    yield from open_page(browser, emulated_service.url)


def test_a_trial_shows_on_its_robots_card_and_the_cards_stop_stops_it(
    emulated_page: Page, emulated_service: LiveService
) -> None:
    page = emulated_page
    service = emulated_service
    robot = NAMED
    page.goto("/#/robots")
    mine = card(page, robot)
    expect(mine.locator(".robot-kind")).to_have_text("emulator")
    expect(mine.locator(".robot-trial")).to_contain_text("no trial")
    # reading idle robots (the token is the page's, from loopback) probes the idle emulator
    expect(mine.locator('li[data-check="link"]')).to_have_attribute("data-status", "unknown")
    page.check("#robots-probe")
    expect(mine.locator('li[data-check="battery"]')).to_contain_text("80 %", timeout=20_000)
    expect(mine.locator(".robot-head")).to_contain_text("probed")
    episode = service.start_episode(
        robot=robot, method="random", budget_s=30, location="loopback bench", seed=2
    )
    assert (episode["robot"], episode["backend"]) == (robot, "emulator")
    trial = mine.locator(".robot-trial")
    expect(trial.locator(f'a[href="#/episodes/{episode["id"]}"]')).to_be_visible(timeout=15_000)
    expect(trial).to_contain_text("loopback bench")
    expect(trial.locator(".badge")).to_have_text(re.compile("created|running"))
    # the trial's own robot reads its health: link and battery from the running trial
    expect(mine.locator('li[data-check="battery"]')).to_have_attribute(
        "data-status", "ok", timeout=15_000
    )
    expect(mine.locator('li[data-check="link"]')).to_have_attribute("data-status", "ok")
    # only the busy robot has a STOP of its own
    expect(page.locator("#robots-grid button.stop-card:visible")).to_have_count(1)
    screenshot(page, "robots-trial")
    # the card's STOP stops this trial, not every episode (that is the header's stop-all)
    path = f"/api/episodes/{episode['id']}/stop"
    with page.expect_request(lambda r: r.method == "POST" and r.url.endswith(path)):
        trial.locator("button.stop-card:visible").click()
    ended = service.wait_for(episode["id"], lambda e: e["state"] in TERMINAL)
    assert ended["state"] == "stopped", ended
    expect(trial.locator("button.stop-card:visible")).to_have_count(0)
    expect(trial).to_contain_text("no trial", timeout=15_000)


def test_the_start_form_picks_a_robot_and_a_card_link_preselects_it(
    page: Page, service: LiveService
) -> None:
    with service.client() as client:
        entries = client.get("/api/backends").json()
    page.goto("/#/robots")
    card(page, "emulator").locator('a[href="#/start?robot=emulator"]').click()
    expect(page.locator('label[for="in-robot"]')).to_have_text("Robot")
    options = page.locator("#in-robot option")
    expect(options).to_have_count(len(entries))
    for entry in entries:
        kind = entry.get("kind", entry["name"])
        expect(page.locator(f'#in-robot option[value="{entry["name"]}"]')).to_contain_text(kind)
    expect(page.locator("#in-robot")).to_have_value("emulator")

    # the request names the robot chosen; the sim, unpaced, ends at once
    page.select_option("#in-robot", "sim")
    page.select_option("#in-method", "random")
    page.fill("#in-budget_s", "1")
    page.uncheck("#in-realtime")
    starts = "/api/episodes"
    with page.expect_request(lambda r: r.method == "POST" and r.url.endswith(starts)) as sent:
        page.click("#start-submit")
    body = sent.value.post_data_json
    assert body[ROBOT_FIELD] == "sim", body
    expect(page).to_have_url(re.compile(r"#/episodes/[0-9a-f-]+$"), timeout=15_000)
    started = page.url.rsplit("/", 1)[1]
    assert service.wait_for(started, lambda e: e["state"] in TERMINAL)["backend"] == "sim"
