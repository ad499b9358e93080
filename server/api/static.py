"""The dashboard's static files from web/, and how its page gets the API token.

Choice (documented in docs/api.md): `GET /` serves `web/index.html`; when the client connects
from loopback (127.0.0.1 or ::1) the server puts the token into the page as
`<meta name="vlmpc-token" content="…">`, with `Cache-Control: no-store`. The token never
appears in a URL (so never in access logs or browser history), and clients on other hosts get
the page without it (they paste it once; the page may keep it in sessionStorage). Turn the
injection off with VLMPC_SERVER__INJECT_TOKEN_FOR_LOOPBACK=false (e.g. behind a reverse proxy
on the same host, where every client looks like loopback).
"""

from __future__ import annotations

import html
import os
from pathlib import Path

from fastapi import APIRouter, FastAPI, Request
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles
from starlette.responses import Response
from starlette.types import Scope

from server.api.deps import services_of

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_WEB_DIR = ROOT / "web"
LOOPBACK = frozenset({"127.0.0.1", "::1", "localhost"})
PLACEHOLDER = """<!doctype html><html><head><meta charset="utf-8"><title>vlmpc</title></head>
<body><h1>vlmpc</h1><p>The dashboard is not installed (no web/index.html).
The API is at <a href="/docs">/docs</a>.</p></body></html>"""

router = APIRouter(include_in_schema=False)


def web_dir(request: Request) -> Path:
    configured = services_of(request).settings.server.web_dir
    return configured if configured is not None else DEFAULT_WEB_DIR


def is_loopback(request: Request) -> bool:
    return request.client is not None and request.client.host in LOOPBACK


def inject_token(page: str, token: str) -> str:
    meta = f'<meta name="vlmpc-token" content="{html.escape(token, quote=True)}">'
    lower = page.lower()
    at = lower.find("</head>")
    if at < 0:
        return meta + page
    return page[:at] + meta + page[at:]


@router.get("/", response_class=HTMLResponse)
@router.get("/index.html", response_class=HTMLResponse)
async def index(request: Request) -> HTMLResponse:
    svc = services_of(request)
    path = web_dir(request) / "index.html"
    page = path.read_text(encoding="utf-8") if path.is_file() else PLACEHOLDER
    if svc.settings.server.inject_token_for_loopback and is_loopback(request):
        page = inject_token(page, svc.token)
    return HTMLResponse(page, headers={"Cache-Control": "no-store"})


class RevalidatedStaticFiles(StaticFiles):
    """Static files the browser must revalidate before use (`Cache-Control: no-cache`).

    The ETag and Last-Modified StaticFiles sends make the check a 304 when nothing changed,
    and an upgraded dashboard is picked up on the next load instead of mixing old modules
    with new ones.
    """

    def file_response(
        self,
        full_path: str | os.PathLike[str],
        stat_result: os.stat_result,
        scope: Scope,
        status_code: int = 200,
    ) -> Response:
        response = super().file_response(full_path, stat_result, scope, status_code)
        response.headers["Cache-Control"] = "no-cache"
        return response


def mount(app: FastAPI, folder: Path | None) -> None:
    """Serve each folder of web/ (css/, js/, …) under its own path.

    Not one mount at `/`: that would answer every unknown path and method of the API too.
    """
    target = folder if folder is not None else DEFAULT_WEB_DIR
    if not target.is_dir():
        return
    for child in sorted(target.iterdir()):
        if child.is_dir() and not child.name.startswith((".", "_")) and child.name != "api":
            app.mount(
                f"/{child.name}",
                RevalidatedStaticFiles(directory=child),
                name=f"web-{child.name}",
            )
