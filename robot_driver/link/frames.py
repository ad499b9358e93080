"""The framed protocol between a service and a robot's link process (a Unix stream socket).

Pure encode/decode, no I/O (the transports live in `client.py` and `server.py`). Every robot's
link speaks it; what a CMD means is the robot's (`robot_driver/go1/frames.py` turns a Go1
HighCmd into one, `robot_driver/go2/link_frames.py` a Go2 Move). A frame is

    u32 length (little-endian) | u8 kind | payload (length - 1 bytes)

Service -> link (every one but HELLO starts with `sent_at`, the sender's CLOCK_MONOTONIC in
seconds: one clock for every process on the host, so the link can tell how old a frame is):

| kind | payload | meaning |
|---|---|---|
| HELLO | JSON {pid, version, role?} | ask for control (`observer`: watch); WELCOME or REFUSED |
| HEARTBEAT | d sent_at | the service is alive (50 Hz, and every command below counts too) |
| IDLE | CMD | what to stream when no motion is active (zero velocity is enforced) |
| MOTION | CMD, d until, ? fed | stream until CLOCK_MONOTONIC reaches `until` (inf: open-ended) |
| CLEAR | d sent_at | end the motion now (stream the idle command) |
| DAMPING | d sent_at, ? on | damping (mode 7) over everything until turned off |
| FEED | d sent_at | keep an open-ended (fed) motion alive |
| SEND_NOW | d sent_at | send the selected packet at once (stop must not wait for a tick) |
| RELEASE | d sent_at | let go in order (the robot is left still) |
| PERIODS | d sent_at, ? clear | ask for the sender's period errors |
| CALL | d sent_at, JSON {seq, call} | a robot's one-off command with a reply (Go2: StandUp) |

CMD is `d sent_at, B mode, B gait, f body_height, f vx, f vy, f yaw_speed`.

Link -> service:

| kind | payload | meaning |
|---|---|---|
| WELCOME | JSON {pid, role, udp, robot, damping, limits} | control (or watching) granted |
| REFUSED | JSON {reason} | another live service holds the link (one controller at a time) |
| STATE | d received_at, HighState bytes | a CRC-checked HighState as received (100 Hz at most) |
| HEALTH | JSON LinkHealth | counters and rates (10 Hz) |
| TRIP | JSON {trip} | the link's watchdog cut a motion short |
| REVOKED | JSON {reason} | the link took control back (heartbeat lost; the robot was lowered) |
| PERIODS_REPLY | d... | period errors in seconds |
| CALL_REPLY | JSON {seq, code, error?} | how a CALL ended (0: done) |

A frame the link cannot parse closes that connection (the controller is then lost, and the
robot stopped): a peer that speaks another protocol gets no partial command applied.
"""

from __future__ import annotations

import enum
import json
import math
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

PROTOCOL_VERSION = 1
#: A frame longer than this is a broken peer (the longest, PERIODS_REPLY, is 100k doubles).
MAX_FRAME = 1 << 21
_HEADER = struct.Struct("<IB")
_STAMP = struct.Struct("<d")
_CMD = struct.Struct("<dBBffff")
_MOTION = struct.Struct("<dBBffffd?")
_FLAG = struct.Struct("<d?")


class Kind(enum.IntEnum):
    HELLO = 1
    HEARTBEAT = 2
    IDLE = 3
    MOTION = 4
    CLEAR = 5
    DAMPING = 6
    FEED = 7
    SEND_NOW = 8
    RELEASE = 9
    PERIODS = 10
    CALL = 11
    WELCOME = 64
    REFUSED = 65
    STATE = 66
    HEALTH = 67
    TRIP = 68
    REVOKED = 69
    PERIODS_REPLY = 70
    CALL_REPLY = 71


class FrameError(ValueError):
    """Bytes that are not a frame of this protocol."""


@dataclass(frozen=True, slots=True)
class Frame:
    kind: Kind
    payload: bytes

    @property
    def sent_at(self) -> float:
        """The sender's clock stamp of a service -> link frame (HELLO has none)."""
        if self.kind is Kind.HELLO or self.kind >= Kind.WELCOME:
            raise FrameError(f"{self.kind.name} carries no sent_at")
        return float(_STAMP.unpack_from(self.payload)[0])

    def json(self) -> dict[str, Any]:
        try:
            value = json.loads(self.payload)
        except ValueError as exc:
            raise FrameError(f"{self.kind.name}: payload is not JSON") from exc
        if not isinstance(value, dict):
            raise FrameError(f"{self.kind.name}: payload is not a JSON object")
        return value


def frame(kind: Kind, payload: bytes = b"") -> bytes:
    return _HEADER.pack(len(payload) + 1, kind) + payload


def json_frame(kind: Kind, value: dict[str, Any]) -> bytes:
    return frame(kind, json.dumps(value, separators=(",", ":")).encode())


def stamp_frame(kind: Kind, sent_at: float) -> bytes:
    return frame(kind, _STAMP.pack(sent_at))


def flag_frame(kind: Kind, sent_at: float, flag: bool) -> bytes:
    return frame(kind, _FLAG.pack(sent_at, flag))


#: A CMD's fields: mode, gait, body height, vx, vy, yaw speed.
CmdValues = tuple[int, int, float, float, float, float]


def cmd_frame(sent_at: float, values: CmdValues) -> bytes:
    """IDLE: the command streamed when no motion is active."""
    return frame(Kind.IDLE, _CMD.pack(sent_at, *values))


def motion_frame(sent_at: float, values: CmdValues, until: float, fed: bool) -> bytes:
    return frame(Kind.MOTION, _MOTION.pack(sent_at, *values, until, fed))


def call_frame(sent_at: float, seq: int, call: str) -> bytes:
    return frame(Kind.CALL, _STAMP.pack(sent_at) + json.dumps({"seq": seq, "call": call}).encode())


def parse_call(f: Frame) -> tuple[int, str]:
    """CALL -> (seq, call name)."""
    try:
        value = json.loads(f.payload[_STAMP.size :])
        return int(value["seq"]), str(value["call"])
    except (ValueError, KeyError, TypeError) as exc:
        raise FrameError("CALL: payload is not {seq, call}") from exc


def state_frame(received_at: float, packet: bytes) -> bytes:
    return frame(Kind.STATE, _STAMP.pack(received_at) + packet)


def floats_frame(kind: Kind, values: list[float]) -> bytes:
    return frame(kind, struct.pack(f"<{len(values)}d", *values))


def parse_cmd(f: Frame) -> CmdValues:
    """IDLE -> the command's fields."""
    if len(f.payload) != _CMD.size:
        raise FrameError(f"IDLE: {len(f.payload)} bytes, need {_CMD.size}")
    mode, gait, height, vx, vy, yaw = _CMD.unpack(f.payload)[1:]
    return mode, gait, height, vx, vy, yaw


def parse_motion(f: Frame) -> tuple[CmdValues, float, bool]:
    """MOTION -> (command's fields, until, fed)."""
    if len(f.payload) != _MOTION.size:
        raise FrameError(f"MOTION: {len(f.payload)} bytes, need {_MOTION.size}")
    values = _MOTION.unpack(f.payload)
    until = values[7]
    if math.isnan(until):
        raise FrameError("MOTION: until is NaN")
    mode, gait, height, vx, vy, yaw = values[1:7]
    return (mode, gait, height, vx, vy, yaw), until, bool(values[8])


def parse_flag(f: Frame) -> bool:
    if len(f.payload) != _FLAG.size:
        raise FrameError(f"{f.kind.name}: {len(f.payload)} bytes, need {_FLAG.size}")
    return bool(_FLAG.unpack(f.payload)[1])


def parse_state(f: Frame) -> tuple[float, bytes]:
    """STATE -> (received_at on the link's clock, the HighState packet)."""
    if len(f.payload) < _STAMP.size:
        raise FrameError("STATE: no timestamp")
    return float(_STAMP.unpack_from(f.payload)[0]), f.payload[_STAMP.size :]


def parse_floats(f: Frame) -> list[float]:
    count = len(f.payload) // 8
    return list(struct.unpack(f"<{count}d", f.payload[: count * 8]))


class FrameReader:
    """Splits a byte stream into frames (bytes may arrive in any pieces)."""

    def __init__(self) -> None:
        self._buffer = bytearray()

    def feed(self, data: bytes) -> Iterator[Frame]:
        """The complete frames in the stream so far; FrameError on a malformed one."""
        self._buffer += data
        while len(self._buffer) >= _HEADER.size:
            length, kind = _HEADER.unpack_from(self._buffer)
            if length < 1 or length > MAX_FRAME:
                raise FrameError(f"frame length {length} out of range")
            end = 4 + length
            if len(self._buffer) < end:
                return
            try:
                parsed = Kind(kind)
            except ValueError as exc:
                raise FrameError(f"unknown frame kind {kind}") from exc
            payload = bytes(self._buffer[_HEADER.size : end])
            del self._buffer[:end]
            yield Frame(parsed, payload)
