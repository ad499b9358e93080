"""Floor and what stands on it, from colour alone, for cameras without depth (a webcam).

Appearance-based obstacle detection (Ulrich & Nourbakhsh, AAAI 2000): the strip of image just
in front of the feet is floor, so its colours (a coarse HSV histogram: a tiled floor has two
tones, a lawn a texture) are the floor's. Every other colour is something standing on the
floor. With a flat floor and the camera's height and pitch, each column is then read as runs:
a floor run lies on the ground plane, and a run of other colours is a vertical face standing
where its bottom row meets the ground. The face ends where the floor's colour comes back above
it (the lawn beyond a log), so its top row gives its height: cam_h - d * (ray slope at the top).
A log or a cushion is judged low enough to climb, a wall or a bush (which reaches the top of
the image, or the sky) too tall. A bush's leaves bulge over its foot, so foliage stands where
the nearest face on its row meets the floor (`foliage_feet`).

The result is a planar depth image the rest of the planner reads unchanged. What colour cannot
say: an overhang's underside (a couch or bench seat) meets no floor, so its bottom row put on
the ground plane lands far behind it (often out of range); the floor seen beneath it reads as
free. The planner finds such a thing by bumping into it (progress tracking, the recovery
ladder, and the felt obstacles on the local map).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from planner.offline.settings import OfflineSettings

#: HSV histogram bins: hue, saturation, value (OpenCV ranges 180, 256, 256)
_BINS = (18, 16, 8)
#: the floor sample: this share of the rows at the bottom, the middle half of the columns
_STRIP_ROWS = 0.12
#: a colour counts as floor when the strip has at least this share of its pixels in that bin
_MIN_SHARE = 0.003
#: hues this close (OpenCV units, 20 deg) are one colour above and below a seat
_SAME_HUE = 10
#: reference image size the row and column counts in the settings are given for (320 x 240)
_REFERENCE_ROWS = 240
_REFERENCE_COLUMNS = 320
#: farther than any face: a pixel that is not one takes no part in the nearest foot
_NO_FACE = np.float32(1e6)


def colour_index(hsv: npt.NDArray[np.uint8]) -> npt.NDArray[np.int32]:
    """Each pixel's bin in the coarse HSV histogram."""
    h = hsv.astype(np.int32)
    h_bins, s_bins, v_bins = _BINS
    return (
        (h[..., 0] * h_bins // 180) * (s_bins * v_bins)
        + (h[..., 1] * s_bins // 256) * v_bins
        + h[..., 2] * v_bins // 256
    )


def to_hsv(rgb: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """The image in OpenCV HSV (hue 0-179)."""
    return np.asarray(cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV), dtype=np.uint8)


def strip_colours(index: npt.NDArray[np.int32]) -> npt.NDArray[np.bool_]:
    """The histogram bins the strip in front of the feet has enough of: the floor's colours."""
    rows, cols = index.shape
    strip = index[rows - max(2, round(rows * _STRIP_ROWS)) :, cols // 4 : 3 * cols // 4]
    counts = np.bincount(strip.ravel(), minlength=_BINS[0] * _BINS[1] * _BINS[2])
    return np.asarray(counts >= max(3.0, _MIN_SHARE * strip.size))


def floor_mask(
    index: npt.NDArray[np.int32], colours: npt.NDArray[np.bool_]
) -> npt.NDArray[np.bool_]:
    """Pixels of the floor's colours (`colours`: histogram bins), specks removed."""
    floor = colours[index].astype(np.uint8)
    return cv2.morphologyEx(floor, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8)) > 0


@dataclass(frozen=True, slots=True)
class ColourEdges:
    """Where a different colour begins just above a pixel (row r vs r - 1), and the hue."""

    #: between two clearly coloured sides of distinct hue (dirt below a hedge), where what is
    #: below may be a slope rising to what is above
    hues: npt.NDArray[np.bool_]
    #: also between a grey side and a tinted one (a cushion before a white wall, a bush below
    #: the sky), where the tinted side ends
    cuts: npt.NDArray[np.bool_]
    #: each pixel's hue, median-blurred (OpenCV 0-179)
    hue: npt.NDArray[np.int32]
    #: saturated enough for its hue to count (`colour_edge_saturation`)
    coloured: npt.NDArray[np.bool_]


def _hue_apart(a: npt.NDArray[np.int32], b: npt.NDArray[np.int32]) -> npt.NDArray[np.int32]:
    """How far apart two hues are on the hue circle (OpenCV units, 0-90)."""
    apart = np.abs(a - b)
    return np.minimum(apart, 180 - apart)


def colour_edges(hsv: npt.NDArray[np.uint8], settings: OfflineSettings) -> ColourEdges:
    """The colour edges of an image. Dim pixels and shading within one hue (a bush, a
    grey-blue couch) make no edge."""
    hue = cv2.medianBlur(hsv[..., 0], 5).astype(np.int32)
    sat = cv2.medianBlur(hsv[..., 1], 5)
    coloured = sat >= settings.colour_edge_saturation
    # the boundary above row r: rows r - 1 and r (the blur took the noise, and a median keeps
    # a step a step)
    hues = np.zeros(hue.shape, dtype=np.bool_)
    apart = _hue_apart(hue[1:], hue[:-1]) >= settings.colour_edge_hue
    hues[1:] = apart & coloured[1:] & coloured[:-1]
    grey = sat <= settings.colour_edge_grey
    tinted = sat >= settings.colour_edge_tint
    cuts = hues.copy()
    cuts[1:] |= (grey[1:] & tinted[:-1]) | (tinted[1:] & grey[:-1])
    return ColourEdges(hues, cuts, hue, coloured)


def standing_runs(
    floor: npt.NDArray[np.bool_],
    edges: ColourEdges,
    horizon: float,
    settings: OfflineSettings,
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.intp]]:
    """(standing, bottom): pixels of a run of non-floor colours that stands on the floor as a
    face, and per pixel the image row where its run meets the floor. Floor-coloured gaps
    of up to `colour_gap_rows` inside a run belong to it (a highlight on a bush); runs
    shorter than `colour_min_rows` are noise. A run is cut where another colour begins
    (`edges.cuts`); the part above does not meet the floor, and a run that ends in another
    hue (`edges.hues`) below the horizon (`colour_horizon_rows` margin) may be a slope rising
    to that height or a step in front of something: its height is unknown, so it is left out
    (a dirt hill in front of a hedge). Unless that hue is a thin band with the run's own hue
    above it (`colour_seat_rows`): then the band is a seat in front, and the run goes on
    behind it (a hedge behind a bench, whose seat is at the camera's height)."""
    rows = floor.shape[0]
    scale = rows / _REFERENCE_ROWS
    # odd kernel lengths: an even one is anchored off-centre and shifts every run by a row
    gap = 2 * (round(settings.colour_gap_rows * scale) // 2) + 1
    least = 2 * (round(settings.colour_min_rows * scale) // 2) + 1
    mask = cv2.morphologyEx((~floor).astype(np.uint8), cv2.MORPH_CLOSE, np.ones((gap, 1), np.uint8))
    other = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((least, 1), np.uint8)) > 0
    below = np.zeros_like(other)
    below[:-1] = other[1:]
    above = np.zeros_like(other)
    above[1:] = other[:-1]
    cut_below = np.zeros_like(edges.cuts)
    cut_below[:-1] = edges.cuts[1:]
    # row numbers fit int16; the running minimum and maximum below are the slow part
    r = np.arange(rows, dtype=np.int16)[:, None]
    on_floor = other & ~below
    # a pixel's run starts at the first run start at or below it, and ends at the last end
    # at or above it
    starts = np.where(on_floor | (other & cut_below), r, np.int16(rows))
    bottom = np.minimum(np.minimum.accumulate(starts[::-1], axis=0)[::-1], np.int16(rows - 1))
    ends = np.where(other & (~above | edges.cuts), r, np.int16(-1))
    top = np.maximum.accumulate(ends, axis=0)
    cols = np.arange(floor.shape[1])[None, :]
    meets = on_floor[bottom, cols]
    capped = (edges.hues & above)[np.maximum(top, 0), cols] & (top > 0)
    unsure = capped & (top >= horizon - settings.colour_horizon_rows * scale)
    if settings.colour_seat_rows > 0 and unsure.any():
        unsure[unsure] = ~_under_a_band(
            np.nonzero(unsure), top, other, edges, settings.colour_seat_rows * scale
        )
    return other & meets & ~unsure, np.asarray(bottom, dtype=np.intp)


def _under_a_band(
    at: tuple[npt.NDArray[np.intp], ...],
    top: npt.NDArray[np.int16],
    other: npt.NDArray[np.bool_],
    edges: ColourEdges,
    thickest: float,
) -> npt.NDArray[np.bool_]:
    """For the pixels `at` (rows, columns): does its run's top meet a band of another colour
    at most `thickest` rows thick, with a non-floor colour of the run's own hue above the
    band?"""
    rows = top.shape[0]
    r = np.arange(rows, dtype=np.int16)[:, None]
    # the band above the run's top row t spans rows e..t-1, e the last edge above t
    last_edge = np.maximum.accumulate(np.where(edges.cuts, r, np.int16(-1)), axis=0)
    cols = at[1]
    run_top = top[at].astype(np.intp)
    t = np.clip(run_top, 1, rows - 1)
    e = last_edge[t - 1, cols].astype(np.intp)
    over = np.maximum(e - 1, 0)
    same = _hue_apart(edges.hue[over, cols], edges.hue[t, cols]) < _SAME_HUE
    return np.asarray((run_top > 0) & (e >= 1) & (t - e <= thickest) & same & other[over, cols])


def foliage_feet(
    ahead: npt.NDArray[np.float32],
    standing: npt.NDArray[np.bool_],
    bottom: npt.NDArray[np.intp],
    edges: ColourEdges,
    settings: OfflineSettings,
    columns: int,
) -> npt.NDArray[np.float32]:
    """Per pixel, how far ahead its face stands: `ahead` (where its run meets the floor), and
    for foliage (a run whose bottom pixel is a saturated hue in `colour_foliage_hues`) the
    nearest such place of a face on its row within `colour_foliage_columns`. A bush's leaves
    bulge, so its silhouette rises towards its sides, and there the run meets the ground far
    behind the bush's front: a round bush read column by column is a wedge pointing away, and
    a gap beside it looks wider than it is. `columns` is the full image's width."""
    wide = settings.colour_foliage_columns * columns / _REFERENCE_COLUMNS / settings.depth_stride
    kernel = 2 * (round(wide) // 2) + 1
    if kernel <= 1:
        return ahead
    faces = np.asarray(np.where(standing, ahead, _NO_FACE), dtype=np.float32)
    nearest = cv2.erode(faces, np.ones((1, kernel), np.uint8))  # the row's minimum, exact
    low, high = settings.colour_foliage_hues
    green = (edges.hue >= low) & (edges.hue <= high) & edges.coloured
    foliage = standing & green[bottom, np.arange(bottom.shape[1])[None, :]]
    return np.asarray(np.where(foliage, np.minimum(ahead, nearest), ahead), dtype=np.float32)


def floor_depth(
    rgb: npt.NDArray[np.uint8],
    camera: tuple[float, float, float, float, float, float],
    settings: OfflineSettings,
    known: npt.NDArray[np.bool_] | None = None,
) -> npt.NDArray[np.float32]:
    """A planar depth image (metres, 0 = no return) of the floor and of the faces that stand on
    it, judged from colour; `camera` is (fx, fy, cx, cy, height, pitch)."""
    hsv = to_hsv(rgb)
    return depth_from_colour(hsv, colour_index(hsv), camera, settings, known)


def depth_from_colour(
    hsv: npt.NDArray[np.uint8],
    index: npt.NDArray[np.int32],
    camera: tuple[float, float, float, float, float, float],
    settings: OfflineSettings,
    known: npt.NDArray[np.bool_] | None = None,
) -> npt.NDArray[np.float32]:
    """`floor_depth` from the image's HSV and histogram bins. The floor's colours are the
    strip's, and `known` (bins walked over earlier) when given. Columns are judged every
    `depth_stride`-th (what the depth perception reads) and repeated between."""
    _, fy, _, cy, cam_h, pitch = camera
    rows, cols = index.shape
    colours = strip_colours(index)
    if known is not None:
        colours = colours | known
    step = settings.depth_stride
    floor = floor_mask(index, colours)[:, ::step]
    horizon = cy - fy * math.tan(pitch)  # the image row of the camera's own height, far off
    edges = colour_edges(np.ascontiguousarray(hsv[:, ::step]), settings)
    standing, bottom = standing_runs(floor, edges, horizon, settings)
    slope = (np.arange(rows, dtype=np.float32) - cy) / fy  # ray's downward slope, camera frame
    cos_p, sin_p = math.cos(pitch), math.sin(pitch)
    down = slope * cos_p + sin_p  # > 0: the ray meets the ground
    forward = cos_p - slope * sin_p  # the ray's forward share per metre of planar depth
    ground = np.where(down > 1e-3, cam_h / np.maximum(down, 1e-3), 0.0).astype(np.float32)
    ground[ground * forward > settings.max_range] = 0.0
    # a face stands at the forward distance where its run meets the floor
    feet = np.asarray((ground * forward)[bottom], dtype=np.float32)
    ahead = foliage_feet(feet, standing, bottom, edges, settings, cols)
    face = ahead / np.maximum(forward, 1e-3)[:, None]
    depth = np.where(standing, face, np.where(floor, ground[:, None], 0.0))
    return np.asarray(np.repeat(depth, step, axis=1)[:, :cols], dtype=np.float32)
