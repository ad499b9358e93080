from __future__ import annotations

import cv2
import numpy as np
import pytest

from planner.history import HistoryPolicy, apply_policy
from planner.images import (
    ImageSettings,
    anthropic_image_tokens,
    encode_rgb,
    openai_image_tokens,
)
from planner.messages import ImagePart, Message, TextPart
from tests.planner.frames import frame

NOTE = "[image omitted]"


def image(step: int | None, pinned: bool = False) -> ImagePart:
    return ImagePart(jpeg=b"x", width=400, height=300, detail="auto", pinned=pinned, step=step)


def conversation(steps: int, examples: int = 0) -> list[Message]:
    first = [TextPart("instructions")]
    first += [image(None, pinned=True) for _ in range(examples)]
    messages = [Message("user", (*first, image(0))), Message.assistant("yes Walk Small")]
    for step in range(1, steps):
        messages += [Message.user("successive", image(step)), Message.assistant("yes Walk Small")]
    return messages[:-1]


def steps_sent(messages: list[Message]) -> list[int | None]:
    return [p.step for m in messages for p in m.images]


def test_jpeg_at_the_papers_size() -> None:
    part = encode_rgb(frame(1), ImageSettings(), step=3)
    assert (part.width, part.height, part.step, part.detail) == (400, 300, 3, "auto")
    decoded = cv2.imdecode(np.frombuffer(part.jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert decoded.shape == (300, 400, 3)
    assert part.data_url().startswith("data:image/jpeg;base64,/9j/")
    small = encode_rgb(frame(1), ImageSettings(size=(160, 120), quality=50, detail="low"))
    assert len(small.jpeg) < len(part.jpeg) and small.detail == "low"
    assert "jpeg" not in repr(part)  # bytes stay out of logs
    with pytest.raises(ValueError, match="detail"):
        ImageSettings(detail="ultra")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="HxWx3"):
        encode_rgb(np.zeros((10, 10), np.uint8))


def test_image_token_estimates() -> None:
    assert openai_image_tokens(400, 300, "low") == 85
    assert openai_image_tokens(400, 300, "auto") == 255  # one 512-px tile
    assert openai_image_tokens(640, 480, "high") == 425  # two tiles
    assert openai_image_tokens(2048, 4096, "high") == 85 + 170 * 6  # 768×1536 after scaling
    assert anthropic_image_tokens(400, 300) == 160


def test_full_history_sends_every_image() -> None:
    sent, stats = apply_policy(conversation(6), HistoryPolicy(), lambda w, h, d: 100, NOTE)
    assert steps_sent(sent) == [0, 1, 2, 3, 4, 5]
    assert (stats.images, stats.estimated_image_tokens, stats.dropped_images) == (6, 600, 0)


def test_last_k_keeps_the_newest_images_and_all_text() -> None:
    messages = conversation(8, examples=2)
    sent, stats = apply_policy(messages, HistoryPolicy("last-k", k=3), lambda w, h, d: 100, NOTE)
    assert steps_sent(sent) == [None, None, 5, 6, 7]  # examples are instructions: kept
    assert (stats.images, stats.dropped_images, stats.estimated_image_tokens) == (5, 5, 500)
    assert len(sent) == len(messages)
    for before, after in zip(messages, sent, strict=True):
        dropped = [p.step for p in before.images if p.step is not None and p.step < 5]
        assert after.text == before.text + (f"\n\n{NOTE}" if dropped else "")
    assert sent[0].parts[-1] == TextPart(NOTE)


def test_budget_drops_oldest_images_but_never_the_current_one() -> None:
    messages = conversation(10)
    estimate = lambda w, h, d: 1000  # noqa: E731
    sent, stats = apply_policy(
        messages, HistoryPolicy("budget", budget_tokens=4000), estimate, NOTE
    )
    assert stats.estimated_tokens <= 4000
    assert steps_sent(sent) == [7, 8, 9]
    _, tiny = apply_policy(messages, HistoryPolicy("budget", budget_tokens=1), estimate, NOTE)
    assert tiny.images == 1 and tiny.dropped_images == 9


@pytest.mark.parametrize(
    ("text", "policy"),
    [
        ("full", HistoryPolicy()),
        ("last-k", HistoryPolicy("last-k", k=5)),
        ("last-3", HistoryPolicy("last-k", k=3)),
        ("last-k:7", HistoryPolicy("last-k", k=7)),
        ("budget", HistoryPolicy("budget", budget_tokens=20_000)),
        ("budget:5000", HistoryPolicy("budget", budget_tokens=5000)),
    ],
)
def test_policy_names(text: str, policy: HistoryPolicy) -> None:
    assert HistoryPolicy.parse(text) == policy
    assert HistoryPolicy.parse(str(policy)) == policy


@pytest.mark.parametrize("text", ["all", "last-0", "budget:-1", "last-x"])
def test_bad_policy_names(text: str) -> None:
    with pytest.raises(ValueError, match="history policy"):
        HistoryPolicy.parse(text)
