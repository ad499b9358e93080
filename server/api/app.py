"""The FastAPI application: `create_app()` builds it, its lifespan opens and closes everything.

Nothing happens at import. The lifespan: data folder, token, engine, schema (SQLite migrated
on first start; another database must be at head), crash recovery, the course work (map
render workers, lookup threads) and the heap trimmer, then serve; on the way out every running
episode is stopped (robots still), the render workers are stopped and the engine disposed.
"""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from server.api import (
    chase,
    control_all,
    courses,
    episodes,
    errors,
    exports,
    goal,
    meta,
    openapi,
    results,
    robots,
    static,
    ws,
)
from server.api.limits import BodyLimit
from server.api.services import Services, load_or_create_token
from server.api.stopfirst import StopFirst
from server.backends import BackendRegistry, default_backends
from server.coursework.work import CourseWork
from server.db.engine import is_sqlite, make_engine, make_sessionmaker
from server.db.frames import FrameStore
from server.db.migrate import ensure_schema
from server.events import EventBus
from server.foxglove.live import foxglove_view
from server.mcp.http import McpMount
from server.memory import HeapTrimmer
from server.metrics import Metrics
from server.planners import PlannerRegistry, default_planners
from server.runner.manager import EpisodeManager
from server.settings import Settings, get_settings

log = logging.getLogger(__name__)

DESCRIPTION = """VLM-PC service: start single-life episodes on the MuJoCo sim or a Go1, watch them
over WebSocket, stop them at once. Calls that create or control an episode need
`Authorization: Bearer <token>` (`vlmpc serve` prints the token)."""


@asynccontextmanager
async def open_services(
    settings: Settings,
    backends: BackendRegistry | None = None,
    planners: PlannerRegistry | None = None,
) -> AsyncIterator[Services]:
    """Everything the service runs on, opened in order and closed in reverse."""
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    token = load_or_create_token(settings)
    url = settings.resolved_database_url
    engine = make_engine(url)
    try:
        revision = await ensure_schema(engine, auto_upgrade=is_sqlite(url))
        sessions = make_sessionmaker(engine)
        metrics = Metrics()
        bus = EventBus(
            settings.runner.subscriber_queue,
            metrics.dropped_frames.inc,
            metrics.dropped_watchers.inc,
        )
        backends = backends or default_backends(settings)
        planners = planners or default_planners()
        manager = EpisodeManager(
            settings, sessions, bus, FrameStore(settings.data_dir), backends, planners, metrics
        )
        await manager.recover()
        course_work = CourseWork.from_settings(settings.courses)
        trimmer = HeapTrimmer()
        trimmer.start()
        services = Services(
            settings,
            engine,
            sessions,
            bus,
            manager,
            metrics,
            backends,
            planners,
            token,
            revision,
            course_work,
        )
        try:
            yield services
        finally:
            await manager.shutdown()
            bus.close()
            await course_work.close()
            await trimmer.close()
    finally:
        await engine.dispose()


def create_app(
    settings: Settings | None = None,
    *,
    backends: BackendRegistry | None = None,
    planners: PlannerRegistry | None = None,
) -> FastAPI:
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        async with (
            open_services(settings, backends, planners) as services,
            mcp.running(services.token),
            foxglove_view(services) as view,  # off unless server.foxglove_port is set
        ):
            app.state.services = services
            app.state.foxglove = view
            yield

    app = FastAPI(title="vlmpc", version="0.1.0", description=DESCRIPTION, lifespan=lifespan)
    if settings.server.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.server.cors_origins,
            allow_methods=["GET", "POST"],
            allow_headers=["Authorization", "Content-Type"],
        )
    errors.install(app)
    app.add_middleware(BodyLimit, max_bytes=settings.server.max_body_bytes)
    app.add_middleware(StopFirst)  # outermost: a stop tells the robot before anything else
    app.include_router(episodes.router)
    app.include_router(goal.router)
    app.include_router(exports.router)
    app.include_router(chase.router)
    app.include_router(control_all.router)
    app.include_router(results.router)
    app.include_router(courses.router)
    app.include_router(meta.router)
    app.include_router(robots.router)
    app.include_router(ws.router)
    mcp = McpMount(app, settings)  # /mcp: the MCP tools, the API token as bearer
    app.include_router(static.router)
    static.mount(app, settings.server.web_dir)
    openapi.install(app)
    return app
