"""`vlmpc mcp`: an MCP server on stdin/stdout for an agent, driving a running `vlmpc serve`."""

from __future__ import annotations

import logging

import typer

from server.cli.config import load_settings


def mcp(
    url: str = typer.Option(None, help="The service's URL (default: mcp.url, 127.0.0.1:8000)."),
) -> None:
    """Serve the MCP tools over stdio (for Claude Desktop and other MCP clients).

    The tools call the service at --url with the API token (VLMPC_MCP__TOKEN, VLMPC_TOKEN or
    the service's DATA_DIR/token); start the service first with `vlmpc serve`.
    """
    import anyio

    from server.logs import configure
    from server.mcp.stdio import client_token, serve_stdio

    settings = load_settings()
    if url is not None:
        settings = settings.model_copy(update={"mcp": settings.mcp.model_copy(update={"url": url})})
    token = client_token(settings)
    configure(settings.log_level, settings.log_format, secrets=[token] if token else [])
    if settings.log_level not in ("debug", "trace"):  # one line per REST call: debug only
        logging.getLogger("httpx").setLevel(logging.WARNING)
    if token is None:
        typer.echo(
            "warning: no API token (VLMPC_MCP__TOKEN, VLMPC_TOKEN or DATA_DIR/token): "
            "starting, stopping and deciding will be refused",
            err=True,
        )
    anyio.run(serve_stdio, settings, token)
