"""A still of docs/foxglove-layout.json drawn from a recording, without the Foxglove app.

The panels of the layout, from the same topics: the head camera (`/head/image`), the course
from above with the robot's path (`/scene`, `/robot/pose`; the layout's 3D panel seen from
straight above), the log (`/log`), the last decision (`/decision`) and the budget and tokens
(`/budget`). For docs and for machines where the Foxglove app cannot run; it is a picture of
what the layout shows, not a screenshot of Foxglove.

    python -m server.foxglove.preview RECORDING.mcap OUT.png [--at 0.6]
"""

from __future__ import annotations

import argparse
import base64
import json
import math
import textwrap
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from mcap.reader import make_reader

LEVELS = {1: "DEBUG", 2: "INFO", 3: "WARN", 4: "ERROR", 5: "FATAL"}


@dataclass
class Recording:
    """The messages the preview draws, read from an MCAP file (log time, message)."""

    images: list[tuple[int, dict[str, Any]]] = field(default_factory=list)
    poses: list[tuple[int, dict[str, Any]]] = field(default_factory=list)
    logs: list[tuple[int, dict[str, Any]]] = field(default_factory=list)
    decisions: list[tuple[int, dict[str, Any]]] = field(default_factory=list)
    budgets: list[tuple[int, dict[str, Any]]] = field(default_factory=list)
    scene: dict[str, Any] | None = None


def read(path: Path) -> Recording:
    out = Recording()
    lists = {
        "/head/image": out.images,
        "/robot/pose": out.poses,
        "/log": out.logs,
        "/decision": out.decisions,
        "/budget": out.budgets,
    }
    with path.open("rb") as stream:
        for _schema, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            data = json.loads(message.data)
            if channel.topic == "/scene" and out.scene is None:
                out.scene = data
            elif channel.topic in lists:
                lists[channel.topic].append((message.log_time, data))
    return out


def render(recording: Recording, output: Path, at: float = 1.0) -> Path:
    """Draw the layout at the fraction `at` of the recording (1.0: its end) into a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Polygon

    if not recording.images:
        raise ValueError("the recording has no camera frames")
    first = recording.images[0][0]
    every = (recording.images, recording.poses, recording.logs, recording.budgets)
    last = max(t for series in every for t, _ in series)
    now = first + int((last - first) * at)

    def upto(series: list[tuple[int, dict[str, Any]]]) -> list[dict[str, Any]]:
        return [m for t, m in series if t <= now] or [m for _, m in series[:1]]

    fig = plt.figure(figsize=(16, 9), dpi=100, facecolor="#1b1d22")
    grid = fig.add_gridspec(2, 3, height_ratios=[1.35, 1], hspace=0.18, wspace=0.12)
    style: dict[str, Any] = {"color": "#d8dde6", "fontsize": 10}

    camera = fig.add_subplot(grid[0, 0])
    jpeg = base64.b64decode(upto(recording.images)[-1]["data"])
    frame = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    if frame is None:
        raise ValueError("the recording's camera frame is not a JPEG")
    camera.imshow(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
    camera.set_title("Image  /head/image", loc="left", **style)
    camera.axis("off")

    world = fig.add_subplot(grid[0, 1:])
    world.set_facecolor("#23262d")
    world.set_title("3D  /scene, /robot/pose, /tf (from above)", loc="left", **style)
    for entity in (recording.scene or {}).get("entities", []):
        for cube in entity.get("cubes", []):
            world.add_patch(Polygon(_corners(cube), closed=True, **_fill(cube["color"])))
        for cylinder in entity.get("cylinders", []):
            centre = cylinder["pose"]["position"]
            radius = cylinder["size"]["x"] / 2
            world.add_patch(Circle((centre["x"], centre["y"]), radius, **_fill(cylinder["color"])))
        for text in entity.get("texts", []):
            where = text["pose"]["position"]
            world.text(where["x"], where["y"], text["text"], fontsize=8, color="#ffffff")
    path = [m["pose"]["position"] for m in upto(recording.poses)]
    if path:
        world.plot([p["x"] for p in path], [p["y"] for p in path], color="#3388ff", lw=2)
        yaw = _yaw(upto(recording.poses)[-1]["pose"]["orientation"])
        world.arrow(
            path[-1]["x"],
            path[-1]["y"],
            0.35 * math.cos(yaw),
            0.35 * math.sin(yaw),
            width=0.06,
            color="#3388ff",
        )
    world.set_aspect("equal")
    world.autoscale_view()
    world.tick_params(colors="#8a909c", labelsize=8)

    logs = fig.add_subplot(grid[1, 0])
    lines = [
        _clip(f"{LEVELS.get(m['level'], '?'):5} {m['name']}: {m['message']}", 60)
        for m in upto(recording.logs)
    ]
    _text_panel(logs, "Log  /log", "\n".join(lines[-14:]), style)

    decision = fig.add_subplot(grid[1, 1])
    last_decision = upto(recording.decisions)[-1] if recording.decisions else {}
    shown = {k: last_decision.get(k) for k in ("step", "skill", "magnitude", "progress", "source")}
    reasoning = textwrap.wrap(" ".join(str(last_decision.get("reasoning", "")).split()), 54)
    body = json.dumps(shown, indent=1) + "\nreasoning:\n" + "\n".join(reasoning[:7])
    _text_panel(decision, "Raw Messages  /decision", body, style)

    budget = fig.add_subplot(grid[1, 2])
    budget.set_facecolor("#23262d")
    spent = [(t, m) for t, m in recording.budgets if t <= now]
    if spent:
        xs = [(t - first) / 1e9 for t, _ in spent]
        budget.plot(xs, [m["skill_seconds"] for _, m in spent], label="skill seconds")
        budget.plot(xs, [m["budget_left_s"] for _, m in spent], label="budget left (s)")
        budget.legend(fontsize=8)
    budget.set_title("Plot  /budget", loc="left", **style)
    budget.tick_params(colors="#8a909c", labelsize=8)
    fig.suptitle(
        "docs/foxglove-layout.json drawn from a recording by server.foxglove.preview "
        "(not a screenshot of the Foxglove app)",
        color="#8a909c",
        fontsize=10,
        y=0.995,
    )
    fig.savefig(output, facecolor=fig.get_facecolor())
    plt.close(fig)
    return output


def _clip(text: str, width: int) -> str:
    flat = " ".join(text.split())
    return flat if len(flat) <= width else flat[: width - 1] + "…"


def _corners(cube: dict[str, Any]) -> list[tuple[float, float]]:
    centre, size = cube["pose"]["position"], cube["size"]
    yaw = _yaw(cube["pose"]["orientation"])
    c, s = math.cos(yaw), math.sin(yaw)
    half = [(size["x"] / 2 * i, size["y"] / 2 * j) for i, j in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    return [(centre["x"] + c * x - s * y, centre["y"] + s * x + c * y) for x, y in half]


def _fill(colour: dict[str, float]) -> dict[str, Any]:
    return {"facecolor": (colour["r"], colour["g"], colour["b"], colour["a"]), "edgecolor": "none"}


def _yaw(q: dict[str, float]) -> float:
    return math.atan2(2 * (q["w"] * q["z"] + q["x"] * q["y"]), 1 - 2 * (q["y"] ** 2 + q["z"] ** 2))


def _text_panel(axes: Any, title: str, body: str, style: dict[str, Any]) -> None:
    axes.set_facecolor("#23262d")
    axes.set_xticks([])
    axes.set_yticks([])
    axes.set_title(title, loc="left", **style)
    axes.text(
        0.02,
        0.97,
        body,
        va="top",
        ha="left",
        family="monospace",
        fontsize=8,
        color="#d8dde6",
        transform=axes.transAxes,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("recording", type=Path)
    parser.add_argument("output", type=Path)
    parser.add_argument("--at", type=float, default=1.0, help="where in the recording, 0 to 1")
    args = parser.parse_args()
    render(read(args.recording), args.output, min(1.0, max(0.0, args.at)))


if __name__ == "__main__":
    main()
