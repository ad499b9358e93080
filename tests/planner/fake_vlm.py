"""A scripted model server on loopback: OpenAI Chat Completions and Anthropic Messages.

Real HTTP (FastAPI + uvicorn on a free 127.0.0.1 port, in a thread), so the official SDKs run
unchanged: their retries, timeouts and error mapping are exercised for real. Each request takes
the next scripted answer (a reply text, an HTTP error with headers, or a delay) and is recorded.

Fault modes for the fault-injection tests: `mode="garbage"` answers 200 with a body that is not
JSON, `mode="cut"` sends the headers and half the body, then drops the connection (a reply cut
mid-stream). `default` answers every request once the script is used up (unset: a 500).
"""

from __future__ import annotations

import asyncio
import base64
import socket
import threading
from collections import deque
from dataclasses import dataclass, field
from types import TracebackType
from typing import Any, Self

import uvicorn
from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse, Response

FAKE_IMAGE_TOKENS = 85  # what the fake reports per image in prompt_tokens_details


@dataclass(frozen=True)
class Scripted:
    """One scripted answer. `text=None` with status 200 answers with `content: null`."""

    text: str | None = "yes Walk Small"
    status: int = 200
    headers: dict[str, str] = field(default_factory=dict)
    error: str = "scripted error"
    delay_s: float = 0.0
    mode: str = "normal"


class CutResponse(Response):
    """Announces the whole body, sends half of it and aborts: the client sees a torn reply."""

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        await send(
            {
                "type": "http.response.start",
                "status": self.status_code,
                "headers": self.raw_headers,
            }
        )
        await send(
            {
                "type": "http.response.body",
                "body": self.body[: len(self.body) // 2],
                "more_body": True,
            }
        )
        raise ConnectionAbortedError("fake server: reply cut mid-stream")


def _faulty(answer: Scripted, response: JSONResponse) -> Response:
    if answer.mode == "garbage":
        return Response(
            b"\x00<html>upstream exploded</html", status_code=200, media_type="application/json"
        )
    if answer.mode == "cut":
        return CutResponse(response.body, status_code=200, media_type="application/json")
    return response


@dataclass
class Recorded:
    path: str
    headers: dict[str, str]
    body: dict[str, Any]

    @property
    def messages(self) -> list[dict[str, Any]]:
        messages: list[dict[str, Any]] = self.body["messages"]
        return messages

    def user_texts(self, index: int = -1) -> list[str]:
        """The text parts of one user message (default: the last)."""
        content = [m for m in self.messages if m["role"] == "user"][index]["content"]
        return [part["text"] for part in content if part["type"] == "text"]

    def images(self) -> list[bytes]:
        """Every image in the request, decoded from its data URL / base64 block."""
        found = []
        for message in self.messages:
            content = message["content"]
            if isinstance(content, str):
                continue
            for part in content:
                if part["type"] == "image_url":
                    url = part["image_url"]["url"]
                    assert url.startswith("data:image/jpeg;base64,"), url[:40]
                    found.append(base64.b64decode(url.split(",", 1)[1]))
                elif part["type"] == "image":
                    assert part["source"]["media_type"] == "image/jpeg"
                    found.append(base64.b64decode(part["source"]["data"]))
        return found


class FakeVlmServer:
    def __init__(self) -> None:
        self.script: deque[Scripted] = deque()
        self.default: Scripted | None = None
        self.requests: list[Recorded] = []
        self._lock = threading.Lock()
        self._server: uvicorn.Server | None = None
        self._thread: threading.Thread | None = None
        self.port = 0
        self.app = self._build_app()

    # -- script -------------------------------------------------------------------------------
    def push(self, *answers: Scripted | str) -> None:
        with self._lock:
            for answer in answers:
                self.script.append(Scripted(answer) if isinstance(answer, str) else answer)

    def reset(self) -> None:
        with self._lock:
            self.script.clear()
            self.requests.clear()

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.port}/v1"

    @property
    def anthropic_base_url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def spec(self, model: str = "scripted-vl", provider: str = "openai-compat") -> str:
        return f"{provider}:{model}@{self.base_url}"

    # -- app ----------------------------------------------------------------------------------
    def _next(self, path: str, request: Request, body: dict[str, Any]) -> Scripted:
        with self._lock:
            self.requests.append(Recorded(path, dict(request.headers), body))
            if not self.script:
                if self.default is not None:
                    return self.default
                return Scripted(None, status=500, error="fake server: script exhausted")
            return self.script.popleft()

    def _build_app(self) -> FastAPI:
        app = FastAPI()

        @app.post("/v1/chat/completions")
        async def chat(request: Request) -> Response:
            body = await request.json()
            answer = self._next("/v1/chat/completions", request, body)
            if answer.delay_s:
                await asyncio.sleep(answer.delay_s)
            if answer.status != 200:
                payload = {"error": {"message": answer.error, "type": "scripted", "code": None}}
                return JSONResponse(payload, status_code=answer.status, headers=answer.headers)
            images = len(Recorded("", {}, body).images())
            text_chars = sum(
                len(part.get("text", "")) if isinstance(part, dict) else 0
                for m in body["messages"]
                for part in (m["content"] if isinstance(m["content"], list) else [m["content"]])
            )
            prompt = text_chars // 4 + images * FAKE_IMAGE_TOKENS
            completion = len(answer.text or "") // 4
            reply = JSONResponse(
                {
                    "id": f"chatcmpl-{len(self.requests)}",
                    "object": "chat.completion",
                    "created": 0,
                    "model": body.get("model", "scripted-vl"),
                    "choices": [
                        {
                            "index": 0,
                            "message": {"role": "assistant", "content": answer.text},
                            "finish_reason": "stop",
                        }
                    ],
                    "usage": {
                        "prompt_tokens": prompt,
                        "completion_tokens": completion,
                        "total_tokens": prompt + completion,
                        "prompt_tokens_details": {
                            "cached_tokens": 0,
                            "image_tokens": images * FAKE_IMAGE_TOKENS,
                        },
                    },
                },
                headers=answer.headers,
            )
            return _faulty(answer, reply)

        @app.post("/v1/messages")
        async def messages(request: Request) -> JSONResponse:
            body = await request.json()
            answer = self._next("/v1/messages", request, body)
            if answer.delay_s:
                await asyncio.sleep(answer.delay_s)
            if answer.status != 200:
                payload = {"type": "error", "error": {"type": "scripted", "message": answer.error}}
                return JSONResponse(payload, status_code=answer.status, headers=answer.headers)
            content = [] if answer.text is None else [{"type": "text", "text": answer.text}]
            return JSONResponse(
                {
                    "id": f"msg_{len(self.requests)}",
                    "type": "message",
                    "role": "assistant",
                    "model": body.get("model", "scripted-claude"),
                    "content": content,
                    "stop_reason": "end_turn",
                    "stop_sequence": None,
                    "usage": {
                        "input_tokens": 100,
                        "output_tokens": 20,
                        "cache_creation_input_tokens": 30,
                        "cache_read_input_tokens": 400,
                    },
                },
                headers=answer.headers,
            )

        return app

    # -- lifecycle ----------------------------------------------------------------------------
    def start(self) -> None:
        # Bind and listen before the thread starts: clients that connect early wait in the
        # backlog, so nobody needs to poll for readiness.
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(("127.0.0.1", 0))
        sock.listen(64)
        self.port = sock.getsockname()[1]
        config = uvicorn.Config(
            self.app,
            log_level="warning",
            lifespan="off",
            ws="none",
            timeout_graceful_shutdown=1,
        )
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(
            target=self._server.run, kwargs={"sockets": [sock]}, name="fake-vlm", daemon=True
        )
        self._thread.start()
        self._socket = sock

    def stop(self) -> None:
        if self._server is not None:
            self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout=10)
        self._socket.close()

    def __enter__(self) -> Self:
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()
