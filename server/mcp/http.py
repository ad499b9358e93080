"""The MCP tools at `/mcp` in the service: streamable HTTP, the API token as the bearer token.

A request without `Authorization: Bearer <the API token>` is answered 401 before the MCP
layer sees it (`BearerGate`), and nothing about the token is logged. The tools reach the
service through an httpx client on an in-process ASGI transport to this same app: one
implementation for both transports (`vlmpc mcp` uses the same tools over the network), with
no socket and no port to know, and every call checked and mapped exactly as a REST call is.

Stateless JSON mode: the tools never call back into the client, so a session per client
would only hold memory; each POST is answered with one JSON body.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import httpx
from fastapi import FastAPI
from mcp.server.streamable_http_manager import StreamableHTTPASGIApp
from starlette.datastructures import Headers
from starlette.responses import JSONResponse
from starlette.routing import Route
from starlette.types import ASGIApp, Receive, Scope, Send

from server.api.deps import token_ok
from server.mcp.client import ServiceClient
from server.mcp.tools import build_server
from server.settings import Settings

PATH = "/mcp"
IN_PROCESS_URL = "http://vlmpc.in-process"
#: A JSON-RPC error body, so an MCP client shows the reason and not only "401".
REFUSED = {
    "jsonrpc": "2.0",
    "id": None,
    "error": {
        "code": -32001,
        "message": "401 unauthorised: missing or wrong token; send Authorization: Bearer <token>",
    },
}


class BearerGate:
    """ASGI wrapper: only a request bearing the API token reaches the MCP app."""

    def __init__(self, app: ASGIApp, mount: McpMount) -> None:
        self.app = app
        self.mount = mount

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http" and not self._authorised(scope):
            response = JSONResponse(
                REFUSED, status_code=401, headers={"WWW-Authenticate": "Bearer"}
            )
            await response(scope, receive, send)
            return
        await self.app(scope, receive, send)

    def _authorised(self, scope: Scope) -> bool:
        scheme, _, value = Headers(scope=scope).get("authorization", "").partition(" ")
        token = self.mount.token
        return token is not None and scheme.lower() == "bearer" and token_ok(value.strip(), token)


class McpMount:
    """The `/mcp` route on `app`; `running()` (in the app's lifespan) serves it."""

    def __init__(self, app: FastAPI, settings: Settings) -> None:
        self.app = app
        self.token: str | None = None
        self.service = ServiceClient("in-process", same_clock=True)
        self.server = build_server(self.service)
        # Builds the session manager (DNS-rebinding protection on when bound to loopback).
        self.server.streamable_http_app(
            streamable_http_path=PATH,
            stateless_http=True,
            json_response=True,
            host=settings.server.host,
        )
        endpoint = BearerGate(StreamableHTTPASGIApp(self.server.session_manager), self)
        app.router.routes.append(Route(PATH, endpoint=endpoint, include_in_schema=False))

    @asynccontextmanager
    async def running(self, token: str, timeout_s: float = 60.0) -> AsyncIterator[None]:
        self.token = token
        self.service.open(
            httpx.AsyncClient(
                transport=httpx.ASGITransport(app=self.app),
                base_url=IN_PROCESS_URL,
                headers={"Authorization": f"Bearer {token}"},
                timeout=timeout_s,
            )
        )
        try:
            async with self.server.session_manager.run():
                yield
        finally:
            self.token = None
            await self.service.aclose()
