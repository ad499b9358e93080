"""A minimal asyncio client of a Go2 DDS service for the emulator's own tests (the SDK's
`SportClient` is the peer in test_sdk_peer.py): requests with ids, replies matched by id."""

from __future__ import annotations

import asyncio
import itertools
from types import TracebackType

from robot_driver.go2.dds import DdsNode
from robot_driver.go2.idl import (
    API_ID_INTERNAL_API_VERSION,
    LOWSTATE_TOPIC,
    SPORTMODESTATE_TOPIC,
    LowState_,
    Request_,
    Response_,
    SportModeState_,
    request,
    request_topic,
    response_topic,
)


class ServiceClient:
    """Calls one service (`sport`, `videohub`) in `domain` on lo; also reads the state topics."""

    def __init__(self, domain: int, service: str) -> None:
        self.domain, self.service = domain, service
        self._ids = itertools.count(1)
        self._pending: dict[int, asyncio.Future[Response_]] = {}
        #: every reply received, in order
        self.replies: list[Response_] = []
        self.states: list[SportModeState_] = []
        self.lows: list[LowState_] = []
        self.state_seen = asyncio.Event()
        self._matched = asyncio.Event()
        self.node: DdsNode | None = None

    async def __aenter__(self) -> ServiceClient:
        loop = asyncio.get_running_loop()
        node = self.node = DdsNode(self.domain)

        def matched(count: int) -> None:
            if count > 0:
                loop.call_soon_threadsafe(self._matched.set)

        self._writer = node.writer(request_topic(self.service), Request_, on_matched=matched)
        node.reader(response_topic(self.service), Response_, self._on_reply, loop)
        node.reader(SPORTMODESTATE_TOPIC, SportModeState_, self._on_state, loop)
        node.reader(LOWSTATE_TOPIC, LowState_, self.lows.append, loop)
        await asyncio.wait_for(self._matched.wait(), 10.0)
        # Our request writer sees the service; the service's reply writer may not see our
        # reader yet (a reply written before that is lost): ask for the version until it comes.
        for _ in range(40):
            try:
                await self.call(API_ID_INTERNAL_API_VERSION, within=0.25)
            except TimeoutError:
                continue
            return self
        raise TimeoutError(f"{self.service} service in domain {self.domain} never answered")

    async def __aexit__(
        self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self.node is not None:
            self.node.close()

    def _on_reply(self, reply: Response_) -> None:
        self.replies.append(reply)
        future = self._pending.pop(int(reply.header.identity.id), None)
        if future is not None and not future.done():
            future.set_result(reply)

    def _on_state(self, state: SportModeState_) -> None:
        self.states.append(state)
        self.state_seen.set()

    def send(self, api_id: int, parameter: str = "{}", noreply: bool = False) -> int:
        request_id = next(self._ids)
        self._writer.write(request(api_id, parameter, request_id=request_id, noreply=noreply))
        return request_id

    async def call(self, api_id: int, parameter: str = "{}", within: float = 2.0) -> Response_:
        future: asyncio.Future[Response_] = asyncio.get_running_loop().create_future()
        request_id = next(self._ids)
        self._pending[request_id] = future
        self._writer.write(request(api_id, parameter, request_id=request_id))
        return await asyncio.wait_for(future, within)

    async def next_state(self, within: float = 2.0) -> SportModeState_:
        self.state_seen.clear()
        await asyncio.wait_for(self.state_seen.wait(), within)
        return self.states[-1]
