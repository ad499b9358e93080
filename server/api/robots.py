"""Robot health: `GET /api/robots` and the robot channel `WS /ws/robots`.

Both give every configured backend with its checks (green/amber/red) and figures — see
`server.health.monitor` for what is read when. `method` (default: the service's default
method) decides whether a camera without depth blocks a start.

Reading needs no token. Probing an idle robot (connecting to it, which streams the idle
command) does, as everything that talks to a robot: `GET` with the token probes every idle
physical robot; the channel probes those named in `?probe=go1,emulator` once authenticated
(an `Authorization: Bearer` header on the handshake, or a first message `{"type": "auth",
"token": "..."}`, answered `{"type": "ack", "command": "auth"}`; a wrong token, in either,
closes 4401).
The start page names the backend chosen in its form; the live view names none.

The robot channel sends `{"type": "robots", "robots": [...]}` on connect and after every
sample (`VLMPC_HEALTH__SAMPLE_PERIOD_S`), and `{"type": "robot_alert", ...}` when a running
trial is stopped for its battery or a fall (or its link goes stale). Watching needs no token.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Query, Request, WebSocket, WebSocketDisconnect

from server.api.deps import bearer_from_headers, services, token_ok
from server.api.services import Services
from server.errors import BadRequestError
from server.health.monitor import HealthMonitor
from server.health.schemas import RobotHealth

router = APIRouter(tags=["robots"])
Svc = Annotated[Services, Depends(services)]
Method = Annotated[
    str | None,
    Query(max_length=32, description="Judge depth for this method (default: the default)."),
]


@router.get(
    "/api/robots",
    response_model=list[RobotHealth],
    summary="Every backend's health: link, battery, posture, camera",
)
async def list_robots(request: Request, svc: Svc, method: Method = None) -> list[dict[str, Any]]:
    """Open to read. With `Authorization: Bearer <token>`, idle physical robots are also
    probed (connected) to read them; a missing or wrong token only skips that."""
    if method is not None and method not in svc.planners:
        raise BadRequestError(
            f"unknown method {method!r}; choose one of {svc.planners.names()}",
            field="method",
            location="query",
        )
    authorized = token_ok(_bearer(request.headers.get("authorization", "")), svc.token)
    return await svc.manager.health.reports(method, probe=authorized)


def _bearer(header: str) -> str | None:
    scheme, _, value = header.partition(" ")
    return value.strip() if scheme.lower() == "bearer" and value else None


@router.websocket("/ws/robots")
async def robot_channel(websocket: WebSocket) -> None:
    svc: Services = websocket.app.state.services
    method = websocket.query_params.get("method") or None
    probe = frozenset(n for n in websocket.query_params.get("probe", "").split(",") if n)
    if method is not None and method not in svc.planners:
        await websocket.close(code=4422, reason=f"unknown method {method!r}")
        return
    await websocket.accept()
    monitor = svc.manager.health
    authorized = token_ok(bearer_from_headers(websocket), svc.token)
    if "authorization" in websocket.headers and not authorized:
        await websocket.close(code=4401, reason="wrong token in the Authorization header")
        return
    with monitor.watch(method, probe if authorized else frozenset()) as watcher:
        sender = asyncio.create_task(_send(websocket, monitor, watcher.queue, method))
        try:
            while True:  # only `auth` is read; this also notices the client going away
                message = await websocket.receive()
                if message["type"] == "websocket.disconnect":
                    break
                if not _is_auth(message.get("text")):
                    continue
                token = json.loads(message["text"]).get("token")
                if not token_ok(str(token or ""), svc.token):
                    await websocket.close(code=4401, reason="wrong token")
                    break
                monitor.set_probe(watcher, probe)
                await websocket.send_json({"type": "ack", "command": "auth"})
        except WebSocketDisconnect:
            pass
        finally:
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await sender


def _is_auth(text: str | None) -> bool:
    try:
        message = json.loads(text) if text else None
    except ValueError:
        return False
    return isinstance(message, dict) and message.get("type") == "auth"


async def _send(
    websocket: WebSocket,
    monitor: HealthMonitor,
    queue: asyncio.Queue[dict[str, Any] | None],
    method: str | None,
) -> None:
    await websocket.send_json({"type": "robots", "robots": await monitor.current(method)})
    while True:
        message = await queue.get()
        if message is None:
            reports = [monitor.report(e, method) for e in monitor.backends.entries()]
            await websocket.send_json({"type": "robots", "robots": reports})
        else:
            await websocket.send_json({"type": "robot_alert", **message})
