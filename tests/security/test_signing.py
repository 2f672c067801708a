"""Swarm bus signing: key files, refusals by reason and source, timestamps across restarts."""

from __future__ import annotations

import asyncio
import os

import numpy as np
import pytest

from companion.agent.swarm import SwarmBus, SwarmState
from companion.core.geodesy import DEFAULT_HOME
from companion.dialect import mavlink
from companion.link.signing import (
    KeyFileError,
    Signing,
    load_key,
    make_key_file,
    parse_key,
    wall_ticks,
)
from tests.agent.ports import free_port

KEY = bytes(range(1, 33))


def test_key_file_formats_and_modes(tmp_path) -> None:
    raw = tmp_path / "raw.key"
    raw.write_bytes(KEY)
    raw.chmod(0o600)
    assert load_key(raw) == KEY
    hexf = tmp_path / "hex.key"
    hexf.write_text(KEY.hex().upper() + "\n")
    hexf.chmod(0o400)
    assert load_key(hexf) == KEY
    raw.chmod(0o640)
    with pytest.raises(KeyFileError, match=r"group/others \(mode 0640\).*chmod 600"):
        load_key(raw)
    bad = tmp_path / "short.key"
    bad.write_bytes(b"abc")
    bad.chmod(0o600)
    with pytest.raises(KeyFileError, match="32 raw bytes or 64 hex"):
        load_key(bad)
    with pytest.raises(KeyFileError, match="all-zero"):
        parse_key(bytes(32))
    with pytest.raises(KeyFileError, match="not hexadecimal"):
        parse_key(b"g" * 64)
    with pytest.raises(KeyFileError, match="No such file"):
        load_key(tmp_path / "missing.key")
    made = make_key_file(tmp_path / "new.key")
    assert os.stat(made).st_mode & 0o777 == 0o600 and len(load_key(made)) == 32
    with pytest.raises(FileExistsError):
        make_key_file(made)


class Raw(asyncio.DatagramProtocol):
    def __init__(self) -> None:
        self.tr = None

    def send(self, data: bytes, port: int) -> None:
        self.tr.sendto(data, ("127.0.0.1", port))


def frame(sysid: int, *, key: bytes | None = None, ts: int | None = None, v1: bool = False,
          north: float = 0.0) -> bytes:  # fmt: skip
    c = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=191)
    if key is not None:
        c.signing.secret_key, c.signing.sign_outgoing = key, True
        c.signing.timestamp = ts if ts is not None else wall_ticks()
    lat, lon, alt = DEFAULT_HOME.to_int7(np.array([north, 0.0, -10.0]))
    m = c.global_position_int_encode(0, lat, lon, int(alt * 1000), 10000, 0, 0, 0, 65535)
    return m.pack(c, force_mavlink1=v1)


async def test_signed_bus_refuses_and_counts_each_kind_per_source(tmp_path) -> None:
    key_file = tmp_path / "swarm.key"
    key_file.write_bytes(KEY)
    key_file.chmod(0o600)
    pa, pb = free_port(22700, 22799), free_port(22700, 22799)
    a = await SwarmBus(1, DEFAULT_HOME, port=pa, peers=[("127.0.0.1", pb)], roster=[1, 2, 3],
                       signing=Signing.from_key_file(key_file, sysid=1)).start()  # fmt: skip
    b = await SwarmBus(2, DEFAULT_HOME, port=pb, peers=[("127.0.0.1", pa)], roster=[1, 2, 3],
                       signing=Signing.from_key_file(key_file, sysid=2)).start()  # fmt: skip
    loop = asyncio.get_running_loop()
    raw = Raw()
    raw.tr, _ = await loop.create_datagram_endpoint(lambda: raw, local_addr=("127.0.0.1", 0))
    try:
        a.publish(SwarmState(1, np.array([1.0, 2.0, -10.0]), np.zeros(3)), force=True)
        for _ in range(100):
            if 1 in b.neighbours and b.neighbours[1].t_pos > -np.inf:
                break
            await asyncio.sleep(0.02)
        assert b.neighbours[1].pos == pytest.approx([1.0, 2.0, -10.0], abs=0.03)
        good = frame(3, key=KEY)
        raw.send(good, pb)  # a signed frame from vehicle 3: accepted
        raw.send(good, pb)  # the same frame again: replayed
        raw.send(frame(3, key=KEY, ts=1), pb)  # a new stream from 2015: too old, replayed
        raw.send(frame(3), pb)  # unsigned
        raw.send(frame(3, key=bytes(range(2, 34))), pb)  # signed with another key
        raw.send(frame(3, v1=True), pb)  # MAVLink 1
        # a forged far-future timestamp must not lock the real sender out (pymavlink bug)
        raw.send(frame(1, key=bytes(range(2, 34)), ts=wall_ticks() + 10**12), pb)
        await asyncio.sleep(0.3)
        r = b.rejections.summary()
        assert r["by_source"]["3"] == {
            "bad_signature": 1, "mavlink1": 1, "replayed": 2, "unsigned": 1,
        }  # fmt: skip
        assert r["by_source"]["1"] == {"bad_signature": 1}
        assert 3 in b.neighbours and b.neighbours[3].t_pos > -np.inf
        t1 = b.neighbours[1].t_pos
        a.publish(SwarmState(1, np.array([1.5, 2.0, -10.0]), np.zeros(3)), force=True)
        for _ in range(100):
            if b.neighbours[1].t_pos > t1:
                break
            await asyncio.sleep(0.02)
        assert b.neighbours[1].pos[0] == pytest.approx(1.5, abs=0.03)  # still heard
    finally:
        await a.close()
        await b.close()
        raw.tr.close()


def test_timestamps_persist_so_a_restart_refuses_replays(tmp_path) -> None:
    key_file = tmp_path / "k"
    key_file.write_bytes(KEY)
    key_file.chmod(0o600)
    clock = [1.7e9]
    s1 = Signing.from_key_file(key_file, sysid=2, wallclock=lambda: clock[0])
    rx = s1.codec(2, 191)
    captured = frame(3, key=KEY, ts=wall_ticks(lambda: clock[0]))
    assert [m.get_type() for m in rx.parse_buffer(captured)] == ["GLOBAL_POSITION_INT"]
    s1.persist()
    state = tmp_path / "k.2.timestamp"
    assert state.exists() and state.stat().st_mode & 0o777 == 0o600
    # restart (same wall clock, e.g. a reboot without RTC): the captured frame stays refused
    s2 = Signing.from_key_file(key_file, sysid=2, wallclock=lambda: clock[0])
    assert s2.state.timestamp > s1.state.timestamp
    rx2 = s2.codec(2, 191)
    out = rx2.parse_buffer(captured)
    assert [m.get_type() for m in out] == ["BAD_DATA"] and rx2.last_refusal == "replayed"
    # a torn state file: start a minute ahead instead of trusting nothing
    state.write_text("{not json")
    s3 = Signing.from_key_file(key_file, sysid=2, wallclock=lambda: clock[0])
    assert s3.state.timestamp >= wall_ticks(lambda: clock[0]) + 6000 * 1000
