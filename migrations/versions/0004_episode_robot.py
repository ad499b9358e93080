"""The robot an episode ran on: a robots file's name, or the shipped backend's (its kind).

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-25 01:20:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0004"
down_revision: str | None = "0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("episodes") as batch:
        batch.add_column(sa.Column("robot", sa.String(32), nullable=True))
    # Before named robots, every episode ran on the robot named after its backend.
    op.execute(sa.text("UPDATE episodes SET robot = backend"))
    with op.batch_alter_table("episodes") as batch:
        batch.alter_column("robot", existing_type=sa.String(32), nullable=False)
        batch.create_index("ix_episodes_robot", ["robot"])


def downgrade() -> None:
    with op.batch_alter_table("episodes") as batch:
        batch.drop_index("ix_episodes_robot")
        batch.drop_column("robot")
