"""A plain WebSocket client of the public Foxglove WebSocket protocol (foxglove/ws-protocol),
written from its spec, not from the SDK: `serverInfo` and `advertise` as JSON text,
`subscribe` sent as JSON, `messageData` received as binary frames (opcode 0x01, uint32
subscription id, uint64 log time in ns, then the message).

The client offers both subprotocol names: the spec's `foxglove.websocket.v1` and
`foxglove.sdk.v1`, the only one foxglove-sdk 0.30's server accepts (it answers 400 "Missing
expected sec-websocket-protocol header" to a client offering the spec's name alone); the
messages are the same under either."""

from __future__ import annotations

import asyncio
import json
import struct
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import dataclass, field
from typing import Any

from websockets.asyncio.client import ClientConnection, connect

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
MESSAGE_DATA = 0x01
HEADER = struct.Struct("<BIQ")


@dataclass
class Message:
    topic: str
    log_time: int
    data: dict[str, Any]
    received: float


@dataclass
class FoxgloveClient:
    socket: ClientConnection
    server_info: dict[str, Any]
    channels: dict[str, dict[str, Any]] = field(default_factory=dict)  # by topic
    subscriptions: dict[int, str] = field(default_factory=dict)  # subscription id → topic

    async def advertised(self, topics: set[str], within: float = 10.0) -> None:
        """Read `advertise` messages until every topic in `topics` is known."""
        async with asyncio.timeout(within):
            while not topics <= set(self.channels):
                self._take(json.loads(await self.socket.recv()))

    def _take(self, message: dict[str, Any]) -> None:
        if message.get("op") == "advertise":
            for channel in message["channels"]:
                self.channels[channel["topic"]] = channel

    async def subscribe(self, *topics: str) -> None:
        subs = []
        for topic in topics:
            sub_id = len(self.subscriptions) + 1
            self.subscriptions[sub_id] = topic
            subs.append({"id": sub_id, "channelId": self.channels[topic]["id"]})
        await self.socket.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    async def next_message(self) -> Message:
        """The next `messageData` frame, decoded (text frames between are taken in)."""
        while True:
            raw = await self.socket.recv()
            if isinstance(raw, str):
                self._take(json.loads(raw))
                continue
            opcode, sub_id, log_time = HEADER.unpack_from(raw)
            if opcode != MESSAGE_DATA:
                continue
            payload = json.loads(raw[HEADER.size :])
            loop = asyncio.get_running_loop()
            return Message(self.subscriptions[sub_id], log_time, payload, loop.time())


@asynccontextmanager
async def foxglove_client(port: int) -> AsyncIterator[FoxgloveClient]:
    offered: Any = list(SUBPROTOCOLS)
    async with connect(f"ws://127.0.0.1:{port}", subprotocols=offered, max_size=None) as socket:
        assert socket.subprotocol in SUBPROTOCOLS
        info = json.loads(await socket.recv())
        assert info["op"] == "serverInfo", info
        yield FoxgloveClient(socket, info)
