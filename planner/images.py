"""Camera frames to the JPEG images a model sees, and what they cost in tokens.

The paper's code keeps 320×240 of the head camera's 640×480 stream and sends it at 400×300; that
is the default size here. Encoding is CPU work: planners call `encode_rgb` through
`asyncio.to_thread` so the control loop never waits on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from planner.errors import PromptError
from planner.messages import Detail, ImagePart

DEFAULT_SIZE = (400, 300)
DEFAULT_QUALITY = 90


@dataclass(frozen=True, slots=True)
class ImageSettings:
    """How frames are sent: size in pixels (width, height), JPEG quality and OpenAI `detail`."""

    size: tuple[int, int] = DEFAULT_SIZE
    quality: int = DEFAULT_QUALITY
    detail: Detail = "auto"

    def __post_init__(self) -> None:
        width, height = self.size
        if not (16 <= width <= 4096 and 16 <= height <= 4096):
            raise ValueError(f"image size {self.size} must be between 16 and 4096 pixels a side")
        if not 1 <= self.quality <= 100:
            raise ValueError(f"JPEG quality {self.quality} must be within 1..100")
        if self.detail not in ("auto", "low", "high"):
            raise ValueError(f"detail {self.detail!r} must be one of auto, low, high")


def encode_rgb(
    rgb: npt.NDArray[np.uint8],
    settings: ImageSettings = ImageSettings(),
    *,
    step: int | None = None,
    pinned: bool = False,
) -> ImagePart:
    """Resize an HxWx3 uint8 RGB frame to `settings.size` and encode it as JPEG."""
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"expected an HxWx3 RGB image, got shape {rgb.shape}")
    width, height = settings.size
    frame = np.ascontiguousarray(rgb, dtype=np.uint8)
    if (frame.shape[1], frame.shape[0]) != (width, height):
        shrinking = frame.shape[1] > width
        interpolation = cv2.INTER_AREA if shrinking else cv2.INTER_LINEAR
        frame = np.asarray(
            cv2.resize(frame, (width, height), interpolation=interpolation), dtype=np.uint8
        )
    bgr = cv2.cvtColor(frame, cv2.COLOR_RGB2BGR)
    ok, buffer = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, settings.quality])
    if not ok:
        raise ValueError("JPEG encoding failed")
    return ImagePart(
        jpeg=buffer.tobytes(),
        width=width,
        height=height,
        detail=settings.detail,
        pinned=pinned,
        step=step,
    )


def read_rgb(path: str | Path) -> npt.NDArray[np.uint8]:
    """Read an image file (JPEG, PNG, …) as RGB; PromptError when it is not an image."""
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise PromptError(f"{str(path)!r} is not a readable image file")
    return np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)


# --- token estimates -------------------------------------------------------------------------
# Providers report real prompt tokens in `usage`; these estimates exist so that a history policy
# can budget before sending and each request can say what its images cost.

OPENAI_LOW_TOKENS = 85  # a `detail=low` image, any size
OPENAI_TILE_TOKENS = 170  # per 512-px tile at `detail=high`, on top of the 85 base
OPENAI_TILE = 512
OPENAI_MAX_SIDE = 2048
OPENAI_SHORT_SIDE = 768


def openai_image_tokens(width: int, height: int, detail: Detail = "auto") -> int:
    """GPT-4o-class cost: 85 at low detail; high/auto scale to fit 2048², then the short side
    down to 768 (never up), then 85 + 170 per 512-px tile."""
    if detail == "low":
        return OPENAI_LOW_TOKENS
    scale = min(1.0, OPENAI_MAX_SIDE / max(width, height))
    w, h = width * scale, height * scale
    scale = min(1.0, OPENAI_SHORT_SIDE / min(w, h))
    w, h = w * scale, h * scale
    tiles = math.ceil(w / OPENAI_TILE) * math.ceil(h / OPENAI_TILE)
    return OPENAI_LOW_TOKENS + OPENAI_TILE_TOKENS * tiles


ANTHROPIC_PIXELS_PER_TOKEN = 750  # Anthropic's published estimate: tokens ≈ width·height / 750
ANTHROPIC_MAX_SIDE = 1568  # images are scaled so the long side is at most this


def anthropic_image_tokens(width: int, height: int, detail: Detail = "auto") -> int:
    scale = min(1.0, ANTHROPIC_MAX_SIDE / max(width, height))
    return math.ceil(width * scale * height * scale / ANTHROPIC_PIXELS_PER_TOKEN)


CHARS_PER_TOKEN = 4  # rough English text estimate, used only for budgeting


def estimate_text_tokens(text: str) -> int:
    return math.ceil(len(text) / CHARS_PER_TOKEN)
