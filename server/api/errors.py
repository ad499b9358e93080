"""The one place that turns errors into HTTP responses and WebSocket close codes.

ServiceError subclasses carry their status. Planner errors met outside a running episode (e.g.
building a client) are 422 for bad specs and 502 for a model that failed; robot errors are 503.
`BadRequestError` is answered in the same shape as FastAPI's validation errors, so a client
handles one 422 format.
"""

from __future__ import annotations

import logging
import re

from fastapi import FastAPI, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException

from planner.errors import ModelSpecError, PlannerError, PromptError
from robot_driver.errors import RobotError
from server.errors import AuthError, BadRequestError, BusyError, ServiceError

log = logging.getLogger(__name__)
HTTP_METHODS = frozenset({"get", "put", "post", "delete", "patch", "head", "options"})


def status_and_reason(exc: Exception) -> tuple[int, str]:
    """HTTP status and the reason to show for any error the API can meet."""
    if isinstance(exc, ServiceError):
        return exc.status_code, exc.reason
    if isinstance(exc, ModelSpecError | PromptError):
        return 422, str(exc)
    if isinstance(exc, PlannerError):
        return 502, f"model: {exc}"
    if isinstance(exc, RobotError):
        return 503, f"robot: {exc}"
    return 500, "internal error"


def ws_close_code(exc: Exception) -> int:
    if isinstance(exc, ServiceError):
        return exc.ws_close_code
    status, _ = status_and_reason(exc)
    return 4000 + status if status < 500 else 1011


def error_response(exc: Exception) -> JSONResponse:
    status, reason = status_and_reason(exc)
    if isinstance(exc, BadRequestError):
        loc = [exc.location, exc.field] if exc.field else [exc.location]
        body: dict[str, object] = {"detail": [{"loc": loc, "msg": reason, "type": "value_error"}]}
    else:
        body = {"detail": reason}
        failed = getattr(exc, "failed_checks", None)
        if failed:
            body["failed_checks"] = failed  # a pre-flight's red checks, one per entry
    headers = {"WWW-Authenticate": "Bearer"} if isinstance(exc, AuthError) else None
    if isinstance(exc, BusyError):
        headers = {"Retry-After": str(exc.retry_after_s)}
    return JSONResponse(body, status_code=status, headers=headers)


def allowed_methods(app: FastAPI, path: str) -> list[str]:
    """Every method the API documents at `path` (Starlette lists only the first route's)."""
    methods: set[str] = set()
    for template, operations in app.openapi().get("paths", {}).items():
        pattern = "^" + re.sub(r"\\\{[^/]+?\\\}", "[^/]+", re.escape(template)) + "$"
        if re.match(pattern, path):
            methods |= {m.upper() for m in operations if m in HTTP_METHODS}
    return sorted(methods)


def install(app: FastAPI) -> None:
    async def handle(_request: Request, exc: Exception) -> JSONResponse:
        status, _ = status_and_reason(exc)
        if status >= 500:
            log.error("request failed: %s", exc, exc_info=exc)
        return error_response(exc)

    async def http_error(request: Request, exc: Exception) -> Response:
        response = await http_exception_handler(request, exc)  # type: ignore[arg-type]
        if response.status_code == 405:
            methods = allowed_methods(app, request.url.path)
            if methods:
                response.headers["Allow"] = ", ".join(methods)
        return response

    app.add_exception_handler(StarletteHTTPException, http_error)

    for kind in (ServiceError, PlannerError, RobotError):
        app.add_exception_handler(kind, handle)
