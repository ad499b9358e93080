"""The Go2 emulator over real DDS on loopback (kinematic body): the sport service's replies and
codes, Move's 1 s hold, stops, the state streams, battery and falls. Each test in a domain of
its own (dds_domains.py)."""

from __future__ import annotations

import asyncio
import json
import math
import time
from collections.abc import AsyncIterator, Iterator

import pytest

from robot_driver.go1.emulated_health import EmulatedHealth
from robot_driver.go2.emulator import Go2Emulator, ReceivedRequest
from robot_driver.go2.emulator_sport import MOVE_HOLD_S, SportMode
from robot_driver.go2.idl import (
    SPORT_API_VERSION,
    SPORT_SERVICE,
    RpcCode,
    SportApi,
)
from tests.go2.dds_domains import free_domain
from tests.go2.rpc_client import ServiceClient


@pytest.fixture
def domain() -> Iterator[int]:
    with free_domain() as d:
        yield d


@pytest.fixture
async def emulator(domain: int) -> AsyncIterator[Go2Emulator]:
    async with Go2Emulator(domain) as emu:
        yield emu


@pytest.fixture
async def sport(emulator: Go2Emulator) -> AsyncIterator[ServiceClient]:
    async with ServiceClient(emulator.domain, SPORT_SERVICE) as client:
        yield client


def _move(vx: float, vy: float = 0.0, vyaw: float = 0.0) -> str:
    return json.dumps({"x": vx, "y": vy, "z": vyaw})


async def _until(client: ServiceClient, check: object, within: float) -> float:
    """Wait for a SportModeState_ sample for which `check(sample)` holds; its wall stamp."""
    deadline = time.monotonic() + within
    while True:
        state = await client.next_state(max(0.05, deadline - time.monotonic()))
        if check(state):  # type: ignore[operator]
            return state.stamp.sec + state.stamp.nanosec * 1e-9
        if time.monotonic() > deadline:
            raise TimeoutError("condition not seen in rt/sportmodestate")


async def test_served_calls_answer_0_with_the_request_identity(sport: ServiceClient) -> None:
    for api in (
        SportApi.STAND_UP,
        SportApi.BALANCE_STAND,
        SportApi.STOP_MOVE,
        SportApi.DAMP,
        SportApi.RECOVERY_STAND,
        SportApi.STAND_DOWN,
    ):
        reply = await sport.call(api)
        assert reply.header.status.code == RpcCode.OK, api
        assert reply.header.identity.api_id == api
    version = await sport.call(1)
    assert (version.header.status.code, version.data) == (0, SPORT_API_VERSION)
    level = await sport.call(SportApi.SPEED_LEVEL, '{"data": 1}')
    assert level.header.status.code == RpcCode.OK
    recovery = await sport.call(SportApi.AUTO_RECOVERY_GET)
    assert json.loads(recovery.data) == {"data": True}


async def test_unknown_and_unemulated_ids_and_bad_parameters_get_the_robots_codes(
    sport: ServiceClient,
) -> None:
    for api_id in (9999, SportApi.FRONT_FLIP, SportApi.DANCE1):
        reply = await sport.call(api_id)
        assert reply.header.status.code == RpcCode.SERVER_API_NOT_IMPL == 3203
    for parameter in ('{"data": 7}', "not json", "[1]", '{"data": "fast"}'):
        reply = await sport.call(SportApi.SPEED_LEVEL, parameter)
        assert reply.header.status.code == RpcCode.SERVER_API_PARAMETER, parameter


async def test_a_no_reply_request_gets_no_reply(sport: ServiceClient) -> None:
    before = len(sport.replies)
    quiet = sport.send(SportApi.BALANCE_STAND, noreply=True)
    # One writer, one reader, reliable: a reply to `quiet` would arrive before this one's.
    await sport.call(SportApi.BALANCE_STAND)
    ids = [int(r.header.identity.id) for r in sport.replies[before:]]
    assert quiet not in ids and len(ids) == 1


async def test_move_is_held_about_one_second_then_the_body_stops(
    emulator: Go2Emulator, sport: ServiceClient
) -> None:
    sent = time.time()
    sport.send(SportApi.MOVE, _move(0.5), noreply=True)
    walking = await _until(sport, lambda s: s.velocity[0] > 0.4 and s.mode == 3, 1.0)
    stopped = await _until(sport, lambda s: abs(s.velocity[0]) < 0.02, 3.0)
    assert walking - sent < 0.5
    # Held for about 1 s as the robot does, then the controller's lag (tau 0.05 s) stops it;
    # the upper bound leaves a loaded box's state stream room (1.55 s once in a full run).
    assert MOVE_HOLD_S == 1.0
    assert 0.95 < stopped - sent < 2.0
    state = await sport.next_state()
    assert state.mode == SportMode.BALANCE_STAND
    assert 0.3 < state.position[0] < 0.75  # about 0.5 m/s for about 1 s
    assert emulator.sport.handled[-1].noreply


async def test_stop_move_stops_at_once_and_damp_ignores_move(
    emulator: Go2Emulator, sport: ServiceClient
) -> None:
    sport.send(SportApi.MOVE, _move(0.0, 0.0, 1.0), noreply=True)
    await _until(sport, lambda s: s.yaw_speed > 0.9, 1.0)
    asked = time.time()
    assert (await sport.call(SportApi.STOP_MOVE)).header.status.code == 0
    stopped = await _until(sport, lambda s: abs(s.yaw_speed) < 0.02, 1.0)
    assert stopped - asked < 0.4  # far inside the 1 s hold
    assert (await sport.call(SportApi.DAMP)).header.status.code == 0
    sport.send(SportApi.MOVE, _move(0.5), noreply=True)
    await sport.call(SportApi.SPEED_LEVEL, '{"data": 0}')  # the Move has been handled
    assert emulator.sport.ignored_moves == 1
    state = await _until(sport, lambda s: s.mode == SportMode.DAMPING, 1.0)
    assert state
    assert abs(sport.states[-1].velocity[0]) < 0.02


async def test_move_is_clamped_to_the_robots_ranges(
    emulator: Go2Emulator, sport: ServiceClient
) -> None:
    sport.send(SportApi.MOVE, _move(9.0, -3.0, 10.0), noreply=True)
    await sport.call(SportApi.SPEED_LEVEL, '{"data": 0}')
    assert emulator.sport.move == (3.8, -1.0, 4.0)
    assert emulator.sport.clamps == 3


async def test_state_streams_keep_their_ratio_with_battery_and_imu(
    emulator: Go2Emulator, sport: ServiceClient
) -> None:
    # One timer writes both topics, the low state every (state_hz / low_hz)-th tick, so their
    # ratio holds however loaded the machine is; the rates themselves are measured by
    # bench/go2_emulator.py (docs/go2.md), not asserted here (a loaded CI box saw 48 Hz of 200).
    await sport.next_state()
    states, lows = len(sport.states), len(sport.lows)
    while len(sport.states) - states < 60:
        await sport.next_state()
    got_states, got_lows = len(sport.states) - states, len(sport.lows) - lows
    assert got_lows / got_states == pytest.approx(emulator.low_hz / emulator.state_hz, abs=0.1)
    low = sport.lows[-1]
    assert low.bms_state.soc == 90
    assert low.bms_state.cell_vol[:8] == [3900] * 8 and low.bms_state.cell_vol[8:] == [0] * 7
    assert low.power_v == pytest.approx(31.2)
    assert list(low.imu_state.rpy) == [0.0, 0.0, 0.0]
    assert sport.states[-1].body_height == pytest.approx(0.31, abs=0.01)


async def test_battery_drains_and_the_robot_falls_and_recovers(domain: int) -> None:
    health = EmulatedHealth(battery_soc=50.0, drain_pct_per_min=600.0, fall_after_s=0.3)
    async with (
        Go2Emulator(domain, health=health) as emulator,
        ServiceClient(domain, SPORT_SERVICE) as sport,
    ):
        await sport.next_state()
        assert sport.lows[-1].bms_state.soc == 50  # the clock starts at the first motion
        sport.send(SportApi.MOVE, _move(0.3), noreply=True)
        await _until(sport, lambda s: s.imu_state.rpy[0] > math.radians(70), 2.0)
        # rt/lowstate comes at half the rate: wait for one written after the fall too
        await _until(sport, lambda s: sport.lows[-1].imu_state.rpy[0] > math.radians(70), 1.0)
        low = sport.lows[-1]
        assert low.imu_state.rpy[0] == pytest.approx(math.radians(80), abs=1e-3)
        assert low.bms_state.soc < 50 and low.power_v < 8 * 3.3 + 8 * 0.9 * 0.5
        assert (await sport.call(SportApi.RECOVERY_STAND)).header.status.code == 0
        await _until(sport, lambda s: abs(s.imu_state.rpy[0]) < 1e-6, 1.0)
        assert emulator.health is not None and emulator.health.fall_after_s is None


async def test_wait_for_request_sees_the_stop(emulator: Go2Emulator, sport: ServiceClient) -> None:
    walking = asyncio.ensure_future(emulator.wait_for_request(lambda r: bool(r.move()), 2.0))
    stopping = asyncio.ensure_future(emulator.wait_for_request(ReceivedRequest.stops, 2.0))
    sport.send(SportApi.MOVE, _move(0.2), noreply=True)
    move = await walking
    assert move.move() == (0.2, 0.0, 0.0) and move.noreply and not move.stops()
    assert not stopping.done()
    sport.send(SportApi.MOVE, _move(0.0), noreply=True)  # a zero Move is a stop
    stop = await stopping
    assert stop.api_id == SportApi.MOVE and stop.stops() and stop.at >= move.at
    stopping = asyncio.ensure_future(emulator.wait_for_request(ReceivedRequest.stops, 2.0))
    await sport.call(SportApi.STOP_MOVE)
    received = await stopping
    assert received.api_id == SportApi.STOP_MOVE and not received.noreply
