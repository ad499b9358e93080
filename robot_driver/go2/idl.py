"""The Go2's DDS types, topic names and sport API ids: the one place the Go2 code takes them from.

The structs are written from Unitree's published IDL (`unitree_api/msg/Request_.idl`, ...,
`unitree_go/msg/SportModeState_.idl`, as unitree_sdk2_python generates them) with the same
type names, field names, field types, array sizes and order, all `@final` with sequential ids,
so their CDR bytes and XTypes type objects equal the SDK's (tests/go2/test_idl.py checks both
against `unitree_sdk2py`). A Python type name `unitree_go.msg.dds_.X` is the DDS type name
`unitree_go::msg::dds_::X` on the wire. Unlike the generated classes every field has a default
(zeros), so a sample can be built from the fields that matter.

Sport API ids and RPC status codes are those of `unitree_sdk2py/go2/sport/sport_api.py` and
`rpc/internal.py`. The legacy ids BodyHeight (1013), FootRaiseHeight (1014) and SwitchGait
(1011) are not in the current `sport_api.py` and are not listed here.
"""

# No `from __future__ import annotations` here: cyclonedds reads the field annotations at run
# time to build the CDR codec, and it resolves a string annotation only as a plain module
# attribute, not an expression such as `array[float32, 3]`.
import enum
from collections.abc import Sequence
from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import autoid, final
from cyclonedds.idl.types import (
    array,
    float32,
    int16,
    int32,
    int64,
    sequence,
    uint8,
    uint16,
    uint32,
)

# --- topics ------------------------------------------------------------------------------------
#: The sport service (Damp, StandUp, Move, ...): requests in, replies out.
SPORT_SERVICE = "sport"
#: The front camera's service (GetImageSample).
VIDEO_SERVICE = "videohub"
#: High-level state: odometry, velocity, IMU, mode, gait (SportModeState_).
SPORTMODESTATE_TOPIC = "rt/sportmodestate"
#: The same at a low rate.
LF_SPORTMODESTATE_TOPIC = "rt/lf/sportmodestate"
#: Low-level state: motors, IMU, battery (LowState_ with BmsState_).
LOWSTATE_TOPIC = "rt/lowstate"


def request_topic(service: str) -> str:
    """Where a service's clients write `Request_`: `rt/api/<service>/request`."""
    return f"rt/api/{service}/request"


def response_topic(service: str) -> str:
    """Where a service writes `Response_`: `rt/api/<service>/response`."""
    return f"rt/api/{service}/response"


# --- api ids and status codes ------------------------------------------------------------------
#: The sport service's API version (its internal api id 1 answers with it).
SPORT_API_VERSION = "1.0.0.1"
VIDEO_API_VERSION = "1.0.0.1"
#: RPC-internal api id: any service answers it with its API version string in `data`.
API_ID_INTERNAL_API_VERSION = 1
#: Ids up to this are RPC-internal (version, lease); a service's own calls are above it.
RPC_INTERNAL_API_ID_MAX = 100


class SportApi(enum.IntEnum):
    """Sport service api ids (`sport_api.py`)."""

    DAMP = 1001
    BALANCE_STAND = 1002
    STOP_MOVE = 1003
    STAND_UP = 1004
    STAND_DOWN = 1005
    RECOVERY_STAND = 1006
    EULER = 1007
    MOVE = 1008
    SIT = 1009
    RISE_SIT = 1010
    SPEED_LEVEL = 1015
    HELLO = 1016
    STRETCH = 1017
    CONTENT = 1020
    DANCE1 = 1022
    DANCE2 = 1023
    SWITCH_JOYSTICK = 1027
    POSE = 1028
    SCRAPE = 1029
    FRONT_FLIP = 1030
    FRONT_JUMP = 1031
    FRONT_POUNCE = 1032
    HEART = 1036
    STATIC_WALK = 1061
    TROT_RUN = 1062
    ECONOMIC_GAIT = 1063
    LEFT_FLIP = 2041
    BACK_FLIP = 2043
    HAND_STAND = 2044
    FREE_WALK = 2045
    FREE_BOUND = 2046
    FREE_JUMP = 2047
    FREE_AVOID = 2048
    CLASSIC_WALK = 2049
    WALK_UPRIGHT = 2050
    CROSS_STEP = 2051
    AUTO_RECOVERY_SET = 2054
    AUTO_RECOVERY_GET = 2055
    SWITCH_AVOID_MODE = 2058


class VideoApi(enum.IntEnum):
    """Videohub api ids (`go2/video/video_api.py`)."""

    GET_IMAGE_SAMPLE = 1001


class RpcCode(enum.IntEnum):
    """`Response_.header.status.code` and the SDK client's own return codes (`rpc/internal.py`)."""

    OK = 0
    UNKNOWN = 3001
    #: client side: no reader matched the request within the timeout
    CLIENT_SEND = 3102
    #: client side: the client does not know the api id
    CLIENT_API_NOT_REG = 3103
    CLIENT_API_TIMEOUT = 3104
    CLIENT_API_NOT_MATCH = 3105
    CLIENT_API_DATA = 3106
    CLIENT_LEASE_INVALID = 3107
    SERVER_SEND = 3201
    SERVER_INTERNAL = 3202
    #: server side: the service has no handler for the api id (what a robot answers to an
    #: id it does not serve)
    SERVER_API_NOT_IMPL = 3203
    SERVER_API_PARAMETER = 3204
    SERVER_LEASE_DENIED = 3205
    SERVER_LEASE_NOT_EXIST = 3206
    SERVER_LEASE_EXIST = 3207
    #: sport service: the controller did not finish in time / is not ready (`sport_api.py`)
    SPORT_SERVER_OVERTIME = 4201
    SPORT_SERVER_NOT_INIT = 4202


# --- unitree_api::msg::dds_ --------------------------------------------------------------------
def _zeros(n: int) -> list[float]:
    return [0.0] * n


def _izeros(n: int) -> list[int]:
    return [0] * n


@dataclass
@final
@autoid("sequential")
class RequestIdentity_(IdlStruct, typename="unitree_api.msg.dds_.RequestIdentity_"):
    #: the client's request id (the SDK uses `time.monotonic_ns()`); the reply echoes it
    id: int64 = 0
    api_id: int64 = 0


@dataclass
@final
@autoid("sequential")
class RequestLease_(IdlStruct, typename="unitree_api.msg.dds_.RequestLease_"):
    id: int64 = 0


@dataclass
@final
@autoid("sequential")
class RequestPolicy_(IdlStruct, typename="unitree_api.msg.dds_.RequestPolicy_"):
    priority: int32 = 0
    #: the client waits for no reply (Move)
    noreply: bool = False


@dataclass
@final
@autoid("sequential")
class RequestHeader_(IdlStruct, typename="unitree_api.msg.dds_.RequestHeader_"):
    identity: RequestIdentity_ = field(default_factory=RequestIdentity_)
    lease: RequestLease_ = field(default_factory=RequestLease_)
    policy: RequestPolicy_ = field(default_factory=RequestPolicy_)


@dataclass
@final
@autoid("sequential")
class Request_(IdlStruct, typename="unitree_api.msg.dds_.Request_"):
    header: RequestHeader_ = field(default_factory=RequestHeader_)
    #: the call's arguments as JSON text (`{}` when it has none)
    parameter: str = ""
    binary: sequence[uint8] = field(default_factory=list)


@dataclass
@final
@autoid("sequential")
class ResponseStatus_(IdlStruct, typename="unitree_api.msg.dds_.ResponseStatus_"):
    code: int32 = 0


@dataclass
@final
@autoid("sequential")
class ResponseHeader_(IdlStruct, typename="unitree_api.msg.dds_.ResponseHeader_"):
    identity: RequestIdentity_ = field(default_factory=RequestIdentity_)
    status: ResponseStatus_ = field(default_factory=ResponseStatus_)


@dataclass
@final
@autoid("sequential")
class Response_(IdlStruct, typename="unitree_api.msg.dds_.Response_"):
    header: ResponseHeader_ = field(default_factory=ResponseHeader_)
    data: str = ""
    #: binary payload (videohub: one JPEG)
    binary: sequence[uint8] = field(default_factory=list)


# --- unitree_go::msg::dds_ ---------------------------------------------------------------------
@dataclass
@final
@autoid("sequential")
class TimeSpec_(IdlStruct, typename="unitree_go.msg.dds_.TimeSpec_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
@final
@autoid("sequential")
class IMUState_(IdlStruct, typename="unitree_go.msg.dds_.IMUState_"):
    #: (w, x, y, z)
    quaternion: array[float32, 4] = field(default_factory=lambda: [1.0, 0.0, 0.0, 0.0])
    gyroscope: array[float32, 3] = field(default_factory=lambda: _zeros(3))
    accelerometer: array[float32, 3] = field(default_factory=lambda: _zeros(3))
    #: roll, pitch, yaw in radians
    rpy: array[float32, 3] = field(default_factory=lambda: _zeros(3))
    temperature: uint8 = 0


@dataclass
@final
@autoid("sequential")
class PathPoint_(IdlStruct, typename="unitree_go.msg.dds_.PathPoint_"):
    t_from_start: float32 = 0.0
    x: float32 = 0.0
    y: float32 = 0.0
    yaw: float32 = 0.0
    vx: float32 = 0.0
    vy: float32 = 0.0
    vyaw: float32 = 0.0


@dataclass
@final
@autoid("sequential")
class SportModeState_(IdlStruct, typename="unitree_go.msg.dds_.SportModeState_"):
    stamp: TimeSpec_ = field(default_factory=TimeSpec_)
    error_code: uint32 = 0
    imu_state: IMUState_ = field(default_factory=IMUState_)
    mode: uint8 = 0
    progress: float32 = 0.0
    gait_type: uint8 = 0
    foot_raise_height: float32 = 0.0
    #: odometry (x, y, z) in metres
    position: array[float32, 3] = field(default_factory=lambda: _zeros(3))
    body_height: float32 = 0.0
    velocity: array[float32, 3] = field(default_factory=lambda: _zeros(3))
    yaw_speed: float32 = 0.0
    range_obstacle: array[float32, 4] = field(default_factory=lambda: _zeros(4))
    foot_force: array[int16, 4] = field(default_factory=lambda: _izeros(4))
    foot_position_body: array[float32, 12] = field(default_factory=lambda: _zeros(12))
    foot_speed_body: array[float32, 12] = field(default_factory=lambda: _zeros(12))
    path_point: array[PathPoint_, 10] = field(
        default_factory=lambda: [PathPoint_() for _ in range(10)]
    )


@dataclass
@final
@autoid("sequential")
class MotorState_(IdlStruct, typename="unitree_go.msg.dds_.MotorState_"):
    mode: uint8 = 0
    q: float32 = 0.0
    dq: float32 = 0.0
    ddq: float32 = 0.0
    tau_est: float32 = 0.0
    q_raw: float32 = 0.0
    dq_raw: float32 = 0.0
    ddq_raw: float32 = 0.0
    temperature: uint8 = 0
    lost: uint32 = 0
    reserve: array[uint32, 2] = field(default_factory=lambda: _izeros(2))


@dataclass
@final
@autoid("sequential")
class BmsState_(IdlStruct, typename="unitree_go.msg.dds_.BmsState_"):
    version_high: uint8 = 0
    version_low: uint8 = 0
    status: uint8 = 0
    #: state of charge, percent
    soc: uint8 = 0
    #: mA (negative: discharging)
    current: int32 = 0
    cycle: uint16 = 0
    bq_ntc: array[uint8, 2] = field(default_factory=lambda: _izeros(2))
    mcu_ntc: array[uint8, 2] = field(default_factory=lambda: _izeros(2))
    #: cell voltages, mV
    cell_vol: array[uint16, 15] = field(default_factory=lambda: _izeros(15))


#: Motor slots in LowState_ (12 joints in use).
MOTOR_SLOTS = 20


@dataclass
@final
@autoid("sequential")
class LowState_(IdlStruct, typename="unitree_go.msg.dds_.LowState_"):
    head: array[uint8, 2] = field(default_factory=lambda: [0xFE, 0xEF])
    level_flag: uint8 = 0
    frame_reserve: uint8 = 0
    sn: array[uint32, 2] = field(default_factory=lambda: _izeros(2))
    version: array[uint32, 2] = field(default_factory=lambda: _izeros(2))
    bandwidth: uint16 = 0
    imu_state: IMUState_ = field(default_factory=IMUState_)
    motor_state: array[MotorState_, 20] = field(
        default_factory=lambda: [MotorState_() for _ in range(MOTOR_SLOTS)]
    )
    bms_state: BmsState_ = field(default_factory=BmsState_)
    foot_force: array[int16, 4] = field(default_factory=lambda: _izeros(4))
    foot_force_est: array[int16, 4] = field(default_factory=lambda: _izeros(4))
    tick: uint32 = 0
    wireless_remote: array[uint8, 40] = field(default_factory=lambda: _izeros(40))
    bit_flag: uint8 = 0
    adc_reel: float32 = 0.0
    temperature_ntc1: uint8 = 0
    temperature_ntc2: uint8 = 0
    #: battery voltage, V
    power_v: float32 = 0.0
    #: battery current, A
    power_a: float32 = 0.0
    fan_frequency: array[uint16, 4] = field(default_factory=lambda: _izeros(4))
    reserve: uint32 = 0
    crc: uint32 = 0


def request(
    api_id: int,
    parameter: str = "{}",
    *,
    request_id: int,
    noreply: bool = False,
    binary: Sequence[int] = (),
    priority: int = 0,
    lease: int = 0,
) -> Request_:
    """A `Request_` as the SDK's client builds one."""
    return Request_(
        header=RequestHeader_(
            identity=RequestIdentity_(id=request_id, api_id=api_id),
            lease=RequestLease_(id=lease),
            policy=RequestPolicy_(priority=priority, noreply=noreply),
        ),
        parameter=parameter,
        binary=list(binary),
    )


def response(req: Request_, code: int, data: str = "", binary: Sequence[int] = ()) -> Response_:
    """The reply to `req`: its identity echoed, the status code, data and binary."""
    identity = RequestIdentity_(id=req.header.identity.id, api_id=req.header.identity.api_id)
    return Response_(
        header=ResponseHeader_(identity=identity, status=ResponseStatus_(code=code)),
        data=data,
        binary=list(binary),
    )
