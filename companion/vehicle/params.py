"""Parameter protocol client (PARAM_REQUEST_READ / PARAM_SET -> PARAM_VALUE) for ``Vehicle``.

The MAVLink parameter protocol answers a read and a write with the same PARAM_VALUE, which
carries no request id: a reply to an earlier, retried request that arrives late looks exactly
like the answer to this one. On a link whose round trip outlasts the retry timeout (300 ms of
latency each way against a 0.5 s timeout) every request is retried and every retry is
answered, so late replies are the rule. The client therefore keeps, per parameter, how many
replies to requests it has already settled may still arrive (``late``) and what the value was
when it last knew it:

- a set succeeds on the first PARAM_VALUE of the right type with the value it asked for;
- a different value while late replies are outstanding is one of them: it is counted off and
  the wait goes on (no retry spent);
- a different value with none outstanding is the vehicle's answer (PX4 answers a refused set
  with the value it kept): PARAM_SET is sent again at once, and after the last retry the
  set fails naming the value the vehicle echoed;
- no PARAM_VALUE within the timeout: PARAM_SET (or the read) is sent again, as the protocol
  says (https://mavlink.io/en/services/parameter.html).

A lost reply leaves ``late`` too high, which only costs a retry later; a duplicated one is
taken as an answer at worst, which costs a re-send. Neither can make a stale value succeed a
set, and a read only discards a value that differs from the one last known while replies
are outstanding.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from companion.dialect import mavlink
from companion.vehicle.errors import ParamError

if TYPE_CHECKING:
    from companion.vehicle.vehicle import Vehicle

MAV_PARAM_TYPE_INT32 = mavlink.MAV_PARAM_TYPE_INT32
MAV_PARAM_TYPE_REAL32 = mavlink.MAV_PARAM_TYPE_REAL32
LATE_MAX = 32  # outstanding replies remembered per parameter (lost ones never arrive)


def int32_to_param_float(value: int) -> float:
    """PX4 sends INT32 parameters byte-wise in the float field (MAVLink param bytewise)."""
    return struct.unpack("<f", struct.pack("<i", int(value)))[0]


def param_float_to_int32(value: float) -> int:
    return struct.unpack("<i", struct.pack("<f", float(value)))[0]


@dataclass
class ParamLedger:
    """What this client knows about each parameter across requests."""

    types: dict[str, int] = field(default_factory=dict)
    known: dict[str, int | float] = field(default_factory=dict)  # last value read or set
    late: dict[str, int] = field(default_factory=dict)  # replies still due to settled requests

    def settle(self, name: str, value: int | float, ptype: int, still_due: int) -> None:
        self.types[name], self.known[name] = ptype, value
        self.late[name] = min(LATE_MAX, still_due)


async def get_param(v: Vehicle, name: str, *, timeout_s: float, retries: int) -> int | float:
    """PARAM_REQUEST_READ by name until a PARAM_VALUE for it is taken as the answer."""
    pid = _wire_id(name)
    book = v.params
    late = book.late.get(name, 0)
    sent = 0
    with v.subscribe("PARAM_VALUE", maxsize=64) as sub:
        for _ in range(retries + 1):
            v.link.send(v.link.codec.param_request_read_encode(v.sysid, v.compid, pid, -1))
            sent += 1
            deadline = v.clock.now() + timeout_s
            while (m := await _next(v, sub, name, deadline)) is not None:
                value = decode_param(m)
                if late > 0 and name in book.known and not _same(value, book.known[name]):
                    late -= 1  # a reply to an earlier request, from before a change
                    continue
                book.settle(name, value, m.param_type, late + sent - 1)
                return value
    book.late[name] = min(LATE_MAX, late + sent)
    raise ParamError(f"sysid {v.sysid}: no PARAM_VALUE for {name!r} after {retries + 1} requests")


async def set_param(
    v: Vehicle,
    name: str,
    value: int | float,
    *,
    param_type: int | None,
    timeout_s: float,
    retries: int,
) -> None:
    """PARAM_SET; succeeds when the vehicle echoes this type and value (module docstring)."""
    book = v.params
    if param_type is None:
        param_type = book.types.get(name)
    if param_type is None:
        await get_param(v, name, timeout_s=timeout_s, retries=retries)
        param_type = book.types[name]
    wire, want = _encode(name, value, param_type)
    pid = _wire_id(name)
    late = book.late.get(name, 0)
    sent = 0
    echoed: int | float | None = None
    with v.subscribe("PARAM_VALUE", maxsize=64) as sub:
        for _ in range(retries + 1):
            v.link.send(v.link.codec.param_set_encode(v.sysid, v.compid, pid, wire, param_type))
            sent += 1
            deadline = v.clock.now() + timeout_s
            while (m := await _next(v, sub, name, deadline)) is not None:
                got = decode_param(m)
                if m.param_type == param_type and _same(got, want):
                    book.settle(name, want, param_type, late + sent - 1)
                    return
                if late > 0:
                    late -= 1  # a late reply to an earlier read or set
                    continue
                echoed = got  # the vehicle's answer: the value it kept; ask once more
                break
    book.late[name] = min(LATE_MAX, late + sent)
    if echoed is not None:
        raise ParamError(f"sysid {v.sysid}: {name} set to {value!r} but vehicle echoed {echoed!r}")
    raise ParamError(f"sysid {v.sysid}: no echo for PARAM_SET {name} after {retries + 1} tries")


def decode_param(m: Any) -> int | float:
    if m.param_type == MAV_PARAM_TYPE_INT32:
        return param_float_to_int32(m.param_value)
    return float(m.param_value)


def _encode(name: str, value: int | float, param_type: int) -> tuple[float, int | float]:
    """(wire float, the value the echo must carry) for a PARAM_SET."""
    if param_type == MAV_PARAM_TYPE_INT32:
        if isinstance(value, float) and not value.is_integer():
            raise ParamError(f"{name} is INT32; {value!r} is not an integer")
        return int32_to_param_float(int(value)), int(value)
    if param_type == MAV_PARAM_TYPE_REAL32:
        wire = float(value)
        return wire, struct.unpack("<f", struct.pack("<f", wire))[0]
    raise ParamError(f"{name}: parameter type {param_type} not supported (INT32 or REAL32)")


def _wire_id(name: str) -> bytes:
    pid = name.encode()[:16]
    if not pid:
        raise ParamError("parameter name is empty")
    return pid


def _same(a: int | float, b: int | float) -> bool:
    return a == b or (
        isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)
    )


async def _next(v: Vehicle, sub: Any, name: str, deadline: float) -> Any:
    """The next PARAM_VALUE for ``name`` before ``deadline`` (clock s), or None."""
    while (left := deadline - v.clock.now()) > 0:
        try:
            m = await sub.get(left)
        except TimeoutError:
            return None
        if _pid(m) == name:
            return m
    return None


def _pid(m: Any) -> str:
    pid = m.param_id
    if isinstance(pid, bytes):
        pid = pid.decode(errors="replace")
    return pid.rstrip("\x00")
