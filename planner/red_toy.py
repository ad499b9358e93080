"""The red chew toy by its colour: one HSV test for the offline planner and the goal detector.

Each keeps its own thresholds in its settings (they are tuned and reported apart); the test and
the image size the minimum pixel count is given for are shared here.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

#: image area (320x240) the minimum red pixel counts are given for
REFERENCE_AREA = 320 * 240


def red_mask(
    rgb: npt.NDArray[np.uint8], hue_low: int, hue_high: int, min_saturation: int, min_value: int
) -> npt.NDArray[np.bool_]:
    """Pixels red enough to be the toy: OpenCV hue <= `hue_low` or >= `hue_high` (red wraps
    round 0), saturated and bright enough."""
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    hue, sat, val = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    red = (hue <= hue_low) | (hue >= hue_high)
    mask: npt.NDArray[np.bool_] = red & (sat >= min_saturation) & (val >= min_value)
    return mask


def pixels_needed(min_pixels: int, shape: tuple[int, ...]) -> int:
    """The fewest red pixels that count at this image size (`min_pixels` is for 320x240)."""
    return max(3, round(min_pixels * shape[0] * shape[1] / REFERENCE_AREA))
