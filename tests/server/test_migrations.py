"""Alembic migrations on SQLite and PostgreSQL: up, down, the models match the migrations, and
the start-up rules (SQLite migrated on first start, PostgreSQL behind refused)."""

from __future__ import annotations

from pathlib import Path

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import Connection, inspect

from server.db.engine import make_engine
from server.db.migrate import current_revision, downgrade, ensure_schema, head_revision, upgrade
from server.db.models import Base
from server.errors import DatabaseBehindError
from tests.server import postgres

TABLES = {"episodes", "steps", "model_calls", "frames"}


@pytest.fixture(params=["sqlite", "postgresql"])
async def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    if request.param == "sqlite":
        return f"sqlite+aiosqlite:///{tmp_path / 'm.db'}"
    return await postgres.new_database(request.getfixturevalue("pg_server"))


def _tables(connection: Connection) -> set[str]:
    return set(inspect(connection).get_table_names())


def _diff(connection: Connection) -> list[object]:
    context = MigrationContext.configure(connection, opts={"compare_type": True})
    return list(compare_metadata(context, Base.metadata))


async def test_upgrade_downgrade_upgrade(db_url: str) -> None:
    engine = make_engine(db_url)
    try:
        assert await current_revision(engine) is None
        await upgrade(engine)
        assert await current_revision(engine) == head_revision()
        async with engine.connect() as conn:
            assert await conn.run_sync(_tables) >= TABLES
            assert await conn.run_sync(_diff) == []
        await downgrade(engine, "base")
        assert await current_revision(engine) is None
        async with engine.connect() as conn:
            assert not TABLES & await conn.run_sync(_tables)
        await upgrade(engine)
        assert await current_revision(engine) == head_revision()
    finally:
        await engine.dispose()


async def test_a_database_behind_is_refused_unless_auto_upgraded(db_url: str) -> None:
    engine = make_engine(db_url)
    try:
        with pytest.raises(DatabaseBehindError, match="vlmpc db upgrade"):
            await ensure_schema(engine, auto_upgrade=False)
        assert await ensure_schema(engine, auto_upgrade=True) == head_revision()
        assert await ensure_schema(engine, auto_upgrade=False) == head_revision()
    finally:
        await engine.dispose()
