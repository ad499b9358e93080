"""The messages of the Foxglove topics (`server.foxglove.schemas`), as plain JSON-ready dicts.

Pure functions of what happened, for the MCAP export and the live view alike: a camera frame,
a pose (as `foxglove.PoseInFrame` and as the transforms world → base → head), the course as a
scene, a log line, a decision, an event, the budget with its tokens, a health report.

Frames: `world` (the course's, metres, z up), `base` (the robot's trunk centre, x forward) and
`head` (the head camera's optical frame: z forward, x right, y down, as Foxglove's image
panels expect). The camera's mount is the sim's (`robot_driver.sim.robot_model`: the D435 on
the head, tilted down by `CAMERA_PITCH`); the trunk is drawn at its walking height.
"""

from __future__ import annotations

import base64
import math
from typing import Any

from robot_driver.sim.robot_model import CAMERA_PITCH, CAMERA_POS, DEFAULT_HEIGHT

LOG_DEBUG, LOG_INFO, LOG_WARNING, LOG_ERROR = 1, 2, 3, 4
WORLD, BASE, HEAD = "world", "base", "head"
#: Base → optical frame (z forward, x right, y down): rpy (-90°, 0, -90°).
_OPTICAL = (-0.5, 0.5, -0.5, 0.5)
TOY_COLOUR = {"r": 0.85, "g": 0.1, "b": 0.1, "a": 1.0}
RING_COLOUR = {"r": 0.2, "g": 0.8, "b": 0.3, "a": 0.25}
START_COLOUR = {"r": 0.2, "g": 0.4, "b": 0.9, "a": 0.6}


def stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _multiply(a: tuple[float, ...], b: tuple[float, ...]) -> dict[str, float]:
    """The Hamilton product a ⊗ b of (x, y, z, w) quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return {
        "x": aw * bx + ax * bw + ay * bz - az * by,
        "y": aw * by - ax * bz + ay * bw + az * bx,
        "z": aw * bz + ax * by - ay * bx + az * bw,
        "w": aw * bw - ax * bx - ay * by - az * bz,
    }


def yaw_quaternion(yaw: float) -> dict[str, float]:
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}


#: The head camera's mount in the base frame: its place, and its pitch then the optical axes.
CAMERA_ROTATION = _multiply(
    (0.0, math.sin(CAMERA_PITCH / 2), 0.0, math.cos(CAMERA_PITCH / 2)), _OPTICAL
)
CAMERA_TRANSLATION = {"x": CAMERA_POS[0], "y": CAMERA_POS[1], "z": CAMERA_POS[2]}


def pose_in_frame(ns: int, pose: dict[str, Any]) -> dict[str, Any]:
    return {
        "timestamp": stamp(ns),
        "frame_id": WORLD,
        "pose": {
            "position": {"x": pose["x"], "y": pose["y"], "z": pose.get("z", 0.0)},
            "orientation": yaw_quaternion(pose["yaw"]),
        },
    }


def transforms(ns: int, pose: dict[str, Any]) -> dict[str, Any]:
    """world → base (the pose) and base → head (the camera's mount), one message."""
    base = {
        "timestamp": stamp(ns),
        "parent_frame_id": WORLD,
        "child_frame_id": BASE,
        "translation": {"x": pose["x"], "y": pose["y"], "z": pose.get("z", DEFAULT_HEIGHT)},
        "rotation": yaw_quaternion(pose["yaw"]),
    }
    head = {
        "timestamp": stamp(ns),
        "parent_frame_id": BASE,
        "child_frame_id": HEAD,
        "translation": CAMERA_TRANSLATION,
        "rotation": CAMERA_ROTATION,
    }
    return {"transforms": [base, head]}


def image(ns: int, jpeg: bytes) -> dict[str, Any]:
    return {
        "timestamp": stamp(ns),
        "frame_id": HEAD,
        "data": base64.b64encode(jpeg).decode("ascii"),
        "format": "jpeg",
    }


def image_json(ns: int, jpeg: bytes) -> bytes:
    """`image()` already serialised: the same JSON, without `json.dumps` scanning ~100 kB of
    base64 for characters to escape (there are none), which cost the live view 0.5 ms a frame."""
    seconds = ns // 1_000_000_000
    return b"".join(
        (
            b'{"timestamp": {"sec": %d, "nsec": %d}, "frame_id": "%s", "data": "'
            % (seconds, ns % 1_000_000_000, HEAD.encode()),
            base64.b64encode(jpeg),
            b'", "format": "jpeg"}',
        )
    )


def log(ns: int, level: int, message: str, name: str) -> dict[str, Any]:
    return {
        "timestamp": stamp(ns),
        "level": level,
        "message": message,
        "name": name,
        "file": "",
        "line": 0,
    }


def event(kind: str, episode_id: str, step: int | None, **detail: Any) -> dict[str, Any]:
    return {"type": kind, "episode_id": episode_id, "step": step, "detail": detail}


def decision(
    episode_id: str,
    step: int,
    fields: dict[str, Any],
) -> dict[str, Any]:
    """`vlmpc.Decision` from a step's fields (a recorded row's or the live events')."""
    return {
        "episode_id": episode_id,
        "step": step,
        "skill": fields.get("skill"),
        "magnitude": fields.get("magnitude"),
        "progress": fields.get("progress"),
        "source": fields.get("source", ""),
        "reasoning": fields.get("reasoning", ""),
        "plan": fields.get("plan") or [],
        "error": fields.get("error"),
        "usage": fields.get("usage") or {},
        "decide_seconds": fields.get("decide_seconds", 0.0),
    }


def decision_line(fields: dict[str, Any]) -> str:
    """`step 3 Walk Medium (planner): <reasoning>` for the log."""
    skill = (
        f"{fields.get('skill')} {fields.get('magnitude')}" if fields.get("skill") else "no motion"
    )
    text = f"step {fields.get('step')} {skill} ({fields.get('source', '')})"
    reasoning = str(fields.get("reasoning") or "").strip()
    return f"{text}: {reasoning}" if reasoning else text


def budget(
    episode_id: str, steps: int, skill_seconds: float, budget_s: float, tokens: tuple[int, int]
) -> dict[str, Any]:
    return {
        "episode_id": episode_id,
        "steps": steps,
        "skill_seconds": skill_seconds,
        "budget_s": budget_s,
        "budget_left_s": max(0.0, budget_s - skill_seconds),
        "prompt_tokens": tokens[0],
        "completion_tokens": tokens[1],
    }


def health(report: dict[str, Any]) -> dict[str, Any]:
    """`vlmpc.Health` from a `/api/robots` report."""
    return {
        "backend": report["name"],
        "status": report["status"],
        "ready": report["ready"],
        "blockers": list(report["blockers"]),
        "checks": list(report["checks"]),
    }


def scene(ns: int, course: dict[str, Any]) -> dict[str, Any]:
    """The placed course (`GET /api/courses/{name}?seed=`'s data) as a `foxglove.SceneUpdate`:
    each obstacle a box of its footprint and height, the toy, its success ring and the start.
    Every earlier entity is deleted first, so a new episode's course replaces the last one."""
    entities = [_obstacle(ns, index, o) for index, o in enumerate(course.get("obstacles", []))]
    goal = course.get("goal")
    if goal is not None:
        toy = _cylinder(goal["x"], goal["y"], 0.05, 0.1, 0.1, TOY_COLOUR)
        ring = _cylinder(goal["x"], goal["y"], 0.005, 2 * goal["radius"], 0.01, RING_COLOUR)
        entities.append(_entity(ns, "goal", cylinders=[toy, ring], label=("toy", goal, 0.25)))
    start = course.get("start")
    if start is not None:
        marker = {
            "pose": {
                "position": {"x": start["x"], "y": start["y"], "z": 0.01},
                "orientation": yaw_quaternion(start.get("yaw", 0.0)),
            },
            "size": {"x": 0.4, "y": 0.08, "z": 0.02},
            "color": START_COLOUR,
        }
        entities.append(_entity(ns, "start", cubes=[marker]))
    return {"deletions": [{"timestamp": stamp(ns), "type": 1, "id": ""}], "entities": entities}


def _obstacle(ns: int, index: int, obstacle: dict[str, Any]) -> dict[str, Any]:
    sx, sy = obstacle["size"][0], obstacle["size"][1]
    height = float(obstacle.get("height", obstacle["size"][2]))
    red, green, blue = [*(obstacle.get("colour") or ()), 0.6, 0.6, 0.6][:3]
    cube = {
        "pose": {
            "position": {"x": obstacle["x"], "y": obstacle["y"], "z": height / 2},
            "orientation": yaw_quaternion(float(obstacle.get("yaw", 0.0))),
        },
        "size": {"x": sx, "y": sy, "z": height},
        "color": {"r": red, "g": green, "b": blue, "a": 0.85},
    }
    name = str(obstacle.get("name") or obstacle.get("kind") or f"obstacle {index}")
    return _entity(ns, f"obstacle-{index}", cubes=[cube], label=(name, obstacle, height + 0.1))


def _cylinder(
    x: float, y: float, z: float, diameter: float, height: float, colour: dict[str, float]
) -> dict[str, Any]:
    return {
        "pose": {"position": {"x": x, "y": y, "z": z}, "orientation": yaw_quaternion(0.0)},
        "size": {"x": diameter, "y": diameter, "z": height},
        "color": colour,
    }


def _entity(
    ns: int,
    entity_id: str,
    *,
    cubes: list[dict[str, Any]] | None = None,
    cylinders: list[dict[str, Any]] | None = None,
    label: tuple[str, dict[str, Any], float] | None = None,
) -> dict[str, Any]:
    texts = []
    if label is not None:
        text, where, z = label
        texts.append(
            {
                "pose": {
                    "position": {"x": where["x"], "y": where["y"], "z": z},
                    "orientation": yaw_quaternion(0.0),
                },
                "billboard": True,
                "font_size": 14.0,
                "scale_invariant": True,
                "color": {"r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0},
                "text": text,
            }
        )
    return {
        "timestamp": stamp(ns),
        "frame_id": WORLD,
        "id": entity_id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False,
        "cubes": cubes or [],
        "cylinders": cylinders or [],
        "texts": texts,
    }
