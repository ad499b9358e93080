"""The project's Go2 IDL types against Unitree's SDK (`unitree_sdk2py`, the types it generates).

Every field of every type gets a seeded non-default value; the CDR bytes of the project's sample
must equal those of the SDK's sample with the same values, each must decode the other's bytes,
and the XTypes type objects (what DDS compares when it matches a reader with a writer) must be
the same. A field renamed, reordered, resized or retyped fails here.
"""

from __future__ import annotations

import dataclasses
import random
import typing
from typing import Any

import pytest
from unitree_sdk2py.idl.unitree_api.msg import dds_ as sdk_api
from unitree_sdk2py.idl.unitree_go.msg import dds_ as sdk_go

from robot_driver.go2 import idl

TYPES = [
    (idl.RequestIdentity_, sdk_api.RequestIdentity_),
    (idl.RequestLease_, sdk_api.RequestLease_),
    (idl.RequestPolicy_, sdk_api.RequestPolicy_),
    (idl.RequestHeader_, sdk_api.RequestHeader_),
    (idl.Request_, sdk_api.Request_),
    (idl.ResponseStatus_, sdk_api.ResponseStatus_),
    (idl.ResponseHeader_, sdk_api.ResponseHeader_),
    (idl.Response_, sdk_api.Response_),
    (idl.TimeSpec_, sdk_go.TimeSpec_),
    (idl.IMUState_, sdk_go.IMUState_),
    (idl.PathPoint_, sdk_go.PathPoint_),
    (idl.SportModeState_, sdk_go.SportModeState_),
    (idl.MotorState_, sdk_go.MotorState_),
    (idl.BmsState_, sdk_go.BmsState_),
    (idl.LowState_, sdk_go.LowState_),
]
SDK_BY_NAME = {ours.__name__: theirs for ours, theirs in TYPES}

INT_RANGES = {
    "int8": (-128, 127),
    "uint8": (0, 255),
    "int16": (-32768, 32767),
    "uint16": (0, 65535),
    "int32": (-(2**31), 2**31 - 1),
    "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1),
}


def _value(hint: Any, rng: random.Random) -> Any:
    """A random value of an IDL annotation (float32-exact floats, so round trips compare equal)."""
    if typing.get_origin(hint) is typing.Annotated:
        _base, *meta = typing.get_args(hint)
        tag = meta[0]
        if isinstance(tag, str) and tag in INT_RANGES:
            return rng.randint(*INT_RANGES[tag])
        if tag == "float32":
            return rng.randint(-4000, 4000) / 16
        subtype = tag.subtype
        length = getattr(tag, "length", None) or rng.randint(1, 40)
        return [_value(subtype, rng) for _ in range(length)]
    if hint is bool:
        return rng.random() < 0.5
    if hint is str:
        return "".join(rng.choice('{}":,.abcxyz0123456789 ') for _ in range(rng.randint(1, 30)))
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return _fill(hint, rng)
    raise AssertionError(f"no generator for {hint!r}")


def _fill(cls: type, rng: random.Random) -> Any:
    hints = typing.get_type_hints(cls, include_extras=True)
    return cls(**{f.name: _value(hints[f.name], rng) for f in dataclasses.fields(cls)})


def _to_sdk(sample: Any) -> Any:
    """The SDK's object with the same values (nested structs by type name)."""
    if isinstance(sample, list):
        return [_to_sdk(v) for v in sample]
    if dataclasses.is_dataclass(sample) and not isinstance(sample, type):
        cls = SDK_BY_NAME[type(sample).__name__]
        return cls(*(_to_sdk(getattr(sample, f.name)) for f in dataclasses.fields(sample)))
    return sample


def _as_plain(sample: Any) -> Any:
    """Nested dicts and lists (cyclonedds decodes a uint8 array or sequence as bytes)."""
    if isinstance(sample, bytes):
        return list(sample)
    if isinstance(sample, list):
        return [_as_plain(v) for v in sample]
    if dataclasses.is_dataclass(sample) and not isinstance(sample, type):
        return {f.name: _as_plain(getattr(sample, f.name)) for f in dataclasses.fields(sample)}
    return sample


@pytest.mark.parametrize(("ours", "theirs"), TYPES, ids=[t[0].__name__ for t in TYPES])
def test_cdr_bytes_equal_the_sdks_and_round_trip(ours: Any, theirs: Any) -> None:
    for seed in range(3):
        sample = _fill(ours, random.Random(seed))
        mine, sdk = sample.serialize(), _to_sdk(sample).serialize()
        assert mine == sdk
        assert _as_plain(ours.deserialize(mine)) == _as_plain(sample)
        assert _as_plain(theirs.deserialize(mine)) == _as_plain(sample)
        assert _as_plain(ours.deserialize(sdk)) == _as_plain(sample)


@pytest.mark.parametrize(("ours", "theirs"), TYPES, ids=[t[0].__name__ for t in TYPES])
def test_dds_type_name_and_type_object_are_the_sdks(ours: Any, theirs: Any) -> None:
    package = "unitree_api" if ours.__name__.startswith(("Request", "Response")) else "unitree_go"
    assert ours.__idl__.idl_transformed_typename == f"{package}::msg::dds_::{ours.__name__}"
    assert ours.__idl__.idl_transformed_typename == theirs.__idl__.idl_transformed_typename
    assert ours.__idl__.get_type_info() == theirs.__idl__.get_type_info()
    assert ours.__idl__.get_type_mapping() == theirs.__idl__.get_type_mapping()


def test_defaults_are_zeros_with_the_published_array_sizes() -> None:
    state = idl.SportModeState_()
    assert len(state.path_point) == 10 and len(state.foot_position_body) == 12
    low = idl.LowState_()
    assert len(low.motor_state) == idl.MOTOR_SLOTS and len(low.bms_state.cell_vol) == 15
    # Each default is its own object: filling one sample does not change the next.
    low.motor_state[0].q = 1.0
    assert idl.LowState_().motor_state[0].q == 0.0
    assert _to_sdk(state).serialize() == state.serialize()


def test_a_request_and_its_reply_as_the_sdk_builds_them() -> None:
    move = idl.request(
        idl.SportApi.MOVE, '{"x": 0.3, "y": 0.0, "z": 0.0}', request_id=7, noreply=True
    )
    sdk = sdk_api.Request_(
        sdk_api.RequestHeader_(
            sdk_api.RequestIdentity_(7, 1008),
            sdk_api.RequestLease_(0),
            sdk_api.RequestPolicy_(0, True),
        ),
        '{"x": 0.3, "y": 0.0, "z": 0.0}',
        [],
    )
    assert move.serialize() == sdk.serialize()
    reply = idl.response(move, idl.RpcCode.OK, binary=b"\xff\xd8\xff")
    assert reply.header.identity == move.header.identity
    assert reply.header.identity is not move.header.identity
    decoded = sdk_api.Response_.deserialize(reply.serialize())
    assert (decoded.header.identity.id, decoded.header.status.code) == (7, 0)
    assert bytes(decoded.binary) == b"\xff\xd8\xff"


def test_topic_names_and_api_ids_are_the_sdks() -> None:
    from unitree_sdk2py.core.channel_name import (
        ChannelType,
        GetClientChannelName,
        GetServerChannelName,
    )
    from unitree_sdk2py.go2.sport import sport_api
    from unitree_sdk2py.go2.video import video_api
    from unitree_sdk2py.rpc import internal

    for service in (idl.SPORT_SERVICE, idl.VIDEO_SERVICE):
        assert idl.request_topic(service) == GetClientChannelName(service, ChannelType.SEND)
        assert idl.response_topic(service) == GetServerChannelName(service, ChannelType.SEND)
    assert idl.SPORT_SERVICE == sport_api.SPORT_SERVICE_NAME
    assert idl.VIDEO_SERVICE == video_api.VIDEO_SERVICE_NAME
    assert idl.SPORT_API_VERSION == sport_api.SPORT_API_VERSION
    theirs = {
        name.removeprefix("SPORT_API_ID_").replace("_", ""): value
        for name, value in vars(sport_api).items()
        if name.startswith("SPORT_API_ID_")
    }
    ours = {api.name.replace("_", ""): int(api) for api in idl.SportApi}
    assert ours == theirs
    assert idl.VideoApi.GET_IMAGE_SAMPLE == video_api.VIDEO_API_ID_GETIMAGESAMPLE
    for code in idl.RpcCode:
        if code is idl.RpcCode.OK:
            assert code == internal.RPC_OK
        elif code.name.startswith("SPORT_"):
            assert getattr(sport_api, "SPORT_ERR_" + code.name.removeprefix("SPORT_")) == code
        else:
            assert getattr(internal, "RPC_ERR_" + code.name) == code
