"""Errors of the service, each with the HTTP status and WebSocket close code it maps to.

ServiceError
├── NotFoundError            unknown episode, step, frame, course …        404 / 4404
├── ConflictError            the robot is busy, a cap is reached           409 / 4409
│   └── InvalidTransitionError  e.g. resume an episode that is not paused  409 / 4409
├── BadRequestError          a value the schema allows but we cannot use   422 / 4422
├── AuthError                missing or wrong token                        401 / 4401
├── PayloadTooLargeError     a body or an export over its size limit       413 / 1009
├── DatabaseBehindError      the database needs `vlmpc db upgrade`         503
├── BusyError                e.g. every map renderer busy: try again       503 / 1013
└── TooSlowError             work stopped at its time limit (a map render) 504 / 1011

Planner and robot_driver errors are converted in `server.api.errors`, the one handler.
"""

from __future__ import annotations


class ServiceError(Exception):
    status_code: int = 500
    ws_close_code: int = 1011

    @property
    def reason(self) -> str:
        return str(self) or type(self).__name__


class NotFoundError(ServiceError):
    status_code = 404
    ws_close_code = 4404


class ConflictError(ServiceError):
    status_code = 409
    ws_close_code = 4409


class InvalidTransitionError(ConflictError):
    pass


class BadRequestError(ServiceError):
    """A request value we cannot use; `field` names it and `location` says where it was
    (`body`, `query`, `path`), reported like a validation error: `loc = [location, field]`."""

    status_code = 422
    ws_close_code = 4422

    def __init__(self, message: str, *, field: str | None = None, location: str = "body") -> None:
        super().__init__(message)
        self.field = field
        self.location = location


class AuthError(ServiceError):
    status_code = 401
    ws_close_code = 4401


class PayloadTooLargeError(ServiceError):
    status_code = 413
    ws_close_code = 1009


class DatabaseBehindError(ServiceError):
    status_code = 503


class BusyError(ServiceError):
    """The work cannot start now (its queue is full, or it waited too long for a worker);
    `retry_after_s` is sent as `Retry-After`."""

    status_code = 503
    ws_close_code = 1013

    def __init__(self, message: str, *, retry_after_s: int = 5) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s


class TooSlowError(ServiceError):
    """Work that ran over its time limit and was stopped (the worker doing it is killed)."""

    status_code = 504
