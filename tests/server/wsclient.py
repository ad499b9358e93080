"""WebSocket watchers for tests: one that collects JSON events and the JPEG after each frame
header, one that keeps the messages as received, and one that stops reading."""

from __future__ import annotations

import asyncio
import base64
import contextlib
import json
import socket
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import urlsplit

import cv2
import numpy as np
from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import ConnectionClosed


@dataclass
class Watched:
    snapshot: dict[str, Any]
    events: list[dict[str, Any]] = field(default_factory=list)
    frames: list[tuple[dict[str, Any], bytes]] = field(default_factory=list)
    close_code: int | None = None

    def types(self) -> list[str]:
        return [e["type"] for e in self.events]

    def of(self, kind: str) -> list[dict[str, Any]]:
        return [e for e in self.events if e["type"] == kind]


async def watch(ws: ClientConnection) -> Watched:
    """Read until the server closes: the snapshot, then events; check frame pairing."""
    first = json.loads(await ws.recv())
    assert first["type"] == "snapshot", first
    watched = Watched(snapshot=first)
    header: dict[str, Any] | None = None
    try:
        async for message in ws:
            if isinstance(message, bytes):
                assert header is not None, "binary frame without a header"
                assert len(message) == header["size"]
                watched.frames.append((header, message))
                header = None
                continue
            assert header is None, "frame header not followed by its JPEG"
            event = json.loads(message)
            watched.events.append(event)
            if event["type"] == "frame":
                header = event
    except ConnectionClosed:
        pass
    watched.close_code = ws.close_code
    return watched


@dataclass
class Raw:
    """What one viewer received after its snapshot: each event's text as it came, with the
    JPEG message that followed a frame header (else None)."""

    snapshot: dict[str, Any]
    messages: list[tuple[str, bytes | None]] = field(default_factory=list)
    frames: int = 0
    close_code: int | None = None


async def read_raw(ws: ClientConnection) -> Raw:
    """Read until the server closes; checks that every frame header has its JPEG next."""
    async with ws:
        raw = Raw(snapshot=json.loads(await ws.recv()))
        header: str | None = None
        try:
            async for message in ws:
                if isinstance(message, bytes):
                    assert header is not None, "binary frame without a header"
                    raw.messages.append((header, message))
                    raw.frames += 1
                    header = None
                    continue
                assert header is None, "frame header not followed by its JPEG"
                if json.loads(message)["type"] == "frame":
                    header = message
                else:
                    raw.messages.append((message, None))
        except ConnectionClosed:
            pass
    raw.close_code = ws.close_code
    return raw


@contextlib.asynccontextmanager
async def stalled_socket(base_url: str, path: str) -> AsyncIterator[socket.socket]:
    """A WebSocket client that completes the handshake and then never reads again; its receive
    buffer is tiny, so what the server writes to it backs up at once."""
    parts = urlsplit(base_url)
    host, port = parts.hostname or "127.0.0.1", parts.port or 80
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.setblocking(False)
    loop = asyncio.get_running_loop()
    key = base64.b64encode(b"vlmpc stalled 16").decode()
    request = (
        f"GET {path} HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
        f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
    )
    try:
        await loop.sock_connect(sock, (host, port))
        await loop.sock_sendall(sock, request.encode("ascii"))
        response = await loop.sock_recv(sock, 4096)
        assert response.startswith(b"HTTP/1.1 101"), response
        yield sock
    finally:
        sock.close()


def decode(jpeg: bytes) -> np.ndarray:
    image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert image is not None, "frame does not decode as JPEG"
    return image


__all__ = [
    "ClientConnection",
    "Raw",
    "Watched",
    "connect",
    "decode",
    "read_raw",
    "stalled_socket",
    "watch",
]
