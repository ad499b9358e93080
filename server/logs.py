"""Service logs: text or one JSON object per line, each record carrying its episode and step.

The runner sets `episode_id`, its `robot` and `step` in context variables (`bind_episode`,
`bind_step`);
asyncio copies the context into every task it creates, so a line logged anywhere below a step
(the planner client, the driver, the recorder) carries both ids without passing them around.
`configure()` installs one stdlib handler on the root logger (uvicorn's loggers propagate to
it) with a filter that stamps the ids and masks the configured secrets in every message, so an
API key that reaches a log call (inside an SDK error, say) never reaches the output.
"""

from __future__ import annotations

import contextvars
import json
import logging
import sys
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from typing import Any, Literal, TextIO

LogFormat = Literal["text", "json"]
MASK = "[redacted]"
TEXT_FORMAT = "%(asctime)s %(levelname)s %(name)s [%(where)s] %(message)s"

episode_var: contextvars.ContextVar[str | None] = contextvars.ContextVar("episode_id", default=None)
step_var: contextvars.ContextVar[int | None] = contextvars.ContextVar("step", default=None)
robot_var: contextvars.ContextVar[str | None] = contextvars.ContextVar("robot", default=None)

#: LogRecord attributes that are not extras (anything else a caller passed is put in the JSON).
_STANDARD = frozenset(logging.LogRecord("", 0, "", 0, "", None, None).__dict__) | {
    "message",
    "asctime",
    "episode_id",
    "step",
    "robot",
    "where",
    "taskName",
    "color_message",
}


def bind_episode(episode_id: str | None, robot: str | None = None) -> None:
    """Make `episode_id` (on `robot`) the current episode for this task and the tasks it
    starts."""
    episode_var.set(episode_id)
    robot_var.set(robot)


def bind_step(step: int | None) -> contextvars.Token[int | None]:
    return step_var.set(step)


@contextmanager
def episode_context(episode_id: str, step: int | None = None) -> Iterator[None]:
    """Bind the ids for a block, restoring the previous ones after it."""
    episode_token = episode_var.set(episode_id)
    step_token = step_var.set(step)
    try:
        yield
    finally:
        step_var.reset(step_token)
        episode_var.reset(episode_token)


class ContextFilter(logging.Filter):
    """Stamps `episode_id` / `step` from the context and masks secrets in the message."""

    def __init__(self, secrets: Iterable[str] = ()) -> None:
        super().__init__()
        self.secrets = sorted({s for s in secrets if s}, key=len, reverse=True)

    def filter(self, record: logging.LogRecord) -> bool:
        if getattr(record, "episode_id", None) is None:
            record.episode_id = episode_var.get()
        if getattr(record, "step", None) is None:
            record.step = step_var.get()
        if getattr(record, "robot", None) is None:
            record.robot = robot_var.get()
        if self.secrets:
            message = self.mask(record.getMessage())
            if record.exc_info:
                record.exc_text = self.mask(logging.Formatter().formatException(record.exc_info))
                record.exc_info = None
            record.msg, record.args = message, None
        return True

    def mask(self, text: str) -> str:
        for secret in self.secrets:
            text = text.replace(secret, MASK)
        return text


class JsonFormatter(logging.Formatter):
    """One JSON object per record: time, level, logger, message, ids, extras, exception."""

    def format(self, record: logging.LogRecord) -> str:
        out: dict[str, Any] = {
            "ts": datetime.fromtimestamp(record.created, UTC).isoformat(timespec="milliseconds"),
            "level": record.levelname.lower(),
            "logger": record.name,
            "message": record.getMessage(),
            "episode_id": getattr(record, "episode_id", None),
            "step": getattr(record, "step", None),
            "robot": getattr(record, "robot", None),
        }
        for key, value in record.__dict__.items():
            if key not in _STANDARD and not key.startswith("_"):
                out[key] = value if isinstance(value, str | int | float | bool) else repr(value)
        if record.exc_info:
            out["exc"] = self.formatException(record.exc_info)
        elif record.exc_text:
            out["exc"] = record.exc_text
        return json.dumps(out, ensure_ascii=False)


class TextFormatter(logging.Formatter):
    def __init__(self) -> None:
        super().__init__(TEXT_FORMAT)

    def format(self, record: logging.LogRecord) -> str:
        step = getattr(record, "step", None)
        robot = getattr(record, "robot", None)
        where = f"{getattr(record, 'episode_id', None) or '-'}/{'-' if step is None else step}"
        record.where = f"{robot} {where}" if robot else where
        return super().format(record)


def configure(
    level: str = "info",
    fmt: LogFormat = "text",
    *,
    secrets: Iterable[str] = (),
    stream: TextIO | None = None,
) -> logging.Handler:
    """Route every logger (uvicorn's included) to one handler on the root logger."""
    handler = logging.StreamHandler(stream or sys.stderr)
    handler.setFormatter(JsonFormatter() if fmt == "json" else TextFormatter())
    handler.addFilter(ContextFilter(secrets))
    root = logging.getLogger()
    for old in list(root.handlers):
        if getattr(old, "_vlmpc", False):
            root.removeHandler(old)
    handler._vlmpc = True  # type: ignore[attr-defined]
    root.addHandler(handler)
    root.setLevel(level.upper())
    for name in ("uvicorn", "uvicorn.error", "uvicorn.access"):
        uvicorn_logger = logging.getLogger(name)
        uvicorn_logger.handlers.clear()
        uvicorn_logger.propagate = True
    return handler
