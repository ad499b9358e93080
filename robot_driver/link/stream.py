"""The asyncio protocol under a `LinkClient`: the link socket's bytes, as frames, to its owner."""

from __future__ import annotations

import asyncio
from typing import Protocol

from robot_driver.link.frames import Frame, FrameError, FrameReader


class Owner(Protocol):
    """What a `LinkClient` offers its stream."""

    label: str

    def _on_frame(self, f: Frame) -> None: ...

    def _lose(self, reason: str) -> None: ...

    def _on_closed(self, client: StreamClient) -> None: ...


class StreamClient(asyncio.Protocol):
    """Hands the frames of the link's socket to its owner, and its closing."""

    def __init__(self, link: Owner) -> None:
        self._link = link
        self._reader = FrameReader()
        self.transport: asyncio.BaseTransport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport

    def data_received(self, data: bytes) -> None:
        try:
            for f in self._reader.feed(data):
                self._link._on_frame(f)
        except FrameError as exc:
            self._link._lose(f"the {self._link.label} link process sent a bad frame ({exc})")

    def connection_lost(self, exc: Exception | None) -> None:
        self._link._on_closed(self)
