"""The vlmpc REST API as the MCP tools see it: one httpx client, errors turned into refusals.

Both transports call the service through this class, so a tool behaves the same over stdio
(`vlmpc mcp`, an httpx client to the running service's URL) and at `/mcp` inside the service
(an httpx client on an in-process ASGI transport to the same app: no socket, no port to know,
and every call passes the same validation, token check, limits and error mapping as a REST
client's). A refusal is a `ToolError` whose text says what was refused and why, in the words
of the service's own error body; the token is sent as a header and never appears in a message.
"""

from __future__ import annotations

import time
from datetime import UTC, datetime, timedelta
from email.utils import parsedate_to_datetime
from typing import Any

import httpx
from mcp.server.mcpserver.exceptions import ToolError

#: What each status means to an agent, before the service's own reason.
STATUS_WORDS = {
    400: "bad request",
    401: "not authorised",
    404: "not found",
    409: "refused",
    413: "too large",
    422: "invalid argument",
    503: "unavailable",
}


class ServiceClient:
    """REST calls to one vlmpc service; `open()` hands it the httpx client to use."""

    def __init__(self, label: str, *, same_clock: bool = False) -> None:
        self.label = label
        #: In-process: the service's clock is this process's (no `Date` header needed).
        self.same_clock = same_clock
        self._http: httpx.AsyncClient | None = None

    def open(self, http: httpx.AsyncClient) -> None:
        self._http = http

    async def aclose(self) -> None:
        if self._http is not None:
            await self._http.aclose()
            self._http = None

    @property
    def http(self) -> httpx.AsyncClient:
        if self._http is None:
            raise ToolError(f"the vlmpc service ({self.label}) is not open yet; try again")
        return self._http

    async def get_json(self, path: str, **params: Any) -> Any:
        response = await self._send("GET", path, params=_without_none(params))
        return response.json()

    async def post_json(self, path: str, body: dict[str, Any] | None = None) -> Any:
        response = await self._send("POST", path, json=body)
        return response.json()

    async def post_timed(self, path: str) -> tuple[Any, tuple[datetime, datetime] | None]:
        """The answer, and when the request reached the service by the service's clock, as
        (earliest, latest): exact in-process (one clock), else from its `Date` header (whole
        seconds) less the round trip; None when the service sent no date."""
        sent = datetime.now(UTC)
        t0 = time.monotonic()
        response = await self._send("POST", path)
        if self.same_clock:
            return response.json(), (sent, sent)
        header = response.headers.get("date")
        if not header:
            return response.json(), None
        answered = parsedate_to_datetime(header)
        round_trip = timedelta(seconds=time.monotonic() - t0)
        return response.json(), (answered - round_trip, answered + timedelta(seconds=1))

    async def get_bytes(self, path: str) -> bytes:
        return (await self._send("GET", path)).content

    async def _send(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        try:
            response = await self.http.request(method, path, **kwargs)
        except httpx.TimeoutException as exc:
            raise ToolError(f"the vlmpc service ({self.label}) did not answer in time") from exc
        except httpx.TransportError as exc:
            raise ToolError(
                f"the vlmpc service ({self.label}) does not answer: {type(exc).__name__}"
            ) from exc
        if response.status_code >= 400:
            raise ToolError(refusal(response))
        return response


def refusal(response: httpx.Response) -> str:
    """`refused (409): <the service's reason>` plus each failed check or invalid field."""
    status = response.status_code
    words = STATUS_WORDS.get(status, "error" if status < 500 else "service error")
    try:
        body = response.json()
    except ValueError:
        body = {"detail": response.text[:300]}
    lines = [
        f"{words} ({status}): {_detail(body.get('detail') if isinstance(body, dict) else body)}"
    ]
    for check in body.get("failed_checks", []) if isinstance(body, dict) else []:
        lines.append(f"- failed check {check.get('name')}: {check.get('message')}")
    if status == 401:
        lines.append("this MCP server's token for the service is missing or wrong")
        lines.append("nothing was done to the robot")
    return "\n".join(lines)


def _detail(detail: Any) -> str:
    """FastAPI's 422 list (`loc`, `msg`) as `course: unknown course …`; a string as it is."""
    if isinstance(detail, list):
        parts = []
        for item in detail:
            if isinstance(item, dict):
                loc = [str(p) for p in item.get("loc", []) if p not in ("body", "query", "path")]
                parts.append(f"{'.'.join(loc) or 'request'}: {item.get('msg')}")
        return "; ".join(parts) or "invalid request"
    return str(detail)


def _without_none(params: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in params.items() if v is not None}
