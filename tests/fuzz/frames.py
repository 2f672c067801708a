"""Hostile MAVLink for the fuzz tests: well-framed messages with extreme field values, and
damaged frames. Seeded by the caller; ``EXAMPLES`` from ``FUZZ_EXAMPLES`` (``make test-long``
raises it; the suite runs a short version)."""

from __future__ import annotations

import math
import os
import random
from collections.abc import Sequence

EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "300"))

FLOATS = [0.0, -0.0, 1.0, -1.0, 1e-40, 3.4e38, -3.4e38, math.nan, math.inf, -math.inf]
INT_RANGE = {
    "uint8_t": (0, 255),
    "int8_t": (-128, 127),
    "uint16_t": (0, 65535),
    "int16_t": (-32768, 32767),
    "uint32_t": (0, 2**32 - 1),
    "int32_t": (-(2**31), 2**31 - 1),
    "uint64_t": (0, 2**64 - 1),
    "int64_t": (-(2**63), 2**63 - 1),
}
PARAM_NAMES = ["COM_OF_LOSS_T", "MPC_XY_VEL_MAX", "MAV_SYS_ID", "NAV_DLL_ACT", "_HASH_CHECK"]


def _scalar(rng: random.Random, name: str, ftype: str, commands: Sequence[int]):
    if name == "target_system":
        return rng.choice([1, 1, 1, 0, 2, 255])
    if name == "target_component":
        return rng.choice([1, 1, 0, 190])
    if name == "command":
        return rng.choice(commands) if commands and rng.random() < 0.9 else rng.randrange(65536)
    if ftype in ("float", "double"):
        return rng.choice(FLOATS) if rng.random() < 0.5 else rng.uniform(-1e4, 1e4)
    lo, hi = INT_RANGE[ftype]
    return rng.choice([lo, hi, 0, 1]) if rng.random() < 0.5 else rng.randint(lo, hi)


def _value(rng: random.Random, name: str, ftype: str, length: int, commands: Sequence[int]):
    if ftype == "char":
        if name == "param_id" and rng.random() < 0.5:
            return rng.choice(PARAM_NAMES).encode()
        return bytes(rng.randrange(256) for _ in range(rng.randrange(length + 1)))
    if length:
        return [_scalar(rng, name, ftype, commands) for _ in range(length)]
    return _scalar(rng, name, ftype, commands)


def hostile(rng: random.Random, types: Sequence[type], commands: Sequence[int] = ()):
    """One message of a type from ``types``; ``command`` fields mostly from ``commands``."""
    cls = rng.choice(types)
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))  # wire order
    ftypes = dict(zip(cls.fieldnames, cls.fieldtypes, strict=True))
    return cls(*(_value(rng, f, ftypes[f], lengths[f], commands) for f in cls.fieldnames))


def damaged(rng: random.Random, frame: bytes) -> bytes:
    """The frame with flipped bits, cut short, wrapped in junk, or with a lying length byte."""
    data = bytearray(frame)
    how = rng.randrange(4)
    if how == 0:  # flipped bits
        for _ in range(rng.randint(1, 4)):
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
    elif how == 1:  # cut short
        del data[rng.randrange(1, len(data)) :]
    elif how == 2:  # junk around it
        data = bytearray(rng.randbytes(rng.randrange(8))) + data + rng.randbytes(rng.randrange(8))
    else:  # a length byte that lies
        data[1] = rng.randrange(256)
    return bytes(data)
