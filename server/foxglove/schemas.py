"""The topics and JSON schemas of every Foxglove stream vlmpc writes: the MCAP export
(`server.eval.exports.mcap`) and the live view (`server.foxglove.live`) use these, so one
Foxglove layout (docs/foxglove-layout.json) opens a recording and a live service alike.

JSON-encoded messages with JSON schemas (bytes as base64, as Foxglove's JSON profile asks);
the `foxglove.*` schemas follow Foxglove's own message definitions field for field (only the
fields vlmpc fills), the `vlmpc.*` ones are ours.
"""

from __future__ import annotations

from typing import Any

_TIME = {
    "type": "object",
    "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
}
_B64 = {"type": "string", "contentEncoding": "base64"}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}
_COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}}
_SHAPE = {"type": "object", "properties": {"pose": _POSE, "size": _VEC3, "color": _COLOR}}
_TEXT = {
    "type": "object",
    "properties": {
        "pose": _POSE,
        "billboard": {"type": "boolean"},
        "font_size": {"type": "number"},
        "scale_invariant": {"type": "boolean"},
        "color": _COLOR,
        "text": {"type": "string"},
    },
}
_FRAME_TRANSFORM = {
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": _VEC3,
        "rotation": _QUAT,
    },
}
SCHEMAS: dict[str, dict[str, Any]] = {
    "foxglove.CompressedImage": {
        "type": "object",
        "properties": {
            "timestamp": _TIME,
            "frame_id": {"type": "string"},
            "data": _B64,
            "format": {"type": "string"},
        },
    },
    "foxglove.RawImage": {
        "type": "object",
        "properties": {
            "timestamp": _TIME,
            "frame_id": {"type": "string"},
            "width": {"type": "integer"},
            "height": {"type": "integer"},
            "encoding": {"type": "string"},
            "step": {"type": "integer"},
            "data": _B64,
        },
    },
    "foxglove.CameraCalibration": {
        "type": "object",
        "properties": {
            "timestamp": _TIME,
            "frame_id": {"type": "string"},
            "width": {"type": "integer"},
            "height": {"type": "integer"},
            "distortion_model": {"type": "string"},
            "D": {"type": "array", "items": {"type": "number"}},
            "K": {"type": "array", "items": {"type": "number"}},
            "R": {"type": "array", "items": {"type": "number"}},
            "P": {"type": "array", "items": {"type": "number"}},
        },
    },
    "foxglove.PoseInFrame": {
        "type": "object",
        "properties": {"timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE},
    },
    "foxglove.FrameTransforms": {
        "type": "object",
        "properties": {"transforms": {"type": "array", "items": _FRAME_TRANSFORM}},
    },
    "foxglove.SceneUpdate": {
        "type": "object",
        "properties": {
            "deletions": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {
                        "timestamp": _TIME,
                        "type": {"type": "integer"},
                        "id": {"type": "string"},
                    },
                },
            },
            "entities": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {
                        "timestamp": _TIME,
                        "frame_id": {"type": "string"},
                        "id": {"type": "string"},
                        "lifetime": _TIME,
                        "frame_locked": {"type": "boolean"},
                        "cubes": {"type": "array", "items": _SHAPE},
                        "cylinders": {"type": "array", "items": _SHAPE},
                        "texts": {"type": "array", "items": _TEXT},
                    },
                },
            },
        },
    },
    "foxglove.Log": {
        "type": "object",
        "properties": {
            "timestamp": _TIME,
            "level": {"type": "integer", "description": "1 debug, 2 info, 3 warning, 4 error"},
            "message": {"type": "string"},
            "name": {"type": "string"},
            "file": {"type": "string"},
            "line": {"type": "integer"},
        },
    },
    "vlmpc.Decision": {
        "type": "object",
        "properties": {
            "episode_id": {"type": "string"},
            "step": {"type": "integer"},
            "skill": {"type": ["string", "null"]},
            "magnitude": {"type": ["string", "null"]},
            "progress": {"type": ["boolean", "null"]},
            "source": {"type": "string"},
            "reasoning": {"type": "string"},
            "plan": {"type": "array"},
            "error": {"type": ["string", "null"]},
            "usage": {"type": "object"},
            "decide_seconds": {"type": "number"},
        },
    },
    "vlmpc.Event": {
        "type": "object",
        "properties": {
            "type": {"type": "string"},
            "episode_id": {"type": "string"},
            "step": {"type": ["integer", "null"]},
            "detail": {"type": "object"},
        },
    },
    "vlmpc.Budget": {
        "type": "object",
        "properties": {
            "episode_id": {"type": "string"},
            "steps": {"type": "integer"},
            "skill_seconds": {"type": "number"},
            "budget_s": {"type": "number"},
            "budget_left_s": {"type": "number"},
            "prompt_tokens": {"type": "integer"},
            "completion_tokens": {"type": "integer"},
        },
    },
    "vlmpc.Health": {
        "type": "object",
        "properties": {
            "backend": {"type": "string"},
            "status": {"type": "string"},
            "ready": {"type": "boolean"},
            "blockers": {"type": "array", "items": {"type": "string"}},
            "checks": {"type": "array"},
        },
    },
}
TOPICS = {
    "/head/image": "foxglove.CompressedImage",
    "/head/depth": "foxglove.RawImage",
    "/head/calibration": "foxglove.CameraCalibration",
    "/robot/pose": "foxglove.PoseInFrame",
    "/tf": "foxglove.FrameTransforms",
    "/scene": "foxglove.SceneUpdate",
    "/log": "foxglove.Log",
    "/decision": "vlmpc.Decision",
    "/events": "vlmpc.Event",
    "/budget": "vlmpc.Budget",
    "/health": "vlmpc.Health",
}
#: Topics only a live service has (a recording holds no health samples).
LIVE_ONLY = frozenset({"/health"})
#: Topics only a recording has (depth and calibration are read back from the stored step).
RECORDED_ONLY = frozenset({"/head/depth", "/head/calibration"})
