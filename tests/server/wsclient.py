"""A WebSocket watcher for tests: collects JSON events and the JPEG after each frame header."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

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


def decode(jpeg: bytes) -> np.ndarray:
    image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert image is not None, "frame does not decode as JPEG"
    return image


__all__ = ["ClientConnection", "Watched", "connect", "decode", "watch"]
