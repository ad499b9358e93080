"""History policies: which of the conversation's images a request carries.

The paper sends the full history: query k carries all k camera images, so an episode of N
queries costs about t·N(N+1)/2 image tokens. Beyond the paper, selectable per episode:

- `full`      every image (the paper).
- `last-k`    only the newest k camera images; older turns keep their text, and a short note
              stands where their image was.
- `budget`    the newest images that keep the request's estimated tokens (text + images) within
              a budget; the current image is always sent.

In-context example images are instructions, not history: every policy keeps them. Each request
records how many images it carries and their estimated tokens.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from planner.images import estimate_text_tokens
from planner.messages import Detail, ImagePart, Message, Part, TextPart

ImageTokenEstimate = Callable[[int, int, Detail], int]
DEFAULT_LAST_K = 5
DEFAULT_BUDGET = 20_000


@dataclass(frozen=True, slots=True)
class HistoryPolicy:
    kind: Literal["full", "last-k", "budget"] = "full"
    k: int = DEFAULT_LAST_K
    budget_tokens: int = DEFAULT_BUDGET

    def __post_init__(self) -> None:
        if self.kind not in ("full", "last-k", "budget"):
            raise ValueError(f"history policy {self.kind!r}: expected full, last-k or budget")
        if self.k < 1:
            raise ValueError("history policy last-k needs k >= 1")
        if self.budget_tokens < 1:
            raise ValueError("history policy budget needs a positive token budget")

    @classmethod
    def parse(cls, text: str) -> HistoryPolicy:
        """`full`, `last-k` (k=5), `last-3` / `last-k:3`, `budget` / `budget:20000`."""
        value = text.strip().lower()
        if value == "full":
            return cls()
        match = re.fullmatch(r"last-(?:k:?)?(\d*)", value)
        if match:
            return cls("last-k", k=int(match.group(1) or DEFAULT_LAST_K))
        match = re.fullmatch(r"budget(?::(\d+))?", value)
        if match:
            return cls("budget", budget_tokens=int(match.group(1) or DEFAULT_BUDGET))
        raise ValueError(
            f"history policy {text!r}: expected full, last-K (e.g. last-5) or budget:TOKENS"
        )

    def __str__(self) -> str:
        if self.kind == "last-k":
            return f"last-{self.k}"
        if self.kind == "budget":
            return f"budget:{self.budget_tokens}"
        return "full"


@dataclass(frozen=True, slots=True)
class RequestStats:
    images: int
    estimated_image_tokens: int
    estimated_text_tokens: int
    dropped_images: int

    @property
    def estimated_tokens(self) -> int:
        return self.estimated_image_tokens + self.estimated_text_tokens


def apply_policy(
    messages: list[Message],
    policy: HistoryPolicy,
    estimate: ImageTokenEstimate,
    omitted_note: str,
) -> tuple[list[Message], RequestStats]:
    """The messages to send under `policy`, and what they carry."""
    history_images = [
        (i, j)
        for i, message in enumerate(messages)
        for j, part in enumerate(message.parts)
        if isinstance(part, ImagePart) and not part.pinned
    ]

    def cost(index: tuple[int, int]) -> int:
        part = messages[index[0]].parts[index[1]]
        assert isinstance(part, ImagePart)
        return estimate(part.width, part.height, part.detail)

    drop: set[tuple[int, int]] = set()
    if policy.kind == "last-k":
        drop = set(history_images[: -policy.k])
    elif policy.kind == "budget":
        text_tokens = sum(estimate_text_tokens(m.text) for m in messages)
        pinned_tokens = sum(
            estimate(p.width, p.height, p.detail) for m in messages for p in m.images if p.pinned
        )
        total = text_tokens + pinned_tokens + sum(cost(i) for i in history_images)
        for index in history_images[:-1]:  # oldest first; the current image always goes
            if total <= policy.budget_tokens:
                break
            drop.add(index)
            total -= cost(index) - estimate_text_tokens(omitted_note)

    sent: list[Message] = []
    for i, message in enumerate(messages):
        if not any((i, j) in drop for j in range(len(message.parts))):
            sent.append(message)
            continue
        parts: list[Part] = [
            TextPart(omitted_note) if (i, j) in drop else part
            for j, part in enumerate(message.parts)
        ]
        sent.append(message.with_parts(tuple(parts)))
    images = [p for m in sent for p in m.images]
    stats = RequestStats(
        images=len(images),
        estimated_image_tokens=sum(estimate(p.width, p.height, p.detail) for p in images),
        estimated_text_tokens=sum(estimate_text_tokens(m.text) for m in sent),
        dropped_images=len(drop),
    )
    return sent, stats
