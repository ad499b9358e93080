"""One service's connection to a link process.

A session reads frames and hands them to its handler (the LinkServer), which applies a
controller's commands to the robot's end (`RobotEnd.apply`).
"""

from __future__ import annotations

import asyncio
import logging
from typing import Protocol, cast

from robot_driver.link.frames import Frame, FrameError, FrameReader

# logged as the link process: these lines belong to its story
log = logging.getLogger("robot_driver.link.server")


class SessionHandler(Protocol):
    def on_frame(self, session: Session, f: Frame) -> None: ...

    def on_closed(self, session: Session) -> None: ...


class Session(asyncio.Protocol):
    """One connection from a service."""

    def __init__(self, handler: SessionHandler) -> None:
        self.handler = handler
        self.reader = FrameReader()
        self.transport: asyncio.Transport | None = None
        self.pid: int | None = None
        self.released = False
        self.refused = False

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.Transport, transport)

    def data_received(self, data: bytes) -> None:
        try:
            for f in self.reader.feed(data):
                self.handler.on_frame(self, f)
        except FrameError as exc:
            log.warning("link: bad frame from pid %s (%s); closing it", self.pid, exc)
            self.close()

    def connection_lost(self, exc: Exception | None) -> None:
        self.handler.on_closed(self)

    def send(self, data: bytes) -> None:
        if self.transport is not None and not self.transport.is_closing():
            self.transport.write(data)

    @property
    def backlog(self) -> int:
        return 0 if self.transport is None else self.transport.get_write_buffer_size()

    def close(self) -> None:
        if self.transport is not None:
            self.transport.close()
