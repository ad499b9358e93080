"""Thresholds of the offline planner, with defaults for a Unitree Go1 and its head camera.

Every number the planner uses to judge a scene or its own progress lives here, so a user with a
different robot or camera can override it (keyword arguments, a dict, or a TOML table) without
touching code. Distances are metres, angles radians, heights above the ground under the robot.
"""

from __future__ import annotations

from typing import Self

from pydantic import Field, model_validator

from planner.offline.decision_settings import DecisionSettings


class OfflineSettings(DecisionSettings):
    """Go1 defaults; each field says what it is for and where the default comes from.

    The thresholds of the deciding stages (the rules, the look-ahead, recovery, search) are
    inherited from `DecisionSettings`; these are the body, camera, perception and map."""

    # --- the robot's body -----------------------------------------------------------------
    robot_width: float = Field(
        default=0.30, gt=0, description="Body width with legs (Go1: 0.28 m); a gap must be wider."
    )
    side_margin: float = Field(
        default=0.04, ge=0, description="Extra room each side of the body when judging a gap."
    )
    robot_length: float = Field(
        default=0.65,
        gt=0,
        description="Nose to tail (Go1: 0.645 m); the body must clear an obstacle.",
    )
    walk_clearance: float = Field(
        default=0.36,
        gt=0,
        description="Anything lower than this blocks walking (trunk top with head and margin).",
    )
    ground_tolerance: float = Field(
        default=0.045,
        gt=0,
        description="Bumps lower than this are walkable ground (the Go1 trot steps over ~5 cm).",
    )
    climbable_height: float = Field(
        default=0.13,
        gt=0,
        description="Tallest obstacle the Climb gait gets over (stair gait: ~12-13 cm).",
    )
    crawl_clearance: float = Field(
        default=0.23,
        gt=0,
        description="Lowest underside the crouched Go1 passes under (crawl head top ~0.225 m).",
    )

    # --- the camera -----------------------------------------------------------------------
    camera_height: float = Field(
        default=0.30,
        gt=0,
        description="Camera height above ground when the observation does not say (Go1 head).",
    )
    camera_hfov: float = Field(
        default=1.21,
        gt=0,
        lt=3.1,
        description="Horizontal field of view when the observation has no intrinsics (D435 RGB).",
    )
    use_depth: bool = Field(
        default=True,
        description="Read the depth image when the camera gives one (false: judge from colour "
        "and progress alone, as with a plain webcam or any RGB-only camera).",
    )
    floor_from_colour: bool = Field(
        default=True,
        description="Without a depth image, judge the floor and what stands on it from colour "
        "(`colour_scene.py`) and plan on the local map; false: walk and judge by progress only "
        "(paper courses, tuning seeds 100-119: 66% against 20%).",
    )
    colour_gap_rows: int = Field(
        default=4,
        ge=1,
        description="Without depth, a floor-coloured gap of up to this many rows (at 240) inside "
        "a run of other colours is part of that run: a face ends only where the floor's colour "
        "comes back for longer (a lit patch on a bush matching the lawn made it look low).",
    )
    colour_min_rows: int = Field(
        default=3,
        ge=1,
        description="Without depth, a run of non-floor colours shorter than this (rows at 240) "
        "is noise, not a face (texture on a lawn or tiles).",
    )
    colour_edge_saturation: int = Field(
        default=80,
        ge=0,
        le=255,
        description="Without depth, a colour run is cut where its hue changes only between "
        "pixels at least this saturated (OpenCV HSV): walls, sky and shade change no hue.",
    )
    colour_edge_grey: int = Field(
        default=30,
        ge=0,
        le=255,
        description="Without depth, a run is also cut between a grey pixel (at most this "
        "saturated) and a tinted one (at least `colour_edge_tint`): a cushion before a wall.",
    )
    colour_edge_tint: int = Field(
        default=50,
        ge=0,
        le=255,
        description="Without depth, how saturated the tinted side of a grey/tinted edge is.",
    )
    colour_edge_hue: int = Field(
        default=20,
        ge=1,
        le=90,
        description="Without depth, a hue change this large (OpenCV units, 40 deg) starts "
        "another colour run: brown dirt below a green hedge; shading within a bush does not.",
    )
    colour_horizon_rows: float = Field(
        default=4.0,
        ge=0,
        description="Without depth, a run ending in another colour at most this many rows "
        "(at 240) above the horizon is of unknown height (a 0.3 m dirt hill's crest is 1-2 "
        "rows below it); ending higher, it is taller than the camera: a wall.",
    )
    colour_seat_rows: int = Field(
        default=16,
        ge=0,
        description="Without depth, a run ending in another hue is still a face when that hue "
        "is a band at most this many rows (at 240) thick with the run's own hue again above it: "
        "a bench seat before a hedge, which goes on behind it (0: off).",
    )
    colour_foliage_columns: int = Field(
        default=42,
        ge=0,
        description="Without depth, a face of foliage's green stands at the nearest place "
        "where a face on its row meets the floor within this many columns (at 320 wide): a "
        "bush's leaves bulge, so at its sides its run meets the ground far behind its front "
        "(0: off).",
    )
    colour_foliage_hues: tuple[int, int] = Field(
        default=(30, 90),
        description="Without depth, the hues (OpenCV 0-179) of foliage: yellow-green to green.",
    )
    colour_climbable_height: float = Field(
        default=0.2,
        gt=0,
        description="Without depth, a face judged from colour no taller than this is climbable: "
        "the top of a deep low obstacle (a 0.5 m cushion, a 0.3 m curb) is seen at its far "
        "edge, so its height is over-estimated (an 11 cm cushion 1.2 m ahead reads 15 cm).",
    )
    colour_learn_distance: float = Field(
        default=0.7,
        gt=0,
        description="Without depth, the strip's colours become floor for the rest of the "
        "episode once a walk carries the body this far over it (a lawn beyond a curb or a dirt "
        "hill whose colour the strip no longer has).",
    )
    max_range: float = Field(
        default=4.0, gt=0, description="Depth beyond this (or invalid) is ignored as no return."
    )
    depth_stride: int = Field(
        default=2, ge=1, le=8, description="Use every n-th depth pixel in each direction (speed)."
    )
    cell_size: float = Field(default=0.05, gt=0, description="Top-down grid cell edge.")
    min_points_per_cell: int = Field(
        default=2, ge=1, description="Depth points a grid cell needs before it counts (noise)."
    )

    # --- what to do about what is seen ----------------------------------------------------
    act_distance: float = Field(
        default=1.2,
        gt=0,
        description="An obstacle nearer than this is dealt with now (climb, crawl or go around).",
    )
    obstacle_depth: float = Field(
        default=0.5,
        gt=0,
        description="How far past its front edge an obstacle is judged as one piece.",
    )
    dead_end_depth: float = Field(
        default=1.4,
        gt=0,
        description="Something too low to crawl under this far past an overhang's front, seen "
        "through the gap, makes the space under it a dead end (a couch with a closed back).",
    )
    scan_half_angle: float = Field(
        default=0.6,
        gt=0,
        description="Headings scanned each side of straight ahead for a free path.",
    )
    scan_headings: int = Field(default=13, ge=3, description="Number of headings scanned (odd).")
    heading_tolerance: float = Field(
        default=0.4,
        gt=0,
        description="Off the start heading by more than this: turn back when free.",
    )

    # --- the red goal ---------------------------------------------------------------------
    goal_hue_low: int = Field(
        default=8, ge=0, le=180, description="Red hue wraps: hue <= this (OpenCV scale 0-180)..."
    )
    goal_hue_high: int = Field(default=172, ge=0, le=180, description="...or hue >= this.")
    goal_min_saturation: int = Field(default=130, ge=0, le=255, description="HSV S lower bound.")
    goal_min_value: int = Field(default=70, ge=0, le=255, description="HSV V lower bound.")
    goal_min_pixels: int = Field(
        default=12, ge=1, description="Fewest red pixels (at 320x240) that count as the toy."
    )
    goal_max_height: float = Field(
        default=0.15,
        gt=0,
        description="With depth, red pixels higher than this above the floor are not the toy "
        "(it lies on the floor, 6 cm tall; a red seat or cushion is higher).",
    )
    goal_bearing_tolerance: float = Field(
        default=0.4,
        gt=0,
        description="Toy within this bearing of straight ahead: walk toward it (over half a "
        "Small turn, 0.75 rad, or turning toward it would overshoot back and forth).",
    )

    # --- noticing being stuck -------------------------------------------------------------
    min_progress_distance: float = Field(
        default=0.12,
        gt=0,
        description="A forward skill that moved less than this made no progress.",
    )
    min_progress_turn: float = Field(
        default=0.2, gt=0, description="A turn that rotated less than this made no progress."
    )
    image_change_threshold: float = Field(
        default=0.015,
        gt=0,
        description="Mean absolute grey change (0-1) below which the view counts as unchanged.",
    )
    stuck_steps_before_backoff: int = Field(
        default=2, ge=1, description="Non-progress steps in a row before backing off."
    )
    place_radius: float = Field(
        default=0.5,
        gt=0,
        description="Failures remembered within this distance count as the same place.",
    )

    # --- the local map (odometry frame) ------------------------------------------------------
    use_local_map: bool = Field(
        default=True,
        description="Plan on a map accumulated from past depth frames and odometry (else judge "
        "each frame alone, the corridor rules).",
    )
    camera_forward: float = Field(
        default=0.265, description="Camera ahead of the body centre the pose refers to (Go1 head)."
    )
    map_cell: float = Field(default=0.1, gt=0, description="Local map planning cell edge.")
    map_subcells: int = Field(
        default=2,
        ge=1,
        le=4,
        description="The map is stored this many times finer than a planning cell, so walls "
        "are grown by half the body to a few centimetres: 10 cm cells alone closed 0.5 m gaps.",
    )
    map_cells: int = Field(
        default=240, ge=32, description="Local map side in cells, centred on the first pose."
    )
    map_range: float = Field(
        default=3.5, gt=0, description="Depth cells farther than this are not put in the map."
    )
    plan_window: int = Field(
        default=80,
        ge=16,
        description="Side (cells) of the window around the robot the path costs are computed in; "
        "its border stands for everything beyond (cost: straight-line estimate). Half of it holds "
        "the longest move tried (Climb Small, 3.6 m, plus half the body): at 64 a climb was cut "
        "at the window's edge and believed to stop 0.7 m short.",
    )
    crawl_cost: float = Field(
        default=2.0, ge=1, description="Crawling a metre costs this many walked metres (slower)."
    )
    climb_cost: float = Field(
        default=3.0,
        ge=1,
        description="Crossing a climbable cell costs this many walked cells: a climb is a fixed "
        "3.6 m move, so a path that still has a step to cross is dearer than its length (1.5 "
        "made walking up to a log before climbing it look cheap).",
    )
    unknown_cost: float = Field(
        default=1.1, ge=1, description="Unseen cells are assumed passable at this cost."
    )
    near_obstacle_cost: float = Field(
        default=1.0,
        ge=0,
        description="Extra cost of a cell within `near_obstacle_distance` of a blocking one "
        "(keeps paths off walls, where the body scrapes).",
    )
    near_obstacle_distance: float = Field(default=0.3, gt=0, description="See near_obstacle_cost.")
    lateral_cost: float = Field(
        default=0.5,
        ge=0,
        description="Without the toy in memory, each metre off the start line costs this much "
        "(the toy lies ahead in the starting direction; 0.3 let a climb from the side of the way "
        "end at the far wall with the toy out of view).",
    )
    goal_radius: float = Field(
        default=0.35,
        gt=0,
        description="The head this close to the toy reaches it (the task's radius, with margin).",
    )
    goal_reach_slack: float = Field(
        default=0.6,
        ge=0,
        description="Something this little in front of the toy (leaves round it) does not stop "
        "the robot walking to it: the head gets within reach first.",
    )

    @model_validator(mode="after")
    def _ordered_heights(self) -> Self:
        if not self.ground_tolerance < self.climbable_height < self.walk_clearance:
            raise ValueError("need ground_tolerance < climbable_height < walk_clearance")
        if not self.climbable_height <= self.crawl_clearance < self.walk_clearance:
            raise ValueError("need climbable_height <= crawl_clearance < walk_clearance")
        return self

    @property
    def corridor_half_width(self) -> float:
        """Half the width a path must have for the body to pass."""
        return self.robot_width / 2 + self.side_margin
