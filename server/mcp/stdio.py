"""`vlmpc mcp`: the MCP tools over stdio, driving a running service over its REST API.

An MCP client (Claude Desktop, an agent framework) starts this as a subprocess and speaks
JSON-RPC on its stdin/stdout; every tool call becomes REST calls to the service named by
`mcp.url` with the token from `mcp.token` (else `VLMPC_TOKEN`, else the service's
`DATA_DIR/token` when it runs on this machine). Logs go to stderr, the token masked.
"""

from __future__ import annotations

import httpx

from server.api.services import TOKEN_FILE
from server.mcp.client import ServiceClient
from server.mcp.tools import build_server
from server.settings import Settings


def client_token(settings: Settings) -> str | None:
    """The token the stdio server sends: mcp.token, the service's token setting, or the
    token file a service on this machine wrote (read, never created)."""
    for secret in (settings.mcp.token, settings.token):
        if secret is not None and secret.get_secret_value():
            return secret.get_secret_value()
    path = settings.data_dir / TOKEN_FILE
    if path.is_file():
        return path.read_text(encoding="utf-8").strip() or None
    return None


async def serve_stdio(settings: Settings, token: str | None) -> None:
    """Serve the tools on stdin/stdout until the client closes them."""
    service = ServiceClient(settings.mcp.url)
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    service.open(
        httpx.AsyncClient(
            base_url=settings.mcp.url.rstrip("/"), headers=headers, timeout=settings.mcp.timeout_s
        )
    )
    try:
        await build_server(service).run_stdio_async()
    finally:
        await service.aclose()
