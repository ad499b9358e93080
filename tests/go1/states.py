"""Seeded random HighCmd / HighState values whose floats are exact in float32."""

from __future__ import annotations

import random
import struct

from robot_driver.go1.codec import MOTOR_COUNT, Bms, HighCmd, HighState, Imu, MotorState


def f32(rng: random.Random, lo: float = -10.0, hi: float = 10.0) -> float:
    return float(struct.unpack("<f", struct.pack("<f", rng.uniform(lo, hi)))[0])


def fs(rng: random.Random, n: int) -> tuple[float, ...]:
    return tuple(f32(rng) for _ in range(n))


def random_cmd(rng: random.Random) -> HighCmd:
    return HighCmd(
        mode=rng.randrange(12),
        gait_type=rng.randrange(5),
        speed_level=rng.randrange(3),
        foot_raise_height=f32(rng, -0.06, 0.03),
        body_height=f32(rng, -0.13, 0.03),
        position=(f32(rng), f32(rng)),
        euler=(f32(rng), f32(rng), f32(rng)),
        velocity=(f32(rng), f32(rng)),
        yaw_speed=f32(rng),
        bms=(rng.randrange(256), rng.randrange(256), rng.randrange(256), rng.randrange(256)),
        led=tuple(rng.randrange(256) for _ in range(12)),
        wireless_remote=bytes(rng.randrange(256) for _ in range(40)),
        sn=(rng.randrange(2**32), rng.randrange(2**32)),
        version=(rng.randrange(2**32), rng.randrange(2**32)),
        band_width=rng.randrange(2**16),
        reserve=rng.randrange(2**32),
    )


def random_state(rng: random.Random, level_flag: int = 0xEE) -> HighState:
    def i8() -> int:
        return rng.randrange(-128, 128)

    motors = tuple(
        MotorState(
            rng.randrange(256),
            *fs(rng, 7),
            temperature=i8(),
            reserve=(rng.randrange(2**32), rng.randrange(2**32)),
        )
        for _ in range(MOTOR_COUNT)
    )
    return HighState(
        imu=Imu(
            quaternion=(f32(rng), f32(rng), f32(rng), f32(rng)),
            gyroscope=(f32(rng), f32(rng), f32(rng)),
            accelerometer=(f32(rng), f32(rng), f32(rng)),
            rpy=(f32(rng), f32(rng), f32(rng)),
            temperature=i8(),
        ),
        motors=motors,
        bms=Bms(
            version_h=rng.randrange(256),
            version_l=rng.randrange(256),
            status=rng.randrange(256),
            soc=rng.randrange(101),
            current_ma=rng.randrange(-(2**31), 2**31),
            cycle=rng.randrange(2**16),
            bq_ntc=(i8(), i8()),
            mcu_ntc=(i8(), i8()),
            cell_mv=tuple(rng.randrange(2**16) for _ in range(10)),
        ),
        foot_force=tuple(rng.randrange(-(2**15), 2**15) for _ in range(4)),
        foot_force_est=tuple(rng.randrange(-(2**15), 2**15) for _ in range(4)),
        mode=rng.randrange(12),
        progress=f32(rng),
        gait_type=rng.randrange(5),
        foot_raise_height=f32(rng),
        position=(f32(rng), f32(rng), f32(rng)),
        body_height=f32(rng, 0.1, 0.4),
        velocity=(f32(rng), f32(rng), f32(rng)),
        yaw_speed=f32(rng),
        range_obstacle=(f32(rng), f32(rng), f32(rng), f32(rng)),
        foot_position_to_body=fs(rng, 12),
        foot_speed_to_body=fs(rng, 12),
        wireless_remote=bytes(rng.randrange(256) for _ in range(40)),
        level_flag=level_flag,
        sn=(rng.randrange(2**32), rng.randrange(2**32)),
        version=(rng.randrange(2**32), rng.randrange(2**32)),
        band_width=rng.randrange(2**16),
        reserve=rng.randrange(2**32),
    )
