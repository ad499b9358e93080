"""OpenAI Chat Completions through the official `openai` SDK.

The same wire format is served by vLLM, Ollama, llama.cpp server, LM Studio, OpenRouter and
Gemini's OpenAI-compatible endpoint, so one client covers them all with a different base URL.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import openai

from planner.base import Usage
from planner.clients.base import (
    Completion,
    MaxTokensField,
    SamplingParams,
    VlmClient,
    convert_sdk_error,
)
from planner.errors import VlmServerError
from planner.images import openai_image_tokens
from planner.messages import Detail, ImagePart, Message, TextPart

log = logging.getLogger(__name__)


def to_openai_messages(messages: list[Message]) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    for message in messages:
        if message.role == "assistant":
            out.append({"role": "assistant", "content": message.text})
            continue
        content: list[dict[str, Any]] = []
        for part in message.parts:
            if isinstance(part, TextPart):
                content.append({"type": "text", "text": part.text})
            elif isinstance(part, ImagePart):
                content.append(
                    {
                        "type": "image_url",
                        "image_url": {"url": part.data_url(), "detail": part.detail},
                    }
                )
        out.append({"role": "user", "content": content})
    return out


class OpenAIChatClient(VlmClient):
    """`provider` is `openai` (api.openai.com or any base URL) or `openai-compat`.

    OpenAI itself takes `max_completion_tokens` (reasoning models reject `max_tokens`); most
    compatible servers only know `max_tokens`, so that is the default for `openai-compat`.
    """

    def __init__(
        self,
        model: str,
        *,
        api_key: str,
        base_url: str | None = None,
        provider: str = "openai",
        timeout_s: float = 60.0,
        max_retries: int = 2,
        max_tokens_field: MaxTokensField | None = None,
    ) -> None:
        self.provider = provider
        self.model = model
        self.base_url = base_url
        self._secret = api_key
        self._max_tokens_field: MaxTokensField = max_tokens_field or (
            "max_completion_tokens" if provider == "openai" else "max_tokens"
        )
        self._sdk = openai.AsyncOpenAI(
            api_key=api_key,
            base_url=base_url,
            timeout=timeout_s,
            max_retries=max_retries,
        )

    def estimate_image_tokens(self, width: int, height: int, detail: Detail) -> int:
        return openai_image_tokens(width, height, detail)

    async def complete(
        self, messages: list[Message], params: SamplingParams = SamplingParams()
    ) -> Completion:
        request: dict[str, Any] = {"model": self.model, "messages": to_openai_messages(messages)}
        if params.temperature is not None:
            request["temperature"] = params.temperature
        if params.top_p is not None:
            request["top_p"] = params.top_p
        if params.max_tokens is not None:
            request[self._max_tokens_field] = params.max_tokens
        started = time.perf_counter()
        try:
            response = await self._sdk.chat.completions.create(**request)
        # ValueError: a 200 whose body is not JSON (a proxy's error page), which the SDK
        # lets through undecorated; it is a server fault like any other.
        except (openai.OpenAIError, ValueError) as exc:
            raise convert_sdk_error(
                exc,
                self,
                self._secret,
                timeout_type=openai.APITimeoutError,
                connection_type=openai.APIConnectionError,
                status_type=openai.APIStatusError,
            ) from exc
        latency = time.perf_counter() - started
        if not response.choices:
            raise VlmServerError(f"{self.spec}: the reply holds no choices")
        choice = response.choices[0]
        usage = Usage(calls=1)
        if response.usage is not None:
            usage.prompt_tokens = response.usage.prompt_tokens or 0
            usage.completion_tokens = response.usage.completion_tokens or 0
            details = response.usage.prompt_tokens_details
            if details is not None:
                usage.cached_tokens = details.cached_tokens or 0
                usage.image_tokens = details.image_tokens
        log.info(
            "vlm call %s: %.2f s, %d prompt + %d completion tokens",
            self.spec,
            latency,
            usage.prompt_tokens,
            usage.completion_tokens,
        )
        return Completion(
            text=choice.message.content or "",
            usage=usage,
            latency_s=latency,
            model=response.model or self.model,
            finish_reason=choice.finish_reason,
        )

    async def aclose(self) -> None:
        await self._sdk.close()
