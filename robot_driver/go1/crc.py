"""The Go1 packet CRC, and the scrambled variant the robot may put on HighState.

Unitree's `crc32_core` is CRC-32 with polynomial 0x04C11DB7, init 0xFFFFFFFF, no reflection and
no final XOR, fed little-endian u32 words most significant bit first, over `(size >> 2) - 1`
words. Feeding words MSB first is the same as feeding the word's bytes in big-endian order to
the byte-wise CRC-32/MPEG-2, and that equals a bit-reversed zlib CRC-32 over bit-reversed bytes,
so the whole computation runs in C (`binascii.crc32`, `bytes.translate`, `array.byteswap`): a
HighState CRC costs microseconds, which matters at 500 packets a second each way.

`crc32_words_reference` is the literal bit loop, kept for the tests to check the fast path.
"""

from __future__ import annotations

import array
import binascii
import enum
import struct
import sys

#: XOR key of the scrambled HighState CRC (Unitree SDK 3.8, high level): the binding accepts a
#: HighState whose level flag is 0xEE only with ROR32(crc ^ KEY, 8).
SCRAMBLE_KEY = 0xEDCAB9DE
_MASK32 = 0xFFFFFFFF
_BIT_REVERSED = bytes(int(f"{i:08b}"[::-1], 2) for i in range(256))


class CrcVariant(enum.Enum):
    """Which CRC a packet carries: plain (HighCmd, low level) or scrambled (robot HighState)."""

    PLAIN = "plain"
    SCRAMBLED = "scrambled"


def _reverse32(value: int) -> int:
    return int.from_bytes(value.to_bytes(4, "big").translate(_BIT_REVERSED)[::-1], "big")


def covered_length(size: int) -> int:
    """Bytes the CRC covers for a packet of `size` bytes: (size >> 2) - 1 whole words."""
    return ((size >> 2) - 1) * 4


def crc32_words(data: bytes | bytearray | memoryview) -> int:
    """CRC of `data` (a multiple of 4 bytes) read as little-endian u32 words, MSB first."""
    if len(data) % 4:
        raise ValueError(f"CRC input must be whole 32-bit words, got {len(data)} bytes")
    words = array.array("I")
    if words.itemsize != 4:
        raise RuntimeError("platform has no 32-bit unsigned array type")
    words.frombytes(bytes(data))
    if sys.byteorder == "little":
        words.byteswap()
    big_endian = words.tobytes()
    reflected = binascii.crc32(big_endian.translate(_BIT_REVERSED))
    return _reverse32(reflected ^ _MASK32)


def crc32_words_reference(data: bytes) -> int:
    """Unitree's `crc32_core`, bit by bit (slow; the tests compare it with `crc32_words`)."""
    crc = _MASK32
    poly = 0x04C11DB7
    for (word,) in struct.iter_unpack("<I", data):
        bit = 1 << 31
        for _ in range(32):
            crc = ((crc << 1) & _MASK32) ^ poly if crc & 0x80000000 else (crc << 1) & _MASK32
            if word & bit:
                crc ^= poly
            bit >>= 1
    return crc


def scramble(crc: int) -> int:
    """The HighState CRC variant: ROR32(crc XOR SCRAMBLE_KEY, 8)."""
    value = (crc ^ SCRAMBLE_KEY) & _MASK32
    return ((value >> 8) | (value << 24)) & _MASK32


def packet_crc(packet: bytes | bytearray | memoryview, size: int) -> int:
    """Plain CRC of the first `size` bytes of a packet, as Unitree computes it."""
    return crc32_words(packet[: covered_length(size)])


def match_variant(packet: bytes, size: int, stored: int) -> CrcVariant | None:
    """Which CRC variant `stored` is for this packet, or None when neither matches."""
    plain = packet_crc(packet, size)
    if stored == plain:
        return CrcVariant.PLAIN
    if stored == scramble(plain):
        return CrcVariant.SCRAMBLED
    return None
