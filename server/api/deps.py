"""Request dependencies: the services, and the Bearer-token check for what moves a robot."""

from __future__ import annotations

import secrets

from fastapi import Depends, Request, WebSocket
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from server.api.services import Services
from server.errors import AuthError

bearer = HTTPBearer(auto_error=False, description="The API token (vlmpc serve prints it).")


# The dependencies are `async def` though they never wait: FastAPI runs a plain `def`
# dependency in its thread pool, a trip to a worker thread and back for every request — on
# the stop path two of them, each queued behind the loaded loop and the GIL.


def services_of(request: Request) -> Services:
    result: Services = request.app.state.services
    return result


async def services(request: Request) -> Services:
    """The dependency (`Depends(services)`): the running service's parts."""
    return services_of(request)


def ws_services(websocket: WebSocket) -> Services:
    result: Services = websocket.app.state.services
    return result


def token_ok(candidate: str | None, token: str) -> bool:
    return candidate is not None and secrets.compare_digest(candidate.encode(), token.encode())


async def require_token(
    request: Request,
    credentials: HTTPAuthorizationCredentials | None = Depends(bearer),
) -> None:
    token = services_of(request).token
    if credentials is None or credentials.scheme.lower() != "bearer":
        raise AuthError("missing token: send Authorization: Bearer <token>")
    if not token_ok(credentials.credentials, token):
        raise AuthError("wrong token")


def bearer_from_headers(websocket: WebSocket) -> str | None:
    header = websocket.headers.get("authorization", "")
    scheme, _, value = header.partition(" ")
    return value.strip() if scheme.lower() == "bearer" and value else None
