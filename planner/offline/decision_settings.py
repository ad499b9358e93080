"""Thresholds of the offline planner's deciding stages: the corridor rules, the look-ahead on
the local map, loops without motion, sub-goal commitment and the search for the toy.

`OfflineSettings` (settings.py) inherits these, so they are set like any other field.
Distances are metres, angles radians, durations seconds.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class DecisionSettings(BaseModel):
    """Go1 defaults for deciding what to do about what is seen."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    # --- the corridor rules (strategy.py) ---------------------------------------------------
    goal_memory_steps: int = Field(
        default=8,
        ge=0,
        description="Steps after the last sighting during which the toy's direction stays the "
        "target of the corridor rules.",
    )
    wall_margin: float = Field(
        default=0.35,
        ge=0,
        description="Room kept between the nose and a wall when walking up to it (turning "
        "needs it).",
    )
    climb_distance: float = Field(
        default=2.0,
        gt=0,
        description="A climbable obstacle nearer than this is climbed now (Climb carries the "
        "robot 3.6 m).",
    )
    overhang_depth: float = Field(
        default=0.9,
        gt=0,
        description="Assumed depth of an overhang whose far end the camera cannot see.",
    )
    passable_distance: float = Field(
        default=1.0,
        gt=0,
        description="A heading free this far counts as a way around (a Small walk gets most of "
        "the way).",
    )
    sidestep_distance: float = Field(
        default=0.8,
        gt=0,
        description="On a detour, walk toward a wall this far away to move sideways past the "
        "obstacle.",
    )
    dead_end_distance: float = Field(
        default=0.45,
        gt=0,
        description="A wall this close while still under an overhang makes it a dead end.",
    )
    look_back_after: float = Field(
        default=0.8,
        ge=0,
        description="Forward distance to cover after turning away before turning back to look.",
    )
    pursuit_distance: float = Field(
        default=1.5,
        gt=0,
        description="Rejoin the start line this far ahead (pure pursuit)...",
    )
    max_cut_back: float = Field(
        default=1.0, gt=0, description="...cutting back toward it at most this much (rad)."
    )
    max_detour: float = Field(
        default=1.9,
        gt=0,
        description="Turning further than this (rad) from the way forward means this side of "
        "the obstacle is not working.",
    )

    # --- loops without motion (recovery.py) and sub-goal commitment -------------------------
    loop_steps: int = Field(
        default=5,
        ge=2,
        description="Decisions over which the body staying put counts as a loop without motion.",
    )
    loop_distance: float = Field(
        default=0.3,
        gt=0,
        description="The body within this of where it is over `loop_steps` decisions: a loop.",
    )
    bump_cost: float = Field(
        default=3.0,
        ge=0,
        description="Seconds a move cut short by a wall's margin costs on top (a skill has a "
        "fixed length: it runs on until the nose meets the wall, the camera blind, and backing "
        "off takes a Backward step; 1.5 s was too little on generated tuning courses).",
    )
    commit_slack: float = Field(
        default=4.0,
        ge=0,
        description="After a turn chosen for the move that follows it, that move is taken unless "
        "the best option now scores this many seconds better (turning to and fro on the spot "
        "as each new view changes the best plan gets nowhere).",
    )
    commit_goal_shift: float = Field(
        default=0.5,
        gt=0,
        description="A commitment is dropped when the toy was first seen since the turn, or its "
        "believed place moved this far (m): the turn was chosen for another target.",
    )

    # --- where the toy can be (search.py) -----------------------------------------------------
    search_far: float = Field(
        default=3.0,
        gt=0,
        description="No mapped obstacle within this of the body: it has left the course, so "
        "search for the toy near what was seen instead of walking on.",
    )
    search_depth: float = Field(
        default=10.0,
        gt=0,
        description="This far along the start direction without the toy: search (a course is "
        "a few metres long).",
    )
    search_near: float = Field(
        default=2.0,
        gt=0,
        description="The toy is looked for within this of mapped obstacles (it is on the course).",
    )
    search_range: float = Field(
        default=3.0,
        gt=0,
        description="Floor seen nearer than this counts as looked at: the toy would have been "
        "seen there.",
    )

    # --- the corridor rules' distances and margins (strategy.py, corridor.py) ---------------
    close_range: float = Field(
        default=1.0,
        gt=0,
        description="An obstacle nearer than this is what the body is dealing with now: what "
        "stopped a walk, an overhang still over it; free ground shorter than this is no way.",
    )
    crawled_under: float = Field(
        default=0.05,
        ge=0,
        description="Crawled further than this since standing: the body is under an overhang.",
    )
    crawl_on: float = Field(
        default=0.3,
        gt=0,
        description="Still under an overhang after a crawl: crawl at least this much further.",
    )
    walk_room: float = Field(
        default=0.3,
        ge=0,
        description="A Medium walk needs this much free floor beyond its length (else Small).",
    )
    reach_margin: float = Field(
        default=0.3,
        ge=0,
        description="Free ground ending this short of the toy still reaches it (the head's reach).",
    )
    goal_view_margin: float = Field(
        default=0.1,
        ge=0,
        description="The toy's bearing this far outside the scanned headings still counts as "
        "judged (its corridor is read).",
    )
    target_view_margin: float = Field(
        default=0.2,
        ge=0,
        description="The way forward this far outside the scanned headings is still judged "
        "before turning back to it.",
    )
    other_side_cost: float = Field(
        default=0.5,
        ge=0,
        description="Going round an obstacle, a heading on the other side costs this much (rad) "
        "more: keep to the side taken.",
    )
    sidestep_angle: float = Field(
        default=0.9,
        gt=0,
        description="Sidestep toward a wall (`sidestep_distance`) only this far (rad) or more "
        "off the way forward.",
    )

    # --- the look-ahead on the local map (navigate.py, rollout.py) -------------------------
    path_pace: float = Field(
        default=0.4,
        gt=0,
        description="Walking pace (m/s) that turns path metres into seconds: the slowest walk, "
        "so walking on is never scored a loss.",
    )
    move_sample: float = Field(
        default=0.05, gt=0, description="Sample spacing along a move run on the map."
    )
    wall_exit: float = Field(
        default=0.25,
        ge=0,
        description="A move may go this far inside a wall's margin at its start (the body is "
        "standing in it) before the margin stops it.",
    )
    reversal_cost: float = Field(
        default=1.5,
        ge=0,
        description="Extra seconds for turning straight back the other way (it just looked there).",
    )
    min_move: float = Field(
        default=0.15,
        gt=0,
        description="A move the map says ends sooner than this would not be progress: not offered.",
    )
    boxed_in: float = Field(
        default=0.3,
        gt=0,
        description="Backward is offered only when no other option moves the body this far "
        "(boxed in, or under a dead end).",
    )
    felt_ahead: float = Field(
        default=0.45,
        gt=0,
        description="A forward skill that made no progress felt something this far ahead of the "
        "body centre (it goes on the map there)...",
    )
    felt_radius: float = Field(default=0.15, gt=0, description="...in a disc this wide.")
    turn_look: float = Field(
        default=0.4,
        gt=0,
        description="Radius of the ring round a move's end the path's direction is read from "
        "(the turning still needed there).",
    )
    turn_tie: float = Field(
        default=0.05,
        ge=0,
        description="Ring values this close (m) to the cheapest are ties: the one nearest "
        "straight on is taken.",
    )
    turn_free: float = Field(
        default=0.25,
        ge=0,
        description="A path this far (rad) off the heading needs no turn (walking corrects it).",
    )
