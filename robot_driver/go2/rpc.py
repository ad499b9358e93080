"""Unitree's request/response over DDS, as the SDK's client does it: one writer on
`rt/api/<service>/request`, one reader on `.../response`, a reply matched to its request by
`header.identity.id`.

Request ids are `time.monotonic_ns()` as the SDK's (kept strictly increasing, so two requests
in one nanosecond still differ). `send()` may be called from any thread (the link's stream
thread sends Move and StopMove); `call()` runs on the event loop and gives the reply's status
code, or the SDK client's own codes: 3102 when no reader is matched (the robot is not there),
3104 when no reply comes within the timeout. A non-zero code is the caller's to raise.
"""

from __future__ import annotations

import asyncio
import logging
import threading
import time

from robot_driver.go2.dds import DdsNode
from robot_driver.go2.idl import (
    Request_,
    RequestIdentity_,
    Response_,
    RpcCode,
    request,
    request_topic,
    response_topic,
)

log = logging.getLogger(__name__)

#: What a non-zero code means, for errors a user reads.
CODE_MEANINGS = {
    RpcCode.CLIENT_SEND: "no reader on the request topic (robot or emulator not found)",
    RpcCode.CLIENT_API_NOT_REG: "api not registered",
    RpcCode.CLIENT_API_TIMEOUT: "no reply in time",
    RpcCode.SERVER_API_NOT_IMPL: "the service does not implement this api",
    RpcCode.SERVER_API_PARAMETER: "bad parameter",
    RpcCode.SPORT_SERVER_OVERTIME: "the sport controller did not finish in time",
    RpcCode.SPORT_SERVER_NOT_INIT: "the sport controller is not ready",
}


def describe_code(code: int) -> str:
    try:
        meaning = CODE_MEANINGS.get(RpcCode(code))
    except ValueError:
        meaning = None
    return f"code {code}" + (f" ({meaning})" if meaning else "")


class RpcClient:
    """Requests to one service and the matching of its replies."""

    def __init__(self, node: DdsNode, service: str, loop: asyncio.AbstractEventLoop) -> None:
        self.service = service
        self._loop = loop
        self._lock = threading.Lock()
        self._last_id = 0
        self._matched = 0
        self._matched_event = asyncio.Event()
        self._pending: dict[int, asyncio.Future[Response_]] = {}
        #: replies with a non-zero code to requests nobody waited for (StopMove from the thread)
        self.unanswered_errors = 0
        self.send_errors = 0
        self._writer = node.writer(request_topic(service), Request_, self._on_matched)
        node.reader(response_topic(service), Response_, self._on_response, loop)

    @property
    def matched(self) -> int:
        """Readers matched on the request topic (0: the robot's service is not there)."""
        return self._matched

    def _on_matched(self, count: int) -> None:  # Cyclone's listener thread
        self._matched = count
        self._loop.call_soon_threadsafe(self._set_matched, count)

    def _set_matched(self, count: int) -> None:
        if count > 0:
            self._matched_event.set()
        else:
            self._matched_event.clear()

    async def wait_matched(self, within: float) -> bool:
        """Whether the service's reader is (or becomes, within `within` s) matched."""
        if self._matched > 0:
            return True
        try:
            await asyncio.wait_for(self._matched_event.wait(), within)
        except TimeoutError:
            return False
        return True

    def _next_id(self) -> int:
        self._last_id = max(time.monotonic_ns(), self._last_id + 1)
        return self._last_id

    def send(self, api_id: int, parameter: str = "{}", *, noreply: bool = False) -> int:
        """Write one request now (any thread); its id, or 0 when it could not be written."""
        with self._lock:
            request_id = self._next_id()
            sample = request(api_id, parameter, request_id=request_id, noreply=noreply)
            try:
                self._writer.write(sample)
            except Exception as exc:  # cyclonedds raises DDSException; count it, keep streaming
                self.send_errors += 1
                if self.send_errors % 100 == 1:
                    log.warning("go2: %s request %d failed: %s", self.service, api_id, exc)
                return 0
        return request_id

    async def call(self, api_id: int, parameter: str = "{}", within: float = 1.0) -> Response_:
        """Send a request and wait for its reply; a reply with the client's code when none
        can be had (3102 no reader, 3104 timeout)."""
        if self._matched == 0:
            return _client_reply(api_id, RpcCode.CLIENT_SEND)
        future: asyncio.Future[Response_] = self._loop.create_future()
        request_id = self._next_id_locked()
        self._pending[request_id] = future
        try:
            with self._lock:
                sample = request(api_id, parameter, request_id=request_id)
                self._writer.write(sample)
            return await asyncio.wait_for(asyncio.shield(future), within)
        except TimeoutError:
            return _client_reply(api_id, RpcCode.CLIENT_API_TIMEOUT)
        finally:
            self._pending.pop(request_id, None)

    def _next_id_locked(self) -> int:
        with self._lock:
            return self._next_id()

    def _on_response(self, response: Response_) -> None:  # on the loop
        future = self._pending.get(response.header.identity.id)
        if future is not None:
            if not future.done():
                future.set_result(response)
            return
        code = response.header.status.code
        if code != RpcCode.OK:
            self.unanswered_errors += 1
            log.warning(
                "go2: %s api %d answered %s",
                self.service,
                response.header.identity.api_id,
                describe_code(code),
            )


def _client_reply(api_id: int, code: int) -> Response_:
    reply = Response_()
    reply.header.identity = RequestIdentity_(id=0, api_id=api_id)
    reply.header.status.code = int(code)
    return reply
