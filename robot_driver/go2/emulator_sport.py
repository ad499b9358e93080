"""The emulated Go2's sport service: what each sport request does to the robot, and its reply.

Pure logic (no DDS, no clock of its own): `SportService.handle(request, now)` returns the reply
the robot would send, or None for a no-reply request (Move), and `command(now)` gives the body
command the motion model follows at that moment, in the emulated body's vocabulary (the Go1
emulator's `HighCmd`, whose motion model and course world the Go2 emulator shares).

Replies follow Unitree's RPC server (`unitree_sdk2py/rpc/server.py`): the request's identity
echoed, code 0 for a call served, 3203 (`RPC_ERR_SERVER_API_NOT_IMPL`, "not registered") for an
api id the service has no handler for, 3204 for a parameter that is not the JSON object the
call takes; api id 1 answers with the API version. A request flagged no-reply gets none.

Move is what the robot holds for about 1 s (`MOVE_HOLD_S`): the body follows the newest Move's
(vx, vy, vyaw) and stops by itself when no Move came for that long, or at once on StopMove,
Damp, StandDown, BalanceStand or a new posture. Move is clamped to the ranges Unitree documents
(vx -2.5..3.8 m/s, vy -1..1 m/s, vyaw -4..4 rad/s), each clamp logged, and ignored while the
robot lies down or is damped, as the robot ignores it. What the emulator does not emulate
(flips, dances, poses, the seconds after StandUp in which a real Go2 may ignore Move) is in
docs/go2.md.
"""

from __future__ import annotations

import collections
import enum
import json
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from robot_driver.go1.codec import HighCmd, Mode
from robot_driver.go2.idl import (
    API_ID_INTERNAL_API_VERSION,
    SPORT_API_VERSION,
    Request_,
    Response_,
    RpcCode,
    SportApi,
    response,
)

log = logging.getLogger(__name__)

#: How long the robot keeps walking on the newest Move (Unitree: about 1 s).
MOVE_HOLD_S = 1.0
#: Move's ranges (Unitree's sport-service documentation): (min, max) of vx, vy, vyaw.
MOVE_LIMITS = {"x": (-2.5, 3.8), "y": (-1.0, 1.0), "z": (-4.0, 4.0)}
#: Requests kept for inspection (20 s of Move at 50 Hz).
HISTORY = 1000


class SportMode(enum.IntEnum):
    """`SportModeState_.mode` as the Go2 reports it (Unitree's sport-service documentation)."""

    IDLE = 0
    BALANCE_STAND = 1
    POSE = 2
    LOCOMOTION = 3
    LIE_DOWN = 5
    JOINT_LOCK = 6
    DAMPING = 7
    RECOVERY_STAND = 8
    SIT = 10


class Gait(enum.IntEnum):
    """`SportModeState_.gait_type`: 0 idle, 1 trot, 2 trot running, 3 forward climbing, ..."""

    IDLE = 0
    TROT = 1
    TROT_RUN = 2
    CLIMB_STAIRS = 3
    STATIC_WALK = 4
    ECONOMIC = 5


#: Modes in which Move walks the body (from a stand it switches to locomotion).
MOVABLE = frozenset(
    {
        SportMode.IDLE,
        SportMode.BALANCE_STAND,
        SportMode.LOCOMOTION,
        SportMode.JOINT_LOCK,
        SportMode.RECOVERY_STAND,
    }
)
#: Modes in which the body is down (Move is ignored).
DOWN = frozenset({SportMode.LIE_DOWN, SportMode.DAMPING, SportMode.SIT})


@dataclass(frozen=True, slots=True)
class Handled:
    """One request as the service saw it (kept for tests and the emulator's report)."""

    at: float
    api_id: int
    parameter: str
    code: int
    noreply: bool


@dataclass
class SportService:
    """The sport service's state: mode, gait, the held Move and the settings calls change."""

    mode: SportMode = SportMode.BALANCE_STAND
    gait: Gait = Gait.TROT
    #: the newest Move (vx, vy, vyaw), after clamping, and when it arrived
    move: tuple[float, float, float] = (0.0, 0.0, 0.0)
    move_at: float | None = None
    speed_level: int = 0
    euler: tuple[float, float, float] = (0.0, 0.0, 0.0)
    joystick: bool = True
    free_avoid: bool = False
    classic_walk: bool = False
    auto_recovery: bool = True
    clamps: int = 0
    ignored_moves: int = 0
    #: the latest requests handled, oldest first
    handled: collections.deque[Handled] = field(
        default_factory=lambda: collections.deque(maxlen=HISTORY)
    )

    # requests ----------------------------------------------------------------------------------
    def handle(self, request: Request_, now: float) -> Response_ | None:
        """Serve `request`; the reply (None when the request asked for none)."""
        api_id = int(request.header.identity.api_id)
        code, data = self._serve(api_id, request.parameter, now)
        noreply = bool(request.header.policy.noreply)
        self.handled.append(Handled(now, api_id, request.parameter, code, noreply))
        if noreply:
            return None
        return response(request, code, data if code == RpcCode.OK else "")

    def _serve(self, api_id: int, parameter: str, now: float) -> tuple[int, str]:
        if api_id == API_ID_INTERNAL_API_VERSION:
            return RpcCode.OK, SPORT_API_VERSION
        try:
            api = SportApi(api_id)
        except ValueError:
            return RpcCode.SERVER_API_NOT_IMPL, ""
        handler = _HANDLERS.get(api)
        if handler is None:
            return RpcCode.SERVER_API_NOT_IMPL, ""
        try:
            args = json.loads(parameter) if parameter else {}
        except json.JSONDecodeError:
            return RpcCode.SERVER_API_PARAMETER, ""
        if not isinstance(args, dict):
            return RpcCode.SERVER_API_PARAMETER, ""
        try:
            data = handler(self, args, now)
        except (KeyError, TypeError, ValueError):
            return RpcCode.SERVER_API_PARAMETER, ""
        return RpcCode.OK, data

    # what the body does ------------------------------------------------------------------------
    def moving(self, now: float) -> bool:
        """A Move is held: it arrived less than MOVE_HOLD_S ago and nothing stopped it."""
        return self.move_at is not None and now - self.move_at <= MOVE_HOLD_S

    def command(self, now: float) -> HighCmd:
        """The body command for the motion model now (the held Move, or standing, or down)."""
        if self.mode in DOWN:
            return HighCmd(mode=Mode.DAMPING if self.mode is SportMode.DAMPING else Mode.STAND_DOWN)
        if self.mode is SportMode.LOCOMOTION and self.moving(now):
            vx, vy, vyaw = self.move
            return HighCmd(mode=Mode.WALK, gait_type=1, velocity=(vx, vy), yaw_speed=vyaw)
        return HighCmd(mode=Mode.WALK if self.mode is SportMode.LOCOMOTION else Mode.IDLE)

    def reported_mode(self, now: float) -> SportMode:
        """`SportModeState_.mode`: locomotion while a Move is held, else the posture's mode."""
        if self.mode is SportMode.LOCOMOTION and not self.moving(now):
            return SportMode.BALANCE_STAND
        return self.mode

    def reported_gait(self, now: float) -> int:
        return int(self.gait) if self.reported_mode(now) is SportMode.LOCOMOTION else Gait.IDLE

    # the calls ---------------------------------------------------------------------------------
    def stop(self) -> None:
        self.move, self.move_at = (0.0, 0.0, 0.0), None

    def posture(self, api: SportApi, mode: SportMode) -> str:
        self.stop()
        self.mode = mode
        log.debug("go2 emulator: %s -> mode %s", api.name, mode.name)
        return ""

    def take_move(self, args: dict[str, Any], now: float) -> str:
        wanted = tuple(float(args[k]) for k in ("x", "y", "z"))
        if self.mode not in MOVABLE:
            self.ignored_moves += 1
            return ""
        clamped = []
        for key, value in zip(("x", "y", "z"), wanted, strict=True):
            low, high = MOVE_LIMITS[key]
            kept = min(high, max(low, value))
            if kept != value:
                self.clamps += 1
                log.warning("go2 emulator: Move %s %.3f clamped to %.3f", key, value, kept)
            clamped.append(kept)
        self.move = (clamped[0], clamped[1], clamped[2])
        # A zero Move is a stop the client streams: the body stands, the mode stays walking.
        self.move_at = now
        self.mode = SportMode.LOCOMOTION
        return ""


def _flag(args: dict[str, Any]) -> bool:
    value = args["data"]
    if not isinstance(value, bool):
        raise TypeError("data must be a bool")
    return value


def _speed_level(service: SportService, args: dict[str, Any]) -> str:
    level = args["data"]
    if not isinstance(level, int) or not -1 <= level <= 1:
        raise ValueError("speed level must be -1, 0 or 1")
    service.speed_level = level
    return ""


def _euler(service: SportService, args: dict[str, Any]) -> str:
    service.euler = (float(args["x"]), float(args["y"]), float(args["z"]))
    return ""


def _set(service: SportService, name: str, value: Any) -> str:
    setattr(service, name, value)
    return ""


def _gait(service: SportService, gait: Gait) -> str:
    service.gait = gait
    return ""


Handler = Callable[[SportService, dict[str, Any], float], str]

_HANDLERS: dict[SportApi, Handler] = {
    SportApi.DAMP: lambda s, a, t: s.posture(SportApi.DAMP, SportMode.DAMPING),
    SportApi.BALANCE_STAND: lambda s, a, t: s.posture(
        SportApi.BALANCE_STAND, SportMode.BALANCE_STAND
    ),
    SportApi.STOP_MOVE: lambda s, a, t: s.posture(SportApi.STOP_MOVE, SportMode.BALANCE_STAND),
    SportApi.STAND_UP: lambda s, a, t: s.posture(SportApi.STAND_UP, SportMode.JOINT_LOCK),
    SportApi.STAND_DOWN: lambda s, a, t: s.posture(SportApi.STAND_DOWN, SportMode.LIE_DOWN),
    SportApi.RECOVERY_STAND: lambda s, a, t: s.posture(
        SportApi.RECOVERY_STAND, SportMode.BALANCE_STAND
    ),
    SportApi.SIT: lambda s, a, t: s.posture(SportApi.SIT, SportMode.SIT),
    SportApi.RISE_SIT: lambda s, a, t: s.posture(SportApi.RISE_SIT, SportMode.BALANCE_STAND),
    SportApi.MOVE: lambda s, a, t: s.take_move(a, t),
    SportApi.EULER: lambda s, a, t: _euler(s, a),
    SportApi.SPEED_LEVEL: lambda s, a, t: _speed_level(s, a),
    SportApi.SWITCH_JOYSTICK: lambda s, a, t: _set(s, "joystick", _flag(a)),
    SportApi.FREE_AVOID: lambda s, a, t: _set(s, "free_avoid", _flag(a)),
    SportApi.CLASSIC_WALK: lambda s, a, t: _set(s, "classic_walk", _flag(a)),
    SportApi.AUTO_RECOVERY_SET: lambda s, a, t: _set(s, "auto_recovery", _flag(a)),
    SportApi.AUTO_RECOVERY_GET: lambda s, a, t: json.dumps({"data": s.auto_recovery}),
    SportApi.STATIC_WALK: lambda s, a, t: _gait(s, Gait.STATIC_WALK),
    SportApi.TROT_RUN: lambda s, a, t: _gait(s, Gait.TROT_RUN),
    SportApi.ECONOMIC_GAIT: lambda s, a, t: _gait(s, Gait.ECONOMIC),
    SportApi.FREE_WALK: lambda s, a, t: _gait(s, Gait.TROT),
}
#: The sport api ids the emulator serves; any other answers 3203.
SERVED = frozenset(_HANDLERS)
