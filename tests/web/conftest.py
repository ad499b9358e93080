"""A real service on loopback (uvicorn in a thread, sim backend, offline planner) and one headless
Chromium for the whole session, driven by Playwright.

The browser is Debian's chromium (`playwright install` is never run). Screenshots the tests take
go to `VLMPC_SCREENSHOT_DIR` (default: data/screenshots/dashboard, git-ignored).
"""

from __future__ import annotations

import os
import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import pytest
import uvicorn
from playwright.sync_api import Browser, Page, sync_playwright

from server.api.app import create_app
from server.api.ws import UVICORN_WS_OPTIONS
from server.settings import ModelSettings, RunnerSettings, Settings

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
ROOT = Path(__file__).resolve().parents[2]
SCREENSHOTS = Path(
    os.environ.get("VLMPC_SCREENSHOT_DIR", ROOT / "data" / "screenshots" / "dashboard")
)
STARTUP_TIMEOUT_S = 30.0
LAPTOP = {"width": 1440, "height": 900}


#: a model name the web service's price table knows (tests run it on the scripted server)
PRICED_MODEL = "scripted-vl"


@dataclass
class LiveService:
    url: str
    token: str
    data_dir: Path

    def client(self) -> httpx.Client:
        return httpx.Client(
            base_url=self.url,
            headers={"Authorization": f"Bearer {self.token}"},
            timeout=30.0,
        )

    def start_episode(self, **body: Any) -> dict[str, Any]:
        with self.client() as client:
            response = client.post("/api/episodes", json=body)
        assert response.status_code == 201, response.text
        result: dict[str, Any] = response.json()
        return result

    def episode(self, episode_id: str) -> dict[str, Any]:
        with self.client() as client:
            response = client.get(f"/api/episodes/{episode_id}")
        response.raise_for_status()
        result: dict[str, Any] = response.json()
        return result

    def wait_for(self, episode_id: str, done: Any, within: float = 60.0) -> dict[str, Any]:
        """Poll the episode until `done(episode)` holds; fail after `within` seconds."""
        deadline = time.monotonic() + within
        while True:
            episode = self.episode(episode_id)
            if done(episode):
                return episode
            if time.monotonic() > deadline:
                raise AssertionError(f"episode {episode_id} never got there: {episode['state']}")
            time.sleep(0.1)

    def stop_all(self) -> None:
        with self.client() as client:
            for episode in client.get("/api/episodes?limit=100").json()["episodes"]:
                if episode["state"] in ("created", "running", "paused"):
                    client.post(f"/api/episodes/{episode['id']}/stop")


def free_socket() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind(("127.0.0.1", 0))
    return sock


def serve(settings: Settings) -> Iterator[LiveService]:
    """The service for `settings` under uvicorn in a thread on a free loopback port (a fixture
    body); every episode still running is stopped before it shuts down."""
    server = uvicorn.Server(
        uvicorn.Config(
            create_app(settings),
            log_level="warning",
            lifespan="on",
            access_log=False,
            **UVICORN_WS_OPTIONS,
        )
    )
    sock = free_socket()
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    while not server.started:
        if not thread.is_alive() or time.monotonic() > deadline:
            raise RuntimeError("the service did not start")
        time.sleep(0.02)
    token = settings.token.get_secret_value()  # type: ignore[union-attr]
    live = LiveService(f"http://127.0.0.1:{sock.getsockname()[1]}", token, settings.data_dir)
    try:
        yield live
    finally:
        live.stop_all()
        server.should_exit = True
        thread.join(timeout=20)
        sock.close()


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveService]:
    data_dir = tmp_path_factory.mktemp("vlmpc-web")
    prices = data_dir / "prices.toml"  # prices the scripted model (results page, cost table)
    prices.write_text(
        f'[models."{PRICED_MODEL}"]\ninput = 2.5\ncached_input = 1.25\noutput = 10\n', "utf-8"
    )
    settings = Settings(
        data_dir=data_dir,
        token="web-test-token-" + "x" * 24,
        runner=RunnerSettings(live_fps=5.0, max_sim_episodes=4),
        models=ModelSettings(price_table=prices),
    )
    yield from serve(settings)


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    """One Chromium per test module. Playwright's sync API keeps its event loop running while
    it is open, and pytest-asyncio cannot start one beside it: with two xdist workers any
    test may follow a browser test on the same worker, so Playwright stops after each module."""
    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            yield chromium
        finally:
            chromium.close()


def open_page(browser: Browser, url: str) -> Iterator[Page]:
    """A fresh tab on `url` (a fixture body): fails the test on any JavaScript error."""
    context = browser.new_context(viewport=LAPTOP, base_url=url)
    tab = context.new_page()
    errors: list[str] = []
    tab.on("pageerror", lambda exc: errors.append(str(exc)))
    try:
        yield tab
    finally:
        context.close()
    assert not errors, f"JavaScript errors on the page: {errors}"


@pytest.fixture
def page(browser: Browser, service: LiveService) -> Iterator[Page]:
    yield from open_page(browser, service.url)


def screenshot(page: Page, name: str) -> Path:
    """Save a screenshot of what the test sees (for the docs and for a human to look at)."""
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOTS / f"{name}.png"
    page.screenshot(path=str(path))
    return path


#: From the browser's stop request to the episode's recorded end, on a loaded 2-core machine.
STOPPED_WITHIN_S = 3.0


@contextmanager
def stop_sent(page: Page, command: str = "stop") -> Iterator[list[float]]:
    """Catch the browser's POST …/{command} made inside the block; yields a list that then holds
    the epoch second the browser sent it. A bound on how fast a stop acts starts there: how
    soon a loaded machine's browser turns a key or click into a request is not the server's."""
    sent: list[float] = []
    with page.expect_request(lambda r: r.method == "POST" and r.url.endswith(command)) as caught:
        yield sent
    request = caught.value
    request.response()  # the timing is complete once the response has arrived
    sent.append(request.timing["startTime"] / 1000)
