"""The VLM clients over real HTTP against the scripted loopback server."""

from __future__ import annotations

import logging
import socket
import time

import pytest
from pydantic import SecretStr

from planner.clients import ClientSettings, ModelSpec, SamplingParams, create_client
from planner.errors import (
    ModelSpecError,
    VlmAuthError,
    VlmBadRequestError,
    VlmConnectionError,
    VlmModelNotFoundError,
    VlmRateLimitError,
    VlmServerError,
    VlmTimeoutError,
)
from planner.images import encode_rgb
from planner.messages import Message
from tests.planner.fake_vlm import FAKE_IMAGE_TOKENS, FakeVlmServer, Scripted
from tests.planner.frames import frame

SECRET = "sk-test-DO-NOT-LOG-0123456789abcdef"


def conversation() -> list[Message]:
    return [
        Message.user("first prompt", encode_rgb(frame(0), step=0)),
        Message.assistant("yes Crawl Small"),
        Message.user("successive prompt", encode_rgb(frame(1), step=1)),
    ]


async def test_openai_compat_request_and_usage(fake_vlm: FakeVlmServer) -> None:
    fake_vlm.push("Looks clear.\nyes Walk Medium")
    async with create_client(fake_vlm.spec("qwen2.5-vl")) as client:
        completion = await client.complete(conversation())
    assert completion.text == "Looks clear.\nyes Walk Medium"
    assert completion.usage.image_tokens == 2 * FAKE_IMAGE_TOKENS
    assert completion.usage.prompt_tokens > 0 and completion.usage.calls == 1
    assert completion.latency_s > 0 and completion.model == "qwen2.5-vl"
    (request,) = fake_vlm.requests
    body = request.body
    assert body["model"] == "qwen2.5-vl"
    assert (body["temperature"], body["top_p"], body["max_tokens"]) == (0.7, 0.95, 800)
    assert "max_completion_tokens" not in body
    assert [m["role"] for m in body["messages"]] == ["user", "assistant", "user"]
    assert body["messages"][1]["content"] == "yes Crawl Small"
    image_part = body["messages"][2]["content"][1]
    assert image_part["type"] == "image_url" and image_part["image_url"]["detail"] == "auto"
    assert len(request.images()) == 2 and request.images()[0][:2] == b"\xff\xd8"
    assert request.headers["authorization"] == "Bearer no-key"


async def test_sampling_parameters_are_sent_only_when_set(fake_vlm: FakeVlmServer) -> None:
    fake_vlm.push("yes Walk Small", "yes Walk Small")
    settings = ClientSettings(model=fake_vlm.spec("gpt-4o", provider="openai"), api_key=SECRET)
    async with create_client(settings) as client:
        await client.complete(conversation(), SamplingParams(None, None, None))
        await client.complete(conversation(), SamplingParams(temperature=0.2, top_p=None))
    bare, some = (r.body for r in fake_vlm.requests)
    assert set(bare) == {"model", "messages"}
    assert some["temperature"] == 0.2 and "top_p" not in some
    assert some["max_completion_tokens"] == 800 and "max_tokens" not in some  # OpenAI itself


async def test_429_with_retry_after_is_retried_then_succeeds(fake_vlm: FakeVlmServer) -> None:
    fake_vlm.push(Scripted(None, status=429, headers={"Retry-After": "1"}), "yes Crawl Small")
    async with create_client(ClientSettings(model=fake_vlm.spec(), max_retries=2)) as client:
        started = time.perf_counter()
        completion = await client.complete(conversation())
        waited = time.perf_counter() - started
    assert completion.text == "yes Crawl Small"
    assert len(fake_vlm.requests) == 2
    # the SDK's own backoff would be ≤ 0.5 s here: waiting a full second means Retry-After won
    assert waited >= 0.95


async def test_persistent_500_ends_in_a_server_error(fake_vlm: FakeVlmServer) -> None:
    fake_vlm.push(*[Scripted(None, status=500, error="backend exploded")] * 3)
    async with create_client(ClientSettings(model=fake_vlm.spec(), max_retries=2)) as client:
        with pytest.raises(VlmServerError, match="server error 500 after retries") as info:
            await client.complete(conversation())
    assert info.value.status == 500 and "backend exploded" in str(info.value)
    assert len(fake_vlm.requests) == 3  # first try + the SDK's two retries


@pytest.mark.parametrize(
    ("status", "error_type", "match"),
    [
        (401, VlmAuthError, "API key missing or rejected"),
        (403, VlmAuthError, "API key missing or rejected"),
        (404, VlmModelNotFoundError, "model 'scripted-vl' not found"),
        (400, VlmBadRequestError, r"request rejected \(400\)"),
        (422, VlmBadRequestError, r"request rejected \(422\)"),
        (429, VlmRateLimitError, "rate limited"),
    ],
)
async def test_error_tree(
    fake_vlm: FakeVlmServer, status: int, error_type: type[Exception], match: str
) -> None:
    fake_vlm.push(*[Scripted(None, status=status, error=f"key {SECRET} refused")] * 3)
    settings = ClientSettings(model=fake_vlm.spec(), api_key=SECRET, max_retries=0)
    async with create_client(settings) as client:
        with pytest.raises(error_type, match=match) as info:
            await client.complete(conversation())
    assert SECRET not in str(info.value) and "[redacted]" in str(info.value)


async def test_a_slow_server_hits_the_timeout(fake_vlm: FakeVlmServer) -> None:
    fake_vlm.push(Scripted("yes Walk Small", delay_s=3.0))
    settings = ClientSettings(model=fake_vlm.spec(), timeout_s=0.3, max_retries=0)
    async with create_client(settings) as client:
        started = time.perf_counter()
        with pytest.raises(VlmTimeoutError, match="no reply within the timeout"):
            await client.complete(conversation())
    assert time.perf_counter() - started < 2.5


async def test_an_unreachable_endpoint_is_a_connection_error() -> None:
    with socket.socket() as sock:  # a port that was free a moment ago and nobody listens on
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    spec = f"openai-compat:m@http://127.0.0.1:{port}/v1"
    async with create_client(ClientSettings(model=spec, max_retries=0)) as client:
        with pytest.raises(VlmConnectionError, match="cannot reach the endpoint"):
            await client.complete(conversation())


async def test_anthropic_messages_with_a_cache_breakpoint(fake_vlm: FakeVlmServer) -> None:
    fake_vlm.push("yes Climb Medium", "yes Climb Medium")
    spec = f"anthropic:claude-test@{fake_vlm.anthropic_base_url}"
    async with create_client(ClientSettings(model=spec, api_key=SECRET)) as client:
        assert client.default_sampling == SamplingParams.none()
        completion = await client.complete(conversation(), SamplingParams(top_p=None))
        await client.complete(conversation(), client.default_sampling)
    assert completion.text == "yes Climb Medium"
    assert (completion.usage.prompt_tokens, completion.usage.cached_tokens) == (530, 400)
    assert completion.usage.completion_tokens == 20 and completion.usage.image_tokens is None
    request, bare = fake_vlm.requests
    assert request.path == "/v1/messages"
    sent_key = request.headers.get("x-api-key") or request.headers["authorization"][7:]
    assert sent_key == SECRET  # the SDK's header (x-api-key, or Bearer in newer SDKs)
    assert set(bare.body) == {"model", "messages", "max_tokens"}
    body = request.body
    assert body["max_tokens"] == 800 and body["temperature"] == 0.7 and "top_p" not in body
    assert "system" not in body
    user, assistant, current = body["messages"]
    assert user["content"][1]["type"] == "image" and len(request.images()) == 2
    assert assistant["content"][-1]["cache_control"] == {"type": "ephemeral"}
    assert all("cache_control" not in block for block in user["content"] + current["content"])


async def test_keys_stay_out_of_reprs_and_logs(
    fake_vlm: FakeVlmServer, caplog: pytest.LogCaptureFixture
) -> None:
    settings = ClientSettings(model=fake_vlm.spec(), api_key=SecretStr(SECRET))
    assert SECRET not in repr(settings) and SECRET not in str(settings.model_dump())
    fake_vlm.push("yes Walk Small", Scripted(None, status=401, error=f"bad key {SECRET}"))
    caplog.set_level(logging.DEBUG)
    async with create_client(settings) as client:
        assert SECRET not in repr(client)
        await client.complete(conversation())
        with pytest.raises(VlmAuthError):
            await client.complete(conversation())
    assert fake_vlm.requests[0].headers["authorization"] == f"Bearer {SECRET}"
    assert caplog.records and SECRET not in caplog.text


def test_missing_keys_are_named(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.delenv("ANTHROPIC_API_KEY", raising=False)
    with pytest.raises(VlmAuthError, match="set OPENAI_API_KEY"):
        create_client("openai:gpt-4o")
    with pytest.raises(VlmAuthError, match="set ANTHROPIC_API_KEY"):
        create_client("anthropic:claude-sonnet-4-5")
    monkeypatch.setenv("OPENAI_API_KEY", SECRET)
    assert create_client("openai:gpt-4o").spec == "openai:gpt-4o"


@pytest.mark.parametrize(
    ("text", "spec"),
    [
        ("openai:gpt-4o", ModelSpec("openai", "gpt-4o")),
        ("anthropic:claude-sonnet-4-5", ModelSpec("anthropic", "claude-sonnet-4-5")),
        (
            "openai-compat:qwen2.5-vl@http://127.0.0.1:8001/v1",
            ModelSpec("openai-compat", "qwen2.5-vl", "http://127.0.0.1:8001/v1"),
        ),
        (
            "openai-compat:llava:13b@http://localhost:11434/v1",
            ModelSpec("openai-compat", "llava:13b", "http://localhost:11434/v1"),
        ),
        (
            "openai:google/gemini-2.5-flash@https://openrouter.ai/api/v1",
            ModelSpec("openai", "google/gemini-2.5-flash", "https://openrouter.ai/api/v1"),
        ),
    ],
)
def test_model_specs(text: str, spec: ModelSpec) -> None:
    assert ModelSpec.parse(text) == spec
    assert str(spec) == text


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("gpt-4o", "PROVIDER:MODEL"),
        ("azure:gpt-4o", "unknown provider 'azure'"),
        ("openai-compat:qwen", "needs a base URL"),
        ("openai:@http://x/v1", "names no model"),
        ("openai:m@http://has space/v1", "not an http"),
    ],
)
def test_bad_model_specs(text: str, match: str) -> None:
    with pytest.raises(ModelSpecError, match=match):
        ModelSpec.parse(text)
