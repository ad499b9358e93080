"""Stop first: a stop request tells the robot before it goes through the rest of the API.

`POST /api/episodes/{id}/stop`, `.../estop` and `POST /api/stop-all` with the right token are
recognised here, at the outside of the application, as soon as uvicorn hands the request
over: the runner is asked to end and the robot is told (`EpisodeManager.halt_first`, which for
the Go1 is a write to the link process's socket, with no wait) before routing, dependency
resolution, validation and the handler's database reads. The request then goes on as any
other: the handler's `stop()` records the end and answers with the episode, so nothing about
a stop's outcome changes, only when the robot hears of it. A request without the token, or for
an episode not running here, passes through untouched and gets its 401 / 404 / 409 from the
handler.

Pure ASGI (no request object built), so the work before the robot is told is a regular
expression on the path and a constant-time compare of the token.
"""

from __future__ import annotations

import logging
import re

from starlette.types import ASGIApp, Receive, Scope, Send

from server.api.deps import token_ok

log = logging.getLogger(__name__)

#: The stop routes: an episode's stop or e-stop, and stop-all (server.api.control_all).
STOP_PATH = re.compile(r"/api/episodes/(?P<id>[^/]{1,64})/(?P<action>stop|estop)|/api/stop-all")


def bearer_token(scope: Scope) -> str | None:
    """The Bearer token of the request's Authorization header, if it has one."""
    for name, value in scope["headers"]:
        if name == b"authorization":
            scheme, _, token = value.decode("latin-1").partition(" ")
            return token.strip() if scheme.lower() == "bearer" and token else None
    return None


class StopFirst:
    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http" and scope["method"] == "POST":
            match = STOP_PATH.fullmatch(scope["path"])
            if match is not None:
                await self._halt(scope, match)
        await self.app(scope, receive, send)

    @staticmethod
    async def _halt(scope: Scope, match: re.Match[str]) -> None:
        services = getattr(scope["app"].state, "services", None)
        if services is None or not token_ok(bearer_token(scope), services.token):
            return
        try:
            told = await services.manager.halt_first(match["id"], estop=match["action"] == "estop")
            # stop-all answers with these too: one may have ended before the handler looks
            scope.setdefault("state", {})["halted_first"] = told
        except Exception:
            # The handler's stop() still runs and tells the robot; this only came first.
            log.exception("stop first: %s", scope["path"])
