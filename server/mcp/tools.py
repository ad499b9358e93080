"""The MCP tools: one set, served over stdio (`vlmpc mcp`) and streamable HTTP (`/mcp`).

Each tool is one REST call (or a few) to the service through `ServiceClient`, so an agent goes
through exactly what the dashboard goes through: the same validation, pre-flight, runner,
limits, health guard and stop. Tools are atomic: each returns a clear result or a clear
refusal (`is_error`), never a timed stream. A command that is accepted but changes nothing
(stopping an episode that had already ended) says so in its result.
"""

from __future__ import annotations

import asyncio
from datetime import UTC, datetime
from typing import Any, Literal

from mcp.server.mcpserver import Image, MCPServer
from mcp.server.mcpserver.exceptions import ToolError
from mcp_types import ToolAnnotations

from server.mcp.client import ServiceClient
from server.mcp.frames import fit_jpeg_async

INSTRUCTIONS = """vlmpc drives a legged robot (MuJoCo sim, a Go1 emulator or a real Unitree Go1)
through obstacle courses to a goal, one skill (Walk, Crawl, Climb, Left, Right, Backward) at a
time. Start with list_courses and robot_health; start_episode returns an episode id; follow it
with get_episode and get_frame. stop_episode and estop always work and leave the robot still.
With override=true the planner proposes each skill and you approve, replace or skip it with
decide: nothing moves until you do."""
TERMINAL = frozenset({"succeeded", "timed_out", "stopped", "failed", "interrupted"})
REASONING_CHARS = 600
READ = ToolAnnotations(read_only_hint=True, open_world_hint=False)
MOVES = ToolAnnotations(read_only_hint=False, destructive_hint=True, open_world_hint=True)
STOPS = ToolAnnotations(
    read_only_hint=False, destructive_hint=False, idempotent_hint=True, open_world_hint=True
)

Action = Literal["approve", "replace", "skip"]
SkillName = Literal["Walk", "Crawl", "Climb", "Left", "Right", "Backward"]
MagnitudeName = Literal["Small", "Medium", "Large"]


def build_server(service: ServiceClient) -> MCPServer[Any]:
    """An MCP server whose tools call the service through `service`."""
    server: MCPServer[Any] = MCPServer(
        name="vlmpc", instructions=INSTRUCTIONS, version="0.1.0", log_level=None
    )

    @server.tool(annotations=READ)
    async def list_courses() -> dict[str, Any]:
        """List the courses (with their backend: sim, emulator) and the planner methods that
        start_episode accepts. Reads only; does nothing to any robot."""
        courses = await service.get_json("/api/courses")
        methods = await service.get_json("/api/methods")
        return {
            "courses": [
                {k: c.get(k) for k in ("name", "backend", "title", "description")} for c in courses
            ],
            "methods": [
                {k: m.get(k) for k in ("name", "uses_model", "description", "default")}
                for m in methods
            ],
        }

    @server.tool(annotations=READ)
    async def robot_health(method: str | None = None) -> list[dict[str, Any]]:
        """Every robot backend's health checks (link, e-stop, battery, level, camera, depth;
        ok, warn, fail or unknown) and its blockers: what a start would be refused for now.
        `method` judges the depth check for that planner method. Reads only: an idle robot
        is not connected to or moved."""
        reports = await service.get_json("/api/robots", method=method)
        return [
            {
                "backend": r["name"],
                "physical": r["physical"],
                "available": r["available"],
                "status": r["status"],
                "ready": r["ready"],
                "blockers": r["blockers"],
                "checks": r["checks"],
                "episode_id": r.get("episode_id"),
            }
            for r in reports
        ]

    @server.tool(annotations=MOVES)
    async def start_episode(
        course: str | None = None,
        backend: str | None = None,
        method: str | None = None,
        model: str | None = None,
        budget_s: float | None = None,
        seed: int | None = None,
        override: bool = False,
        realtime: bool = True,
        success: Literal["detector", "referee", "operator"] | None = None,
        location: str | None = None,
        task: str | None = None,
        max_tokens: int | None = None,
        max_cost_usd: float | None = None,
    ) -> dict[str, Any]:
        """Start an episode: the robot on `backend` (default sim) starts moving through
        `course` on its own, one skill at a time chosen by `method` (default: the service's;
        `model` for VLM methods), until it reaches the goal, spends `budget_s` seconds of
        skills, or is stopped. A physical robot must pass its pre-flight checks first (a
        refusal names each failed check; nothing moves). With override=true the robot moves
        only when you approve each proposed skill with decide. A real robot takes a
        `location` instead of a course; `task` names the goal object; `max_tokens` and
        `max_cost_usd` cap the model's use (the episode ends, robot still, before crossing
        them). Returns the new episode's id; follow it with get_episode."""
        body = {
            "course": course,
            "backend": backend,
            "method": method,
            "model": model,
            "budget_s": budget_s,
            "seed": seed,
            "override": override,
            "realtime": realtime,
            "success": success,
            "location": location,
            "task": task,
            "max_tokens": max_tokens,
            "max_cost_usd": max_cost_usd,
        }
        created = await service.post_json(
            "/api/episodes", {k: v for k, v in body.items() if v is not None}
        )
        return {
            "id": created["id"],
            "state": created["state"],
            "backend": created["backend"],
            "course": created["course"],
            "method": created["method"],
            "model": created["model"],
            "seed": created["seed"],
            "budget_s": created["budget_s"],
            "override": created["override"],
        }

    @server.tool(annotations=READ)
    async def get_episode(episode_id: str, last_steps: int = 5) -> dict[str, Any]:
        """An episode's state (created, running, paused, succeeded, timed_out, stopped,
        failed, interrupted), its totals (steps, skill seconds against the budget, tokens),
        the step in flight, the proposal awaiting your decision in override mode, and the
        last `last_steps` steps' skills, outcomes and reasoning. Reads only."""
        detail = await service.get_json(f"/api/episodes/{episode_id}")
        return episode_summary(detail, max(0, min(last_steps, 50)))

    @server.tool(annotations=READ, structured_output=False)
    async def get_frame(episode_id: str, step: int | Literal["latest"] = "latest") -> list[Any]:
        """The camera frame (JPEG) the planner saw at `step` (from 0), or at the latest
        recorded step. Reads only."""
        if step == "latest":
            detail = await service.get_json(f"/api/episodes/{episode_id}", since=-1)
            framed = [s for s in detail["steps"] if s.get("frame_url")]
            if not framed:
                raise ToolError(f"episode {episode_id} has no recorded frame yet")
            index = int(framed[-1]["index"])
        else:
            index = int(step)
        data = await service.get_bytes(f"/api/episodes/{episode_id}/steps/{index}/frame")
        try:
            jpeg = await fit_jpeg_async(data)
        except ValueError as exc:
            raise ToolError(f"frame of step {index}: {exc}") from exc
        return [Image(data=jpeg, format="jpeg"), f"episode {episode_id}, step {index}"]

    @server.tool(annotations=STOPS)
    async def stop_episode(episode_id: str) -> dict[str, Any]:
        """Stop an episode: the robot stands still at once (also mid-skill or while the
        model thinks) and the episode ends as stopped. Safe to repeat; an episode that had
        already ended is left as it was, and the result says so."""
        after, sent = await service.post_timed(f"/api/episodes/{episode_id}/stop")
        return control_result(after, sent, "stop")

    @server.tool(annotations=STOPS)
    async def estop(episode_id: str | None = None) -> dict[str, Any]:
        """Emergency stop: on a real Go1 the motors go to damping (the robot sinks down), in
        the sim the robot stops. With `episode_id`, that episode; without, every episode
        running in the service, then a stop of all as a backstop. Never refused for
        anything but a missing token; safe to repeat."""
        if episode_id is not None:
            after, sent = await service.post_timed(f"/api/episodes/{episode_id}/estop")
            return control_result(after, sent, "estop")
        listed = await service.get_json("/api/episodes", limit=500)  # no steps: one query
        live = [e["id"] for e in listed["episodes"] if e.get("live")]
        answers = await asyncio.gather(
            *(service.post_json(f"/api/episodes/{i}/estop") for i in live), return_exceptions=True
        )
        backstop = await service.post_json("/api/stop-all")  # whatever started meanwhile
        estopped = [
            {"id": i, "state": a["state"]} if isinstance(a, dict) else {"id": i, "error": str(a)}
            for i, a in zip(live, answers, strict=True)
        ]
        return {
            "estopped": estopped,
            "also_stopped": [e["id"] for e in backstop["stopped"] if e["id"] not in live],
            "changed_anything": bool(live or backstop["stopped"]),
        }

    @server.tool(annotations=MOVES)
    async def decide(
        episode_id: str,
        action: Action,
        skill: SkillName | None = None,
        magnitude: MagnitudeName | None = None,
    ) -> dict[str, Any]:
        """Override mode: answer the skill the planner proposed (get_episode shows it under
        `pending`). approve: the robot executes the proposal; replace: it executes `skill` at
        `magnitude` instead; skip: it does not move this step. The skill runs through the
        same limits, budget, health guard and stop as any other. Refused when no proposal
        is waiting."""
        body: dict[str, Any] = {"action": action}
        if skill is not None:
            body["skill"] = skill
        if magnitude is not None:
            body["magnitude"] = magnitude
        detail = await service.get_json(f"/api/episodes/{episode_id}", since=10**6)
        if detail.get("pending") is None:
            state = detail["state"]
            why = "it has ended" if state in TERMINAL else "no proposal is waiting"
            raise ToolError(
                f"refused: episode {episode_id} is {state} and {why}"
                + ("" if detail.get("override") else " (override mode is off)")
                + "; nothing was done to the robot"
            )
        proposed = detail["pending"]
        after = await service.post_json(f"/api/episodes/{episode_id}/decision", body)
        return {
            "id": episode_id,
            "step": proposed["step"],
            "proposed": f"{proposed['skill']} {proposed['magnitude']}",
            "action": action,
            "executing": _chosen(action, proposed, skill, magnitude),
            "state": after["state"],
        }

    return server


def _chosen(
    action: str, proposed: dict[str, Any], skill: str | None, magnitude: str | None
) -> str | None:
    if action == "skip":
        return None
    if action == "approve":
        return f"{proposed['skill']} {proposed['magnitude']}"
    return f"{skill or proposed['skill']} {magnitude or proposed['magnitude']}"


def control_result(
    after: dict[str, Any], sent: tuple[datetime, datetime] | None, what: str
) -> dict[str, Any]:
    """What a stop did, told from the episode after it (the stop goes first: no read delays
    it). Ended otherwise, or stopped before the request reached the service (`sent`, by the
    service's clock), it changed nothing; when the end and the request are too close to tell
    apart (a remote service's clock is known to the second), `changed_anything` is None."""
    state = after["state"]
    result: dict[str, Any] = {"id": after["id"], "state": state}
    ended = _utc(after.get("ended_at"))
    if state != "stopped":
        why = f"had already ended ({state})" if state in TERMINAL else f"is {state}, not running"
        result.update(changed_anything=False, note=f"the episode {why}; the {what} changed nothing")
    elif ended is not None and sent is not None and ended < sent[0]:
        when = ended.isoformat(timespec="milliseconds")
        note = f"the episode was already stopped at {when}; the {what} changed nothing"
        result.update(changed_anything=False, note=note)
    elif ended is not None and sent is not None and ended >= sent[1]:
        result["changed_anything"] = True
    else:
        note = "the episode ended within a second of this request: this or an earlier stop"
        result.update(changed_anything=None, note=note)
    return result


def _utc(text: str | None) -> datetime | None:
    if not text:
        return None
    moment = datetime.fromisoformat(text)
    return moment if moment.tzinfo is not None else moment.replace(tzinfo=UTC)


def episode_summary(detail: dict[str, Any], last_steps: int) -> dict[str, Any]:
    """The fields an agent follows an episode by, and its last steps in short."""
    steps = detail["steps"][-last_steps:] if last_steps else []
    current = detail.get("current")
    return {
        "id": detail["id"],
        "state": detail["state"],
        "ended": detail["state"] in TERMINAL,
        "success": detail["success"],
        "end_reason": detail["end_reason"],
        "backend": detail["backend"],
        "course": detail["course"],
        "method": detail["method"],
        "model": detail["model"],
        "override": detail["override"],
        "pending": detail.get("pending"),
        "totals": {
            "steps": detail["step_count"],
            "skill_seconds": detail["skill_seconds"],
            "budget_s": detail["budget_s"],
            "budget_left_s": max(0.0, detail["budget_s"] - detail["skill_seconds"]),
            "wall_seconds": detail["wall_seconds"],
            "model_seconds": detail["model_seconds"],
            "prompt_tokens": detail["prompt_tokens"],
            "completion_tokens": detail["completion_tokens"],
        },
        "current": None
        if current is None
        else {
            "step": current["step"],
            "phase": current["phase"],
            "skill": (current.get("skill") or {}).get("skill"),
        },
        "last_steps": [
            {
                "step": s["index"],
                "skill": s["skill"],
                "magnitude": s["magnitude"],
                "source": s["source"],
                "progress": s["progress"],
                "moved": s["moved"],
                "stopped": s["stopped"],
                "goal_reached": s["goal_reached"],
                "skill_seconds": s["skill_seconds"],
                "error": s["error"],
                "reasoning": _short(s["reasoning"]),
                "has_frame": s.get("frame_url") is not None,
            }
            for s in steps
        ],
    }


def _short(text: str) -> str:
    return text if len(text) <= REASONING_CHARS else text[: REASONING_CHARS - 1] + "…"
