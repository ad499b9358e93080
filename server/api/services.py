"""What the app holds while it runs, created by the lifespan and disposed by it."""

from __future__ import annotations

import secrets
from dataclasses import dataclass, field
from pathlib import Path

from sqlalchemy.ext.asyncio import AsyncEngine, AsyncSession, async_sessionmaker

from server.api.snapshots import Snapshots
from server.backends import BackendRegistry
from server.coursework.work import CourseWork
from server.events import EventBus
from server.metrics import Metrics
from server.planners import PlannerRegistry
from server.runner.manager import EpisodeManager
from server.settings import Settings

TOKEN_FILE = "token"


@dataclass(slots=True)
class Services:
    settings: Settings
    engine: AsyncEngine
    sessions: async_sessionmaker[AsyncSession]
    bus: EventBus
    manager: EpisodeManager
    metrics: Metrics
    backends: BackendRegistry
    planners: PlannerRegistry
    token: str
    revision: str | None
    #: map renders and course lookups, off the event loop (server.coursework)
    course_work: CourseWork
    snapshots: Snapshots = field(default_factory=Snapshots)


def load_or_create_token(settings: Settings) -> str:
    """VLMPC_TOKEN when set; else DATA_DIR/token, created (mode 600) on first start."""
    if settings.token is not None and settings.token.get_secret_value():
        return settings.token.get_secret_value()
    path: Path = settings.data_dir / TOKEN_FILE
    if path.is_file():
        existing = path.read_text(encoding="utf-8").strip()
        if existing:
            return existing
    path.parent.mkdir(parents=True, exist_ok=True)
    token = secrets.token_urlsafe(32)
    fd = path.open("w", encoding="utf-8")
    with fd:
        path.chmod(0o600)
        fd.write(token + "\n")
    return token
