"""Typed ORM models: episodes, their steps, the model calls behind each step, and frames.

Frames are image files under the data folder (JPEG colour; 16-bit PNG depth when kept),
addressed by the SHA-256 of their bytes; the `frames` table holds the hash and the path
relative to the data folder, so a data folder can be moved. A step's depth comes with the
camera intrinsics it was taken with, so a replay can see what the planner saw. JSON columns
hold the structured parts of a decision (plan, usage, poses).
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import (
    JSON,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    MetaData,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

NAMING = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING)


class Episode(Base):
    __tablename__ = "episodes"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    started_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))
    ended_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))
    state: Mapped[str] = mapped_column(String(16), index=True)
    end_reason: Mapped[str | None] = mapped_column(Text)
    success: Mapped[bool] = mapped_column(Boolean, default=False)

    backend: Mapped[str] = mapped_column(String(32))
    #: the robot's name (a robots file's; a shipped backend's is its kind)
    robot: Mapped[str] = mapped_column(String(32), index=True)
    course: Mapped[str | None] = mapped_column(String(64))
    location: Mapped[str | None] = mapped_column(String(200))
    method: Mapped[str] = mapped_column(String(32), index=True)
    model: Mapped[str | None] = mapped_column(String(300))
    history: Mapped[str | None] = mapped_column(String(64))
    skill_table: Mapped[str] = mapped_column(String(64))
    task: Mapped[str] = mapped_column(Text)
    budget_s: Mapped[float] = mapped_column(Float)
    seed: Mapped[int | None] = mapped_column(Integer)
    realtime: Mapped[bool] = mapped_column(Boolean, default=False)
    override: Mapped[bool] = mapped_column(Boolean, default=False)

    skill_seconds: Mapped[float] = mapped_column(Float, default=0.0)
    wall_seconds: Mapped[float] = mapped_column(Float, default=0.0)
    model_seconds: Mapped[float] = mapped_column(Float, default=0.0)
    step_count: Mapped[int] = mapped_column(Integer, default=0)
    prompt_tokens: Mapped[int] = mapped_column(Integer, default=0)
    completion_tokens: Mapped[int] = mapped_column(Integer, default=0)

    steps: Mapped[list[Step]] = relationship(
        back_populates="episode", order_by="Step.index", cascade="all, delete-orphan"
    )


class Frame(Base):
    __tablename__ = "frames"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    sha256: Mapped[str] = mapped_column(String(64), unique=True)
    path: Mapped[str] = mapped_column(String(300))
    width: Mapped[int] = mapped_column(Integer)
    height: Mapped[int] = mapped_column(Integer)
    size: Mapped[int] = mapped_column(Integer)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))


class Step(Base):
    __tablename__ = "steps"
    __table_args__ = (UniqueConstraint("episode_id", "index", name="uq_steps_episode_index"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    episode_id: Mapped[str] = mapped_column(ForeignKey("episodes.id", ondelete="CASCADE"))
    index: Mapped[int] = mapped_column(Integer)
    started_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    ended_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))

    source: Mapped[str] = mapped_column(String(16))
    proposed_skill: Mapped[str | None] = mapped_column(String(16))
    proposed_magnitude: Mapped[str | None] = mapped_column(String(16))
    skill: Mapped[str | None] = mapped_column(String(16))
    magnitude: Mapped[str | None] = mapped_column(String(16))
    progress: Mapped[bool | None] = mapped_column(Boolean)
    reasoning: Mapped[str] = mapped_column(Text, default="")
    plan: Mapped[list[Any]] = mapped_column(JSON, default=list)
    raw_reply: Mapped[list[Any]] = mapped_column(JSON, default=list)
    usage: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    error: Mapped[str | None] = mapped_column(Text)

    decide_seconds: Mapped[float] = mapped_column(Float, default=0.0)
    skill_seconds: Mapped[float] = mapped_column(Float, default=0.0)
    wall_seconds: Mapped[float] = mapped_column(Float, default=0.0)
    applied: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    pose_before: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    pose_after: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    stopped: Mapped[bool] = mapped_column(Boolean, default=False)
    moved: Mapped[bool | None] = mapped_column(Boolean)
    goal_reached: Mapped[bool] = mapped_column(Boolean, default=False)
    #: the goal detector cut the skill short (it judged the toy within reach)
    goal_seen: Mapped[bool] = mapped_column(Boolean, default=False)
    frame_id: Mapped[int | None] = mapped_column(ForeignKey("frames.id"))
    depth_frame_id: Mapped[int | None] = mapped_column(ForeignKey("frames.id"))
    intrinsics: Mapped[dict[str, Any] | None] = mapped_column(JSON)

    episode: Mapped[Episode] = relationship(back_populates="steps")
    frame: Mapped[Frame | None] = relationship(foreign_keys=[frame_id])
    depth_frame: Mapped[Frame | None] = relationship(foreign_keys=[depth_frame_id])
    model_calls: Mapped[list[ModelCall]] = relationship(
        back_populates="step", order_by="ModelCall.attempt", cascade="all, delete-orphan"
    )


class ModelCall(Base):
    """One reply the planner received for a step (a re-ask makes a second one)."""

    __tablename__ = "model_calls"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    step_id: Mapped[int] = mapped_column(ForeignKey("steps.id", ondelete="CASCADE"))
    episode_id: Mapped[str] = mapped_column(String(32))
    attempt: Mapped[int] = mapped_column(Integer)
    model: Mapped[str | None] = mapped_column(String(300))
    reply: Mapped[str] = mapped_column(Text, default="")
    latency_s: Mapped[float] = mapped_column(Float, default=0.0)
    usage: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    error: Mapped[str | None] = mapped_column(Text)

    step: Mapped[Step] = relationship(back_populates="model_calls")


Index("ix_model_calls_episode", ModelCall.episode_id)
Index("ix_steps_episode", Step.episode_id)
