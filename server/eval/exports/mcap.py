"""An MCAP file (`.mcap`) of one episode with channels Foxglove understands.

The topics and schemas are the live view's (`server.foxglove.schemas`, one layout for both),
JSON-encoded with JSON schemas (bytes as base64, as Foxglove's JSON profile asks):
- `/head/image` `foxglove.CompressedImage` — the JPEG the planner saw at each step;
- `/head/depth` `foxglove.RawImage` (16UC1, millimetres) when depth was kept;
- `/head/calibration` `foxglove.CameraCalibration` when intrinsics were logged;
- `/robot/pose` `foxglove.PoseInFrame` — the pose before and after each step, frame `world`;
- `/tf` `foxglove.FrameTransforms` — world → base (that pose) and base → head (the camera);
- `/scene` `foxglove.SceneUpdate` — the course as placed for the episode's seed (sim);
- `/log` `foxglove.Log` — each decision with its reasoning, the episode's start and end;
- `/decision` `vlmpc.Decision` — skill, magnitude, progress, reasoning, plan, usage, latency;
- `/events` `vlmpc.Event` — episode started, skill started/finished, episode ended;
- `/budget` `vlmpc.Budget` — skill seconds against the budget and the tokens, after each step.
Log time is when the thing happened (step start for what the planner saw and decided, step end
for a skill's outcome); messages are written in log-time order.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import Any

from mcap.writer import Writer

from server.db.frames import depth_z16
from server.eval.exports.episode import LoggedEpisode, wall_ns
from server.foxglove import messages as fox
from server.foxglove.course import placed_course
from server.foxglove.schemas import LIVE_ONLY, SCHEMAS, TOPICS

Message = tuple[int, str, dict[str, Any]]  # log time (ns), topic, message


def messages(logged: LoggedEpisode, course: dict[str, Any] | None = None) -> list[Message]:
    """Every message of the episode with its log time, in time order; `course` is the placed
    course for `/scene` (none without it)."""
    episode, out = logged.episode, []
    begin = wall_ns(episode.started_at or episode.created_at)
    started = fox.event(
        "episode_started", episode.id, None, course=episode.course, method=episode.method
    )
    out.append((begin, "/events", started))
    title = f"episode {episode.id} started: {episode.course or episode.backend}, {episode.method}"
    out.append((begin, "/log", fox.log(begin, fox.LOG_INFO, title, "episode")))
    if course is not None:
        out.append((begin, "/scene", fox.scene(begin, course)))
    tokens = (0, 0)
    for step in logged.steps:
        row, t0, t1 = step.row, step.started_ns, step.ended_ns
        if step.jpeg is not None:
            out.append((t0, "/head/image", fox.image(t0, step.jpeg)))
        if step.depth is not None:
            out.append((t0, "/head/depth", _depth(t0, step.depth)))
        if (k := row.intrinsics) is not None:
            out.append((t0, "/head/calibration", _calibration(t0, k)))
        if row.pose_before is not None:
            out.append((t0, "/robot/pose", fox.pose_in_frame(t0, row.pose_before)))
            out.append((t0, "/tf", fox.transforms(t0, row.pose_before)))
        fields = _fields(row)
        out.append((t0, "/decision", fox.decision(episode.id, row.index, fields)))
        level = fox.LOG_WARNING if row.error else fox.LOG_INFO
        out.append((t0, "/log", fox.log(t0, level, fox.decision_line(fields), "decision")))
        if row.skill is not None:
            skill = fox.event(
                "skill_started", episode.id, row.index, skill=row.skill, magnitude=row.magnitude
            )
            out.append((t0, "/events", skill))
            finished = fox.event(
                "skill_finished",
                episode.id,
                row.index,
                seconds=row.skill_seconds,
                moved=row.moved,
                stopped=row.stopped,
                goal_reached=row.goal_reached,
            )
            out.append((t1, "/events", finished))
        if row.pose_after is not None:
            out.append((t1, "/robot/pose", fox.pose_in_frame(t1, row.pose_after)))
            out.append((t1, "/tf", fox.transforms(t1, row.pose_after)))
        usage = row.usage or {}
        tokens = (
            tokens[0] + int(usage.get("prompt_tokens") or 0),
            tokens[1] + int(usage.get("completion_tokens") or 0),
        )
        spent = fox.budget(
            episode.id, row.index + 1, step.skill_time_after, episode.budget_s, tokens
        )
        out.append((t1, "/budget", spent))
    if episode.ended_at is not None:
        end = wall_ns(episode.ended_at)
        ended = fox.event(
            "episode_ended",
            episode.id,
            None,
            state=episode.state,
            success=episode.success,
            reason=episode.end_reason,
        )
        out.append((end, "/events", ended))
        line = f"episode {episode.id} {episode.state}: {episode.end_reason or ''}".rstrip(": ")
        out.append((end, "/log", fox.log(end, fox.LOG_INFO, line, "episode")))
    out.sort(key=lambda message: message[0])  # stable: same-time messages keep their order
    return out


def _fields(row: Any) -> dict[str, Any]:
    return {
        "step": row.index,
        "skill": row.skill,
        "magnitude": row.magnitude,
        "progress": row.progress,
        "source": row.source,
        "reasoning": row.reasoning,
        "plan": row.plan or [],
        "error": row.error,
        "usage": row.usage or {},
        "decide_seconds": row.decide_seconds,
    }


def _depth(ns: int, depth: Any) -> dict[str, Any]:
    z16 = depth_z16(depth).astype("<u2")
    height, width = z16.shape
    return {
        "timestamp": fox.stamp(ns),
        "frame_id": fox.HEAD,
        "width": width,
        "height": height,
        "encoding": "16UC1",
        "step": width * 2,
        "data": base64.b64encode(z16.tobytes()).decode("ascii"),
    }


def _calibration(ns: int, k: dict[str, Any]) -> dict[str, Any]:
    return {
        "timestamp": fox.stamp(ns),
        "frame_id": fox.HEAD,
        "width": k["width"],
        "height": k["height_px"],
        "distortion_model": "plumb_bob",
        "D": [0.0] * 5,
        "K": [k["fx"], 0.0, k["cx"], 0.0, k["fy"], k["cy"], 0.0, 0.0, 1.0],
        "R": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        "P": [k["fx"], 0.0, k["cx"], 0.0, 0.0, k["fy"], k["cy"], 0.0, 0.0, 0.0, 1.0, 0.0],
    }


def write_mcap(logged: LoggedEpisode, output: Path) -> Path:
    episode = logged.episode
    course = placed_course(episode.course, episode.seed) if episode.backend == "sim" else None
    with output.open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="vlmpc")
        schema_ids = {
            name: writer.register_schema(name, "jsonschema", json.dumps(schema).encode())
            for name, schema in SCHEMAS.items()
        }
        channels = {
            topic: writer.register_channel(topic, "json", schema_ids[schema])
            for topic, schema in TOPICS.items()
            if topic not in LIVE_ONLY
        }
        sequence: dict[str, int] = {}
        for log_time, topic, message in messages(logged, course):
            sequence[topic] = sequence.get(topic, -1) + 1
            writer.add_message(
                channels[topic],
                log_time=log_time,
                data=json.dumps(message).encode(),
                publish_time=log_time,
                sequence=sequence[topic],
            )
        writer.finish()
    return output
