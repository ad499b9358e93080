"""The emulated Go2's state samples: `rt/sportmodestate` and `rt/lowstate` from the body.

The body, its battery and its falls are the Go1 emulator's (`Kinematics`, `state_from`,
`EmulatedHealth`): one emulated robot with a protocol front per robot kind. This module turns
that state into the Go2's IDL samples: odometry, body-frame velocity, IMU (roll after a fall),
body height and foot forces into `SportModeState_` (with the sport service's mode and gait),
and IMU, the 12 joints, foot forces and the battery into `LowState_`: `bms_state.soc`, the
pack's cell voltages (an 8S pack, as the Go2's, in the first 8 of 15 slots), `power_v` their
sum and `power_a` the BMS current in A (negative while discharging, as the Go1's BMS reports).
"""

from __future__ import annotations

import time

from robot_driver.go1.codec import HighState
from robot_driver.go2.idl import (
    MOTOR_SLOTS,
    BmsState_,
    IMUState_,
    LowState_,
    MotorState_,
    SportModeState_,
    TimeSpec_,
)

#: Cells of the Go2's battery pack (8S Li-ion, 28.8 V nominal).
PACK_CELLS = 8
#: BMS slots for cell voltages in BmsState_.
CELL_SLOTS = 15


def _imu(state: HighState) -> IMUState_:
    imu = state.imu
    return IMUState_(
        quaternion=list(imu.quaternion),
        gyroscope=list(imu.gyroscope),
        accelerometer=list(imu.accelerometer),
        rpy=list(imu.rpy),
        temperature=imu.temperature,
    )


def _stamp(wall: float) -> TimeSpec_:
    sec = int(wall)
    return TimeSpec_(sec=sec, nanosec=int((wall - sec) * 1e9))


def sport_mode_state(
    state: HighState, mode: int, gait: int, wall: float | None = None
) -> SportModeState_:
    """`SportModeState_` of the body in `state`, reporting `mode` and `gait` (sport service)."""
    return SportModeState_(
        stamp=_stamp(time.time() if wall is None else wall),
        error_code=0,
        imu_state=_imu(state),
        mode=mode,
        progress=0.0,
        gait_type=gait,
        foot_raise_height=state.foot_raise_height,
        position=list(state.position),
        body_height=state.body_height,
        velocity=list(state.velocity),
        yaw_speed=state.yaw_speed,
        range_obstacle=list(state.range_obstacle),
        foot_force=list(state.foot_force),
        foot_position_body=list(state.foot_position_to_body),
        foot_speed_body=list(state.foot_speed_to_body),
    )


def _cells(cell_mv: tuple[int, ...]) -> list[int]:
    """The pack's cells: the emulated level's per-cell voltage in the first PACK_CELLS slots."""
    per_cell = max(cell_mv) if cell_mv else 0
    return [per_cell] * PACK_CELLS + [0] * (CELL_SLOTS - PACK_CELLS)


def low_state(state: HighState, tick: int) -> LowState_:
    """`LowState_` of the body in `state`: IMU, joints, feet and the battery."""
    bms = state.bms
    cells = _cells(bms.cell_mv)
    motors = [
        MotorState_(mode=m.mode, q=m.q, dq=m.dq, q_raw=m.q_raw, temperature=m.temperature)
        for m in state.motors[:MOTOR_SLOTS]
    ]
    motors += [MotorState_() for _ in range(MOTOR_SLOTS - len(motors))]
    return LowState_(
        level_flag=0,
        sn=list(state.sn),
        version=[1, 1],
        imu_state=_imu(state),
        motor_state=motors,
        bms_state=BmsState_(
            version_high=bms.version_h,
            version_low=bms.version_l,
            status=bms.status,
            soc=max(0, min(100, bms.soc)),
            current=bms.current_ma,
            cycle=bms.cycle,
            bq_ntc=list(bms.bq_ntc),
            mcu_ntc=list(bms.mcu_ntc),
            cell_vol=cells,
        ),
        foot_force=list(state.foot_force),
        foot_force_est=list(state.foot_force_est),
        tick=tick & 0xFFFFFFFF,
        power_v=sum(cells) / 1000.0,
        power_a=bms.current_ma / 1000.0,
    )
