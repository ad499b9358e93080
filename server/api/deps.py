"""Request dependencies: the services, and the Bearer-token check for what moves a robot."""

from __future__ import annotations

import secrets

from fastapi import Depends, Request, WebSocket
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from server.api.services import Services
from server.errors import AuthError

bearer = HTTPBearer(auto_error=False, description="The API token (vlmpc serve prints it).")


def services(request: Request) -> Services:
    result: Services = request.app.state.services
    return result


def ws_services(websocket: WebSocket) -> Services:
    result: Services = websocket.app.state.services
    return result


def token_ok(candidate: str | None, token: str) -> bool:
    return candidate is not None and secrets.compare_digest(candidate.encode(), token.encode())


def require_token(
    request: Request,
    credentials: HTTPAuthorizationCredentials | None = Depends(bearer),
) -> None:
    token = services(request).token
    if credentials is None or credentials.scheme.lower() != "bearer":
        raise AuthError("missing token: send Authorization: Bearer <token>")
    if not token_ok(credentials.credentials, token):
        raise AuthError("wrong token")


def bearer_from_headers(websocket: WebSocket) -> str | None:
    header = websocket.headers.get("authorization", "")
    scheme, _, value = header.partition(" ")
    return value.strip() if scheme.lower() == "bearer" and value else None
