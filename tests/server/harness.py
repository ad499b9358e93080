"""A real vlmpc server on loopback for tests: uvicorn in the test's event loop, httpx client.

The socket is bound and listening before uvicorn starts, so requests made at once wait in the
backlog until the lifespan has run: no polling for readiness. `Lab` holds the test backends'
knobs and every robot and planner they built, so a test can look at the robot it drove.
"""

from __future__ import annotations

import asyncio
import contextlib
import socket
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from typing import Any, TypeVar

import httpx
import uvicorn

from planner.base import Decision
from robot_driver.robot import Robot
from server.api.app import create_app
from server.api.ws import UVICORN_WS_OPTIONS
from server.backends import BackendEntry, BackendRegistry, BackendSpec, default_backends
from server.events import Event, Subscription
from server.planners import (
    BuiltPlanner,
    MethodEntry,
    PlannerRegistry,
    PlannerSpec,
    default_planners,
)
from server.settings import Settings
from tests.server.fakes import FakeRobot, ScriptedPlanner, walk

TOKEN = "test-token-0123456789"
#: A small uploadable course (fill in `name`): a cushion across a room, the toy beyond it.
CUSHION_COURSE = """name = "{name}"
title = "My couch"
setting = "indoor"
bounds = [-1.0, 4.0, -1.5, 1.5]
[goal]
x = 2.5
y = 0.0
[[obstacles]]
kind = "cushion"
x = 1.2
y = 0.0
size = [0.4, 3.0, 0.1]
"""
TOML = {"Content-Type": "application/toml"}


@dataclass
class Lab:
    time_scale: float = 0.0
    goal_after: int | None = None
    fail_after: int | None = None
    frame_size: tuple[int, int] = (64, 48)
    script: list[Decision] = field(default_factory=lambda: [walk()])
    robots: list[FakeRobot] = field(default_factory=list)
    sim_robots: list[Robot] = field(default_factory=list)
    planners: list[ScriptedPlanner] = field(default_factory=list)

    def robot(self, physical: bool) -> FakeRobot:
        robot = FakeRobot(
            physical=physical,
            time_scale=self.time_scale,
            goal_after=self.goal_after,
            fail_after=self.fail_after,
            frame_size=self.frame_size,
        )
        self.robots.append(robot)
        return robot

    def backends(self, settings: Settings | None = None) -> BackendRegistry:
        registry = default_backends(settings)
        sim = registry.get("sim")
        build_real = sim.factory

        def build_sim(spec: BackendSpec) -> Robot:
            robot = build_real(spec)
            self.sim_robots.append(robot)
            return robot

        sim.factory = build_sim
        registry.register(
            BackendEntry("fake", lambda spec: self.robot(False), False, "fake sim robot")
        )
        registry.register(
            BackendEntry("fakebot", lambda spec: self.robot(True), True, "fake physical robot")
        )
        return registry

    def planner_registry(self) -> PlannerRegistry:
        registry = default_planners()

        def build(spec: PlannerSpec) -> BuiltPlanner:
            planner = ScriptedPlanner(self.script)
            self.planners.append(planner)
            return BuiltPlanner(planner)

        registry.register(MethodEntry("scripted", build, False, "test script"))
        return registry


E = TypeVar("E", bound=Event)


async def next_event(subscription: Subscription, kind: type[E], within: float = 10.0) -> E:
    """The next event of `kind` on the bus (others are skipped); fails after `within` s."""
    async with asyncio.timeout(within):
        async for event in subscription:
            if isinstance(event, kind):
                return event
    raise AssertionError(f"subscription closed before a {kind.__name__}")


def free_socket() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind(("127.0.0.1", 0))
    sock.listen(128)
    return sock


def make_settings(tmp: Any, database_url: str | None = None, **runner: Any) -> Settings:
    values: dict[str, Any] = {"budget_s": 100.0, "live_fps": 0.0, **runner}
    return Settings(
        data_dir=tmp,
        database_url=database_url,
        token=TOKEN,
        runner=values,
        defaults={"backend": "fake", "method": "scripted"},
    )


@dataclass
class LiveServer:
    url: str
    ws_url: str
    client: httpx.AsyncClient
    lab: Lab
    settings: Settings

    @property
    def auth(self) -> dict[str, str]:
        return {"Authorization": f"Bearer {TOKEN}"}

    async def create(self, expect: int = 201, **body: Any) -> dict[str, Any]:
        response = await self.client.post("/api/episodes", json=body, headers=self.auth)
        assert response.status_code == expect, response.text
        data: dict[str, Any] = response.json()
        return data

    async def get(self, episode_id: str) -> dict[str, Any]:
        response = await self.client.get(f"/api/episodes/{episode_id}")
        assert response.status_code == 200, response.text
        data: dict[str, Any] = response.json()
        return data

    async def control(self, episode_id: str, action: str, expect: int = 200) -> dict[str, Any]:
        response = await self.client.post(f"/api/episodes/{episode_id}/{action}", headers=self.auth)
        assert response.status_code == expect, response.text
        data: dict[str, Any] = response.json()
        return data

    async def wait_ended(self, episode_id: str, within: float = 30.0) -> dict[str, Any]:
        """Wait on the manager's task for the episode (the server runs in this loop)."""
        manager = self.app_state().manager
        await asyncio.wait_for(manager.wait(episode_id), within)
        return await self.get(episode_id)

    def app_state(self) -> Any:
        return self._app.state.services

    _app: Any = None


@contextlib.asynccontextmanager
async def live_server(settings: Settings, lab: Lab | None = None) -> AsyncIterator[LiveServer]:
    lab = lab or Lab()
    app = create_app(settings, backends=lab.backends(settings), planners=lab.planner_registry())
    sock = free_socket()
    port = sock.getsockname()[1]
    config = uvicorn.Config(
        app, log_level="warning", lifespan="on", timeout_graceful_shutdown=5, **UVICORN_WS_OPTIONS
    )
    server = uvicorn.Server(config)
    task = asyncio.create_task(server.serve(sockets=[sock]))
    url = f"http://127.0.0.1:{port}"
    try:
        async with httpx.AsyncClient(base_url=url, timeout=30) as client:
            await client.get("/healthz")
            live = LiveServer(url, f"ws://127.0.0.1:{port}", client, lab, settings)
            live._app = app
            yield live
    finally:
        server.should_exit = True
        await asyncio.wait_for(task, 15)
        sock.close()
