"""Errors raised by the planner package.

PlannerError
├── PromptError               a prompt file, a task parameter or an in-context example is unusable
├── ModelSpecError            a model spec string (`openai:gpt-4o`, …) cannot be understood
├── ReplyParseError           a model reply does not end in the required words
└── VlmError                  a model call failed (after the SDK's own retries)
    ├── VlmAuthError          missing or rejected API key (401/403)
    ├── VlmRateLimitError     429 that outlasted the retries
    ├── VlmBadRequestError    the provider rejected the request (400/413/422 …)
    ├── VlmModelNotFoundError no such model at that endpoint (404)
    ├── VlmTimeoutError       no answer within the timeout
    ├── VlmServerError        5xx that outlasted the retries, or an unusable response body
    └── VlmConnectionError    the endpoint could not be reached

SDK exceptions are converted where they enter (`planner.clients.base.convert_sdk_error`) and
re-raised `from` the original. Messages never carry API keys.
"""

from __future__ import annotations


class PlannerError(Exception):
    """Base class for every planner failure."""


class PromptError(PlannerError, ValueError):
    pass


class ModelSpecError(PlannerError, ValueError):
    pass


class ReplyParseError(PlannerError, ValueError):
    """The reply does not end in the required words; `reply` is the text that failed."""

    def __init__(self, message: str, reply: str | None = None) -> None:
        super().__init__(message)
        self.reply = reply


class VlmError(PlannerError):
    """A failed model call. `status` is the HTTP status when there was one."""

    kind = "error"

    def __init__(self, message: str, *, status: int | None = None) -> None:
        super().__init__(message)
        self.status = status


class VlmAuthError(VlmError):
    kind = "auth"


class VlmRateLimitError(VlmError):
    kind = "rate_limit"


class VlmBadRequestError(VlmError):
    kind = "bad_request"


class VlmModelNotFoundError(VlmError):
    kind = "model_not_found"


class VlmTimeoutError(VlmError):
    kind = "timeout"


class VlmServerError(VlmError):
    kind = "server_error"


class VlmConnectionError(VlmError):
    kind = "connection"
