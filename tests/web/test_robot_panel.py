"""The robot panel in headless Chromium, against the course emulator on loopback: a red check
blocks Start with its reason, and a fall during a trial is a banner on the live page.

The red check's emulator stands still in a thread of the test process (the test changes its
battery as it runs); the falling robot walks, so it is emulated in its own process, as a robot
is one. The service runs under uvicorn in a thread, the browser in its own process.
"""

from __future__ import annotations

import asyncio
import re
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from playwright.sync_api import Browser, Page, expect

from robot_driver.go1.course_emulator import CourseEmulator
from robot_driver.go1.emulated_health import EmulatedHealth
from server.settings import Settings
from tests.go1.conftest import loopback_camera, loopback_health
from tests.go1.emulate_process import EmulateProcess
from tests.health.conftest import go1_values
from tests.web.conftest import (
    SCREENSHOTS,
    STARTUP_TIMEOUT_S,
    LiveService,
    open_page,
    screenshot,
    serve,
)


class EmulatorThread:
    """A CourseEmulator (indoor-1, seed 0) serving from its own thread and loop."""

    def __init__(self, health: EmulatedHealth) -> None:
        self.health = health
        self.ready = threading.Event()
        self.port = 0
        self.camera_url = ""
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._thread = threading.Thread(target=lambda: asyncio.run(self._main()), daemon=True)
        self.error: BaseException | None = None

    async def _main(self) -> None:
        try:
            async with CourseEmulator(
                "indoor-1", 0, port=0, camera_port=0, health=self.health, depth=False
            ) as course:
                self._loop = asyncio.get_running_loop()
                self._stop = asyncio.Event()
                self.port, self.camera_url = course.address[1], course.camera_url
                self.ready.set()
                await self._stop.wait()
        except BaseException as exc:
            self.error = exc
            self.ready.set()
            raise

    def __enter__(self) -> EmulatorThread:
        self._thread.start()
        assert self.ready.wait(STARTUP_TIMEOUT_S), "the emulator did not start"
        if self.error is not None:
            raise self.error
        return self

    def __exit__(self, *exc: object) -> None:
        if self._loop is not None and self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(timeout=20)


@pytest.fixture(scope="module")
def emulated() -> EmulatedHealth:
    return EmulatedHealth(battery_soc=20)


def robot_settings(data_dir: Path, port: int, camera_url: str) -> Settings:
    """The service of an emulated colour-only robot on loopback `port`."""
    return Settings(
        data_dir=data_dir,
        token="web-test-token-" + "r" * 24,
        runner={"live_fps": 0.0},
        go1=go1_values(port),
        camera=loopback_camera(camera_url, emulator_depth=False),
        health=loopback_health(sample_period_s=0.5),
    )


@pytest.fixture(scope="module")
def robot_service(
    tmp_path_factory: pytest.TempPathFactory, emulated: EmulatedHealth
) -> Iterator[LiveService]:
    with EmulatorThread(emulated) as emu:
        data_dir = tmp_path_factory.mktemp("vlmpc-robot-panel")
        yield from serve(robot_settings(data_dir, emu.port, emu.camera_url))


@pytest.fixture(scope="module")
def falling_service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveService]:
    """A robot that falls 8 s into its first walk (the page is open by then: a loaded box once
    ran the emulator's sim 2.5 s behind the wall clock, and a 4 s fall came before the page),
    emulated in its own process: a trial moves it at 500 Hz, which a thread beside a busy
    service and browser driver cannot promise."""
    flags = ("--course", "indoor-1", "--camera-port", "0", "--no-depth", "--battery", "80")
    with EmulateProcess(*flags, "--fall-after", "8") as emu:
        data_dir = tmp_path_factory.mktemp("vlmpc-robot-fall")
        yield from serve(robot_settings(data_dir, emu.port, emu.camera_url))


@pytest.fixture
def robot_page(browser: Browser, robot_service: LiveService) -> Iterator[Page]:
    yield from open_page(browser, robot_service.url)


def test_a_red_check_disables_start_with_its_reason(
    robot_page: Page, robot_service: LiveService, emulated: EmulatedHealth
) -> None:
    page = robot_page
    page.goto("/#/start")
    expect(page.locator("#in-robot option")).not_to_have_count(0)
    page.select_option("#in-robot", "emulator")
    page.select_option("#in-method", "offline")
    card = page.locator('#robot-panel .robot-card[data-backend="emulator"]')
    battery = card.locator('li[data-check="battery"]')
    expect(battery).to_have_attribute("data-status", "fail", timeout=20_000)
    expect(battery).to_contain_text("20 %")
    expect(card.locator('li[data-check="depth"]')).to_have_attribute("data-status", "fail")
    expect(card.locator('li[data-check="link"]')).to_have_attribute("data-status", "ok")
    expect(card.locator('li[data-check="level"]')).to_have_attribute("data-status", "ok")
    expect(page.locator("#start-submit")).to_be_disabled()
    blockers = page.locator("#start-blockers")
    expect(blockers).to_contain_text("battery")
    expect(blockers).to_contain_text("start minimum 30 %")
    expect(blockers).to_contain_text("depth")
    # the panel alone, as docs/img/dashboard/robot-panel.png shows it
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    page.locator("#robot-health").screenshot(path=str(SCREENSHOTS / "robot-panel.png"))
    screenshot(page, "start-robot-blocked")

    # the method without a depth need leaves only the battery; a charged battery frees Start
    page.select_option("#in-method", "random")
    expect(card.locator('li[data-check="depth"]')).to_have_attribute("data-status", "warn")
    expect(blockers).not_to_contain_text("depth")
    emulated.battery_soc = 80
    expect(battery).to_have_attribute("data-status", "ok", timeout=20_000)
    expect(page.locator("#start-submit")).to_be_enabled()
    expect(blockers).to_be_hidden()


def test_a_fall_during_a_trial_is_a_banner_on_the_live_page(
    browser: Browser, falling_service: LiveService
) -> None:
    episode = falling_service.start_episode(backend="emulator", method="random")
    for page in open_page(browser, falling_service.url):
        page.goto(f"/#/episodes/{episode['id']}")
        banner = page.locator("#robot-banner")
        expect(banner).to_contain_text(re.compile(r"fall: roll \+80°"), timeout=30_000)
        expect(banner).to_contain_text("e-stop")
        ended = falling_service.wait_for(episode["id"], lambda e: e["state"] == "stopped")
        assert "fall" in ended["end_reason"]
        screenshot(page, "live-robot-fall")
