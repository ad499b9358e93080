"""The emulated sport service on its own, with a made-up clock: the exact Move hold, what each
posture does to a held Move, the body command the motion model gets, and the replies."""

from __future__ import annotations

import json

import pytest

from robot_driver.go1.codec import Mode
from robot_driver.go2.emulator_sport import MOVE_HOLD_S, SERVED, SportMode, SportService
from robot_driver.go2.idl import RpcCode, SportApi, request


def _move(service: SportService, at: float, vx: float, vy: float = 0.0, vyaw: float = 0.0) -> None:
    parameter = json.dumps({"x": vx, "y": vy, "z": vyaw})
    assert service.handle(request(SportApi.MOVE, parameter, request_id=1, noreply=True), at) is None


def _call(service: SportService, api: int, at: float, parameter: str = "{}") -> int:
    reply = service.handle(request(api, parameter, request_id=7), at)
    assert reply is not None and reply.header.identity.id == 7
    return int(reply.header.status.code)


def test_the_newest_move_is_held_for_one_second_exactly() -> None:
    service = SportService()
    _move(service, 10.0, 0.5, 0.1, 0.2)
    held = service.command(10.0 + MOVE_HOLD_S)
    assert (held.mode, held.velocity, held.yaw_speed) == (Mode.WALK, (0.5, 0.1), 0.2)
    assert service.reported_mode(10.5) is SportMode.LOCOMOTION
    lapsed = service.command(10.0 + MOVE_HOLD_S + 0.001)
    assert (lapsed.mode, lapsed.velocity, lapsed.yaw_speed) == (Mode.WALK, (0.0, 0.0), 0.0)
    assert service.reported_mode(11.1) is SportMode.BALANCE_STAND
    _move(service, 10.8, 0.3)  # a newer Move restarts the hold
    assert service.command(11.7).velocity == (0.3, 0.0)


@pytest.mark.parametrize(
    ("api", "mode", "body"),
    [
        (SportApi.STOP_MOVE, SportMode.BALANCE_STAND, Mode.IDLE),
        (SportApi.BALANCE_STAND, SportMode.BALANCE_STAND, Mode.IDLE),
        (SportApi.DAMP, SportMode.DAMPING, Mode.DAMPING),
        (SportApi.STAND_DOWN, SportMode.LIE_DOWN, Mode.STAND_DOWN),
        (SportApi.STAND_UP, SportMode.JOINT_LOCK, Mode.IDLE),
        (SportApi.SIT, SportMode.SIT, Mode.STAND_DOWN),
    ],
)
def test_a_posture_drops_the_held_move_at_once(api: SportApi, mode: SportMode, body: Mode) -> None:
    service = SportService()
    _move(service, 0.0, 0.8)
    assert _call(service, api, 0.1) == RpcCode.OK
    assert service.mode is mode and service.move_at is None
    cmd = service.command(0.1)
    assert cmd.mode == body and cmd.velocity == (0.0, 0.0)


def test_move_walks_from_every_standing_mode_but_not_when_down() -> None:
    service = SportService()
    for api in (SportApi.STAND_UP, SportApi.RECOVERY_STAND, SportApi.BALANCE_STAND):
        _call(service, api, 0.0)
        _move(service, 0.1, 0.4)
        assert service.command(0.2).velocity == (0.4, 0.0), api
    for api in (SportApi.DAMP, SportApi.STAND_DOWN, SportApi.SIT):
        _call(service, api, 1.0)
        _move(service, 1.1, 0.4)
        assert service.command(1.2).velocity == (0.0, 0.0), api
    assert service.ignored_moves == 3


def test_a_zero_move_is_a_stop_that_keeps_walking_mode() -> None:
    service = SportService()
    _move(service, 0.0, 0.5)
    _move(service, 0.1, 0.0)
    cmd = service.command(0.2)
    assert (cmd.mode, cmd.velocity) == (Mode.WALK, (0.0, 0.0))
    assert service.reported_mode(0.2) is SportMode.LOCOMOTION


def test_replies_codes_and_a_bad_move_changes_nothing() -> None:
    service = SportService()
    assert _call(service, 1, 0.0) == RpcCode.OK
    assert _call(service, SportApi.HAND_STAND, 0.0) == RpcCode.SERVER_API_NOT_IMPL
    assert _call(service, 4242, 0.0) == RpcCode.SERVER_API_NOT_IMPL
    assert _call(service, SportApi.FREE_AVOID, 0.0, '{"data": 1}') == RpcCode.SERVER_API_PARAMETER
    assert _call(service, SportApi.FREE_AVOID, 0.0, '{"data": true}') == RpcCode.OK
    assert service.free_avoid is True
    assert _call(service, SportApi.TROT_RUN, 0.0) == RpcCode.OK
    _move(service, 0.0, 0.5)
    assert service.reported_gait(0.0) == 2
    service.handle(request(SportApi.MOVE, '{"x": "fast"}', request_id=2, noreply=True), 0.5)
    assert service.move == (0.5, 0.0, 0.0) and service.handled[-1].code == 3204
    assert {SportApi.DAMP, SportApi.MOVE, SportApi.STOP_MOVE, SportApi.STAND_UP} <= SERVED
