"""Alembic driven from code: upgrade/downgrade on an async engine, and the start-up check.

The default SQLite database is created and migrated on first start. Any other database must
already be at the head revision: a database behind its migrations is refused with a message
that says what to run, because migrating a shared PostgreSQL is the operator's decision.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Connection
from sqlalchemy.ext.asyncio import AsyncEngine

from server.errors import DatabaseBehindError

ROOT = Path(__file__).resolve().parents[2]
SCRIPT_LOCATION = ROOT / "migrations"
ALEMBIC_INI = ROOT / "alembic.ini"


def alembic_config(url: str | None = None) -> Config:
    """A Config pointing at migrations/; `url` is informational (the connection is passed in)."""
    cfg = Config(str(ALEMBIC_INI)) if ALEMBIC_INI.is_file() else Config()
    cfg.set_main_option("script_location", str(SCRIPT_LOCATION))
    if url is not None:
        cfg.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    return cfg


def head_revision() -> str | None:
    return ScriptDirectory.from_config(alembic_config()).get_current_head()


def _current(connection: Connection) -> str | None:
    return MigrationContext.configure(connection).get_current_revision()


async def current_revision(engine: AsyncEngine) -> str | None:
    async with engine.connect() as conn:
        return await conn.run_sync(_current)


async def upgrade(engine: AsyncEngine, revision: str = "head") -> None:
    await _run(engine, lambda cfg: command.upgrade(cfg, revision))


async def downgrade(engine: AsyncEngine, revision: str = "base") -> None:
    await _run(engine, lambda cfg: command.downgrade(cfg, revision))


async def _run(engine: AsyncEngine, action: Callable[[Config], None]) -> None:
    def run(connection: Connection) -> None:
        cfg = alembic_config()
        cfg.attributes["connection"] = connection
        action(cfg)

    async with engine.begin() as conn:
        await conn.run_sync(run)


async def ensure_schema(engine: AsyncEngine, *, auto_upgrade: bool) -> str | None:
    """Migrate (when allowed) or check that the database is at head; return the revision."""
    head = head_revision()
    current = await current_revision(engine)
    if current == head:
        return current
    if auto_upgrade:
        await upgrade(engine)
        return head
    raise DatabaseBehindError(
        f"database is at revision {current or 'none (empty)'}, this vlmpc needs {head}: "
        "run `vlmpc db upgrade` (with the same VLMPC_DATABASE_URL) and start again"
    )
