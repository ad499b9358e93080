"""Seeded camera frames for planner tests."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from vlmpc_types import Observation


def frame(seed: int, size: tuple[int, int] = (640, 480)) -> npt.NDArray[np.uint8]:
    """A seeded 640×480 RGB test frame (smooth gradients plus noise, so JPEG has work)."""
    rng = np.random.default_rng(seed)
    w, h = size
    x = np.linspace(0, 255, w, dtype=np.float32)[None, :, None]
    y = np.linspace(0, 255, h, dtype=np.float32)[:, None, None]
    base = (x * rng.uniform(0.2, 1.0, 3) + y * rng.uniform(0.2, 1.0, 3)) / 2
    noise = rng.normal(0, 12, (h, w, 3))
    return np.clip(base + noise, 0, 255).astype(np.uint8)


def observation(step: int, seed: int | None = None) -> Observation:
    return Observation(rgb=frame(step if seed is None else seed), timestamp=float(step), step=step)


def write_examples(folder: Path, names: list[str]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for seed, name in enumerate(names):
        cv2.imwrite(str(folder / name), frame(seed)[:, :, ::-1])
    return folder
