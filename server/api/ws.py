"""WebSocket `/ws/episodes/{id}`: a snapshot, then the episode's events; control with the token.

On connect the client first gets `{"type": "snapshot", "episode": {... "steps": [...]}, "seq": N,
"current": {...} | null}` (the episode as `GET /api/episodes/{id}` returns it, the last event
sequence number, and the step in flight: see `server.runner.inflight`), then every event as
JSON. A `frame` event is followed by one binary message: its JPEG. Events with
`seq <= N` are already in the snapshot; steps may arrive twice around the snapshot (dedupe by
`step`). When the episode ends the server closes with 1000.

Watching needs no token. To control, authenticate with an `Authorization: Bearer` header on
the handshake, or (browsers cannot set headers) send `{"type": "auth", "token": "..."}` first.
Commands: `{"type": "stop" | "estop" | "pause" | "resume" | "success"}`,
`{"type": "override", "enabled": true}`, `{"type": "decision", "action": "approve" | "replace"
| "skip", "skill": "Crawl", "magnitude": "Small"}`, `{"type": "goal", "reached": true | false}`
(the answer to a goal proposal); each gets `{"type": "ack", "command": ...}`
or `{"type": "command_error", "command": ..., "status": 409, "detail": "..."}`.

Close codes: 4404 unknown episode, 4401 wrong token, 1013 the client fell too far behind
(reconnect for a new snapshot), 1003 a binary message and 1007 a message that is not a JSON
object (that socket only), 1000 episode ended.

Fan-out: every viewer sends `Event.encoded()`, the one encoding of each event (its text and a
frame's JPEG are the same objects on every socket). Each viewer has its own bounded queue (a
bus subscription) and its own sender task, so a slow viewer skips frames and one that stops
reading only stalls itself: once its queue overflows it is dropped (`_drop`) and everyone
else, and the runner, carry on.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from typing import Any

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from pydantic import ValidationError

from server.api.deps import bearer_from_headers, token_ok
from server.api.episodes import load_detail
from server.api.errors import status_and_reason, ws_close_code
from server.api.services import Services
from server.api.snapshots import Snapshot
from server.errors import AuthError, BadRequestError, NotFoundError, ServiceError
from server.events import EpisodeStateEvent, SubscriberOverflowError, Subscription
from server.runner.inflight import in_flight
from server.runner.operator import OperatorChoice
from server.schemas import OperatorDecision
from server.state import EpisodeState

log = logging.getLogger(__name__)
router = APIRouter()

CLOSE_NORMAL = 1000
CLOSE_TRY_AGAIN = 1013
CLOSE_UNSUPPORTED = 1003
CLOSE_INVALID = 1007
ACK_GRACE_S = 2.0
#: How long a dropped viewer's peer gets to take its 1013 close frame before it is left to the
#: transport (a peer that stopped reading never takes it).
CLOSE_GRACE_S = 2.0
SIMPLE_COMMANDS = ("stop", "estop", "pause", "resume", "success")
#: How uvicorn serves these sockets (`vlmpc serve` and the tests' servers): the sans-I/O
#: websockets protocol, without permessage-deflate. Compression is per connection (each socket
#: its own zlib stream), so it would redo for every viewer what the bus encodes once, and the
#: JPEG frames, most of the bytes, do not compress: with 20 viewers it cost more than the rest.
UVICORN_WS_OPTIONS: dict[str, Any] = {"ws": "websockets-sansio", "ws_per_message_deflate": False}


@router.websocket("/ws/episodes/{episode_id}")
async def episode_socket(websocket: WebSocket, episode_id: str) -> None:
    svc: Services = websocket.app.state.services
    await websocket.accept()
    authorized = token_ok(bearer_from_headers(websocket), svc.token)
    if "authorization" in websocket.headers and not authorized:  # as a wrong `auth` message
        error = AuthError("wrong token in the Authorization header")
        await websocket.close(code=error.ws_close_code, reason=error.reason)
        return
    subscription = svc.bus.subscribe(episode_id)
    # The sequence number and the step in flight at the moment of subscribing; viewers who
    # join at the same moment share one snapshot (`server.api.snapshots`).
    runner = svc.manager.runner(episode_id)
    snapshot = svc.snapshots.join(
        episode_id,
        svc.bus.last_seq(episode_id),
        in_flight(runner) if runner is not None else None,
        lambda: load_detail(svc, episode_id),
    )
    serving = asyncio.create_task(_serve(websocket, svc, episode_id, subscription, snapshot))
    lost = asyncio.create_task(subscription.lost())
    try:
        await asyncio.wait({serving, lost}, return_when=asyncio.FIRST_COMPLETED)
        if serving.done():
            serving.result()  # a failure other than the peer leaving is the server's to log
        else:
            # Too far behind, maybe stuck in a send to a peer that stopped reading.
            await _cancel(serving)
            await _drop(websocket)
    finally:
        await _cancel(lost)
        await _cancel(serving)
        subscription.close()


async def _cancel(task: asyncio.Task[None]) -> None:
    if not task.done():
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await task


async def _serve(
    websocket: WebSocket,
    svc: Services,
    episode_id: str,
    subscription: Subscription,
    snapshot: asyncio.Future[Snapshot],
) -> None:
    """The snapshot, then events out and commands in until either side ends."""
    authorized = token_ok(bearer_from_headers(websocket), svc.token)
    try:
        try:
            joined = await asyncio.shield(snapshot)
        except NotFoundError as exc:
            await websocket.close(code=exc.ws_close_code, reason=exc.reason)
            return
        await websocket.send_text(joined.text)
        if joined.state.terminal and svc.manager.runner(episode_id) is None:
            await websocket.close(code=CLOSE_NORMAL, reason="episode has ended")
            return
        idle = asyncio.Event()
        idle.set()
        sender = asyncio.create_task(_send_events(websocket, subscription, idle))
        receiver = asyncio.create_task(
            _receive_commands(websocket, svc, episode_id, authorized, idle)
        )
        try:
            done, _ = await asyncio.wait({sender, receiver}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            await _cancel(sender)
            await _cancel(receiver)
        for task in done:
            if not task.cancelled() and task.exception() is not None:
                log.debug("websocket %s ended: %r", episode_id, task.exception())
    except WebSocketDisconnect:
        pass


async def _drop(websocket: WebSocket) -> None:
    """Close a viewer that fell too far behind with 1013 (it reconnects for a snapshot).

    Its subscription is already closed, so it costs the bus nothing more. A peer that does not
    take the close frame within CLOSE_GRACE_S is left to the transport: what is already written
    to it is bounded (uvicorn waits for the write buffer to drain before every send)."""
    with contextlib.suppress(Exception):  # the socket may be gone, or never drain
        await asyncio.wait_for(
            websocket.close(code=CLOSE_TRY_AGAIN, reason="fell behind; reconnect for a snapshot"),
            CLOSE_GRACE_S,
        )


async def _send_events(
    websocket: WebSocket, subscription: Subscription, idle: asyncio.Event
) -> None:
    try:
        async for event in subscription:
            encoded = event.encoded()  # the one encoding every viewer sends
            await websocket.send_text(encoded.text)
            if encoded.binary is not None:
                await websocket.send_bytes(encoded.binary)
            elif isinstance(event, EpisodeStateEvent) and EpisodeState(event.state).terminal:
                # A stop sent on this socket gets its ack before the close.
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(idle.wait(), ACK_GRACE_S)
                await websocket.close(code=CLOSE_NORMAL, reason=f"episode {event.state}")
                return
    except SubscriberOverflowError as exc:
        await websocket.close(code=CLOSE_TRY_AGAIN, reason=str(exc))


async def _receive_commands(
    websocket: WebSocket, svc: Services, episode_id: str, authorized: bool, idle: asyncio.Event
) -> None:
    while True:
        idle.set()
        message = await _receive_object(websocket)
        if message is None:
            return
        idle.clear()
        command = message.get("type") if isinstance(message, dict) else None
        if command == "auth":
            if not token_ok(str(message.get("token", "")), svc.token):
                error = AuthError("wrong token")
                await websocket.close(code=error.ws_close_code, reason=error.reason)
                return
            authorized = True
            await websocket.send_json({"type": "ack", "command": "auth"})
            continue
        try:
            if not authorized:
                raise AuthError("control needs the token: send {'type': 'auth', 'token': ...}")
            await _apply(svc, episode_id, command, message)
        except (ServiceError, ValidationError) as exc:
            status, reason = (
                (422, str(exc)) if isinstance(exc, ValidationError) else status_and_reason(exc)
            )
            await websocket.send_json(
                {"type": "command_error", "command": command, "status": status, "detail": reason}
            )
            continue
        except Exception as exc:
            await websocket.close(code=ws_close_code(exc), reason="internal error")
            raise
        await websocket.send_json({"type": "ack", "command": command})


async def _receive_object(websocket: WebSocket) -> dict[str, Any] | None:
    """The next command as a JSON object; anything else closes this socket (only) with the
    reason (1003 binary, 1007 not a JSON object) and returns None."""
    raw = await websocket.receive()
    if raw["type"] == "websocket.disconnect":
        raise WebSocketDisconnect(raw.get("code", 1000))
    text = raw.get("text")
    if text is None:
        await websocket.close(code=CLOSE_UNSUPPORTED, reason="commands are JSON text messages")
        return None
    try:
        message = json.loads(text)
    except ValueError:
        message = None
    if not isinstance(message, dict):
        await websocket.close(code=CLOSE_INVALID, reason="a command must be a JSON object")
        return None
    return message


async def _apply(svc: Services, episode_id: str, command: Any, message: dict[str, Any]) -> None:
    manager = svc.manager
    if command in ("stop", "estop"):
        await manager.stop(episode_id, estop=command == "estop")
    elif command == "pause":
        await manager.pause(episode_id)
    elif command == "resume":
        await manager.resume(episode_id)
    elif command == "success":
        await manager.mark_success(episode_id)
    elif command == "override":
        enabled = message.get("enabled")
        if not isinstance(enabled, bool):
            raise BadRequestError("override needs enabled: true or false", field="enabled")
        await manager.set_override(episode_id, enabled)
    elif command == "goal":
        reached = message.get("reached")
        if not isinstance(reached, bool):
            raise BadRequestError("goal needs reached: true or false", field="reached")
        await manager.answer_goal(episode_id, reached)
    elif command == "decision":
        body = OperatorDecision.model_validate(
            {k: v for k, v in message.items() if k != "type"}, strict=False
        )
        await manager.choose(
            episode_id, OperatorChoice(body.action, skill=body.skill, magnitude=body.magnitude)
        )
    else:
        raise BadRequestError(
            f"unknown command {command!r}; expected auth, {', '.join(SIMPLE_COMMANDS)}, "
            "override, decision or goal",
            field="type",
        )
