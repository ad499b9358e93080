"""Initial schema: episodes, steps, model calls, frames.

Revision ID: 0001
Revises: (none)
Create Date: 2026-12-14 01:31:12.119085
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0001"
down_revision: str | None = None
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "episodes",
        sa.Column("id", sa.String(length=32), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("started_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("ended_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("state", sa.String(length=16), nullable=False),
        sa.Column("end_reason", sa.Text(), nullable=True),
        sa.Column("success", sa.Boolean(), nullable=False),
        sa.Column("backend", sa.String(length=32), nullable=False),
        sa.Column("course", sa.String(length=64), nullable=True),
        sa.Column("location", sa.String(length=200), nullable=True),
        sa.Column("method", sa.String(length=32), nullable=False),
        sa.Column("model", sa.String(length=300), nullable=True),
        sa.Column("history", sa.String(length=64), nullable=True),
        sa.Column("skill_table", sa.String(length=64), nullable=False),
        sa.Column("task", sa.Text(), nullable=False),
        sa.Column("budget_s", sa.Float(), nullable=False),
        sa.Column("seed", sa.Integer(), nullable=True),
        sa.Column("realtime", sa.Boolean(), nullable=False),
        sa.Column("override", sa.Boolean(), nullable=False),
        sa.Column("skill_seconds", sa.Float(), nullable=False),
        sa.Column("wall_seconds", sa.Float(), nullable=False),
        sa.Column("model_seconds", sa.Float(), nullable=False),
        sa.Column("step_count", sa.Integer(), nullable=False),
        sa.Column("prompt_tokens", sa.Integer(), nullable=False),
        sa.Column("completion_tokens", sa.Integer(), nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_episodes")),
    )
    op.create_index(op.f("ix_episodes_method"), "episodes", ["method"], unique=False)
    op.create_index(op.f("ix_episodes_state"), "episodes", ["state"], unique=False)

    op.create_table(
        "frames",
        sa.Column("id", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("sha256", sa.String(length=64), nullable=False),
        sa.Column("path", sa.String(length=300), nullable=False),
        sa.Column("width", sa.Integer(), nullable=False),
        sa.Column("height", sa.Integer(), nullable=False),
        sa.Column("size", sa.Integer(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_frames")),
        sa.UniqueConstraint("sha256", name=op.f("uq_frames_sha256")),
    )
    op.create_table(
        "steps",
        sa.Column("id", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("episode_id", sa.String(length=32), nullable=False),
        sa.Column("index", sa.Integer(), nullable=False),
        sa.Column("started_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("ended_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("source", sa.String(length=16), nullable=False),
        sa.Column("proposed_skill", sa.String(length=16), nullable=True),
        sa.Column("proposed_magnitude", sa.String(length=16), nullable=True),
        sa.Column("skill", sa.String(length=16), nullable=True),
        sa.Column("magnitude", sa.String(length=16), nullable=True),
        sa.Column("progress", sa.Boolean(), nullable=True),
        sa.Column("reasoning", sa.Text(), nullable=False),
        sa.Column("plan", sa.JSON(), nullable=False),
        sa.Column("raw_reply", sa.JSON(), nullable=False),
        sa.Column("usage", sa.JSON(), nullable=False),
        sa.Column("error", sa.Text(), nullable=True),
        sa.Column("decide_seconds", sa.Float(), nullable=False),
        sa.Column("skill_seconds", sa.Float(), nullable=False),
        sa.Column("wall_seconds", sa.Float(), nullable=False),
        sa.Column("applied", sa.JSON(), nullable=True),
        sa.Column("pose_before", sa.JSON(), nullable=True),
        sa.Column("pose_after", sa.JSON(), nullable=True),
        sa.Column("stopped", sa.Boolean(), nullable=False),
        sa.Column("moved", sa.Boolean(), nullable=True),
        sa.Column("goal_reached", sa.Boolean(), nullable=False),
        sa.Column("frame_id", sa.Integer(), nullable=True),
        sa.ForeignKeyConstraint(
            ["episode_id"],
            ["episodes.id"],
            name=op.f("fk_steps_episode_id_episodes"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(["frame_id"], ["frames.id"], name=op.f("fk_steps_frame_id_frames")),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_steps")),
        sa.UniqueConstraint("episode_id", "index", name="uq_steps_episode_index"),
    )
    op.create_index("ix_steps_episode", "steps", ["episode_id"], unique=False)

    op.create_table(
        "model_calls",
        sa.Column("id", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("step_id", sa.Integer(), nullable=False),
        sa.Column("episode_id", sa.String(length=32), nullable=False),
        sa.Column("attempt", sa.Integer(), nullable=False),
        sa.Column("model", sa.String(length=300), nullable=True),
        sa.Column("reply", sa.Text(), nullable=False),
        sa.Column("latency_s", sa.Float(), nullable=False),
        sa.Column("usage", sa.JSON(), nullable=False),
        sa.Column("error", sa.Text(), nullable=True),
        sa.ForeignKeyConstraint(
            ["step_id"], ["steps.id"], name=op.f("fk_model_calls_step_id_steps"), ondelete="CASCADE"
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_model_calls")),
    )
    op.create_index("ix_model_calls_episode", "model_calls", ["episode_id"], unique=False)


def downgrade() -> None:
    op.drop_index("ix_model_calls_episode", table_name="model_calls")

    op.drop_table("model_calls")
    op.drop_index("ix_steps_episode", table_name="steps")

    op.drop_table("steps")
    op.drop_table("frames")
    op.drop_index(op.f("ix_episodes_state"), table_name="episodes")
    op.drop_index(op.f("ix_episodes_method"), table_name="episodes")

    op.drop_table("episodes")
