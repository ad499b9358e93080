"""An episode out of the database: JSON lines plus its frames, or an annotated MP4.

- `jsonl`: the first line is the episode (`"type": "episode"`), then one line per step
  (`"type": "step"`: decision, reasoning, raw replies, usage, poses, applied command) with
  `frame` naming its JPEG, copied into a folder beside the file (`NAME-frames/step-007.jpg`).
- `mp4`: the egocentric view at each step, scaled to 640×480, held `seconds_per_step`, with the
  step, skill, magnitude and progress word on top and an excerpt of the reasoning below — the
  overlay the paper's authors made by hand for their videos. OpenCV's `mp4v` (MPEG-4 Part 2)
  codec: the one its bundled FFmpeg writes everywhere (H.264 is not in the wheels).
"""

from __future__ import annotations

import json
import re
import shutil
import textwrap
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from server.db import repository as repo
from server.db.frames import FrameStore
from server.db.models import Episode, Step
from server.eval.results import open_sessions
from server.schemas import EpisodeOut, StepOut
from server.settings import Settings

VIDEO_SIZE = (640, 480)
VIDEO_FPS = 10
FOURCC = "mp4v"
REASONING_CHARS = 240
FONT = cv2.FONT_HERSHEY_SIMPLEX


class ExportError(ValueError):
    """The episode cannot be exported as asked (unknown id or format, no frames, no codec)."""


def decode_frame(jpeg: bytes) -> npt.NDArray[np.uint8]:
    """JPEG bytes -> RGB HxWx3 uint8."""
    bgr = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ExportError("a stored frame is not a readable JPEG")
    rgb: npt.NDArray[np.uint8] = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB).astype(np.uint8)
    return rgb


async def load_episode(settings: Settings, episode_id: str) -> Episode:
    async with open_sessions(settings) as sessions, sessions() as session:
        episode = await repo.get_episode(session, episode_id, with_steps=True)
    if episode is None:
        raise ExportError(f"no episode {episode_id!r} in {settings.resolved_database_url}")
    return episode


async def export_episode(
    settings: Settings,
    episode_id: str,
    fmt: str,
    output: Path,
    *,
    seconds_per_step: float = 1.5,
) -> Path:
    """Write the episode as `fmt` (jsonl or mp4) to `output`; return the path written."""
    if fmt not in ("jsonl", "mp4"):
        raise ExportError(f"unknown format {fmt!r}; choose jsonl or mp4")
    episode = await load_episode(settings, episode_id)
    frames = FrameStore(settings.data_dir)
    output.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "jsonl":
        return write_jsonl(episode, frames, output)
    pictures = [
        (step, decode_frame(await frames.read(step.frame.path)))
        for step in episode.steps
        if step.frame is not None
    ]
    if not pictures:
        raise ExportError(f"episode {episode_id} has no stored frames to make a video of")
    return write_mp4(episode, pictures, output, seconds_per_step)


def write_jsonl(episode: Episode, frames: FrameStore, output: Path) -> Path:
    folder = output.with_name(f"{output.stem}-frames")
    folder.mkdir(exist_ok=True)
    with output.open("w", encoding="utf-8") as out:
        header = EpisodeOut.model_validate(episode).model_dump(mode="json")
        out.write(json.dumps({"type": "episode", **header}) + "\n")
        for step in episode.steps:
            line: dict[str, Any] = {
                "type": "step",
                "episode_id": episode.id,
                **StepOut.of(step).model_dump(mode="json", exclude={"frame_url"}),
                "raw_reply": list(step.raw_reply or []),
                "frame": None,
            }
            if step.frame is not None:
                name = f"step-{step.index:03d}.jpg"
                shutil.copyfile(frames.absolute(step.frame.path), folder / name)
                line["frame"] = f"{folder.name}/{name}"
            out.write(json.dumps(line) + "\n")
    return output


def _ascii(text: str) -> str:
    """OpenCV's Hershey fonts draw ASCII only; markdown marks are noise in a caption."""
    plain = re.sub(r"[#*`_]+", "", text)
    return " ".join(plain.encode("ascii", "replace").decode("ascii").split())


def _label(canvas: npt.NDArray[np.uint8], text: str, origin: tuple[int, int], scale: float) -> None:
    """White text on a dark box (an outline drawn thicker would be spaced wider than the text)."""
    (w, h), base = cv2.getTextSize(text, FONT, scale, 1)
    x, y = origin
    cv2.rectangle(canvas, (x - 4, y - h - 4), (x + w + 4, y + base + 2), (20, 20, 20), cv2.FILLED)
    cv2.putText(canvas, text, origin, FONT, scale, (255, 255, 255), 1, cv2.LINE_AA)


def annotate(
    rgb: npt.NDArray[np.uint8], episode: Episode, step: Step, total: int
) -> npt.NDArray[np.uint8]:
    """One video frame (BGR, 640×480): the view with the decision drawn over it."""
    frame = cv2.resize(rgb, VIDEO_SIZE, interpolation=cv2.INTER_LINEAR)
    canvas: npt.NDArray[np.uint8] = cv2.cvtColor(frame, cv2.COLOR_RGB2BGR).astype(np.uint8)
    height = VIDEO_SIZE[1]
    skill = f"{step.skill} {step.magnitude}" if step.skill else "no motion"
    progress = {True: "yes", False: "no", None: "-"}[step.progress]
    _label(canvas, f"step {step.index + 1}/{total}  {skill}", (12, 34), 0.9)
    _label(canvas, f"progress: {progress}", (12, 64), 0.6)
    _label(canvas, f"{episode.course or episode.location or ''}  {episode.method}", (12, 88), 0.5)
    text = _ascii(step.error or step.reasoning)[:REASONING_CHARS]
    lines = textwrap.wrap(text, width=62)[:4]
    if lines:
        top = height - 12 - 22 * len(lines)
        band = canvas[top - 10 :, :].astype(np.float32) * 0.45
        canvas[top - 10 :, :] = band.astype(np.uint8)
        for i, line in enumerate(lines):
            _label(canvas, line, (12, top + 16 + 22 * i), 0.55)
    return canvas


def write_mp4(
    episode: Episode,
    pictures: list[tuple[Step, npt.NDArray[np.uint8]]],
    output: Path,
    seconds_per_step: float,
) -> Path:
    writer = cv2.VideoWriter(str(output), cv2.VideoWriter.fourcc(*FOURCC), VIDEO_FPS, VIDEO_SIZE)
    if not writer.isOpened():
        raise ExportError(f"OpenCV cannot write {FOURCC!r} video to {output}")
    repeats = max(1, round(seconds_per_step * VIDEO_FPS))
    try:
        for step, rgb in pictures:
            frame = annotate(rgb, episode, step, len(episode.steps))
            for _ in range(repeats):
                writer.write(frame)
    finally:
        writer.release()
    return output
