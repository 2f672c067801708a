"""MAVLink link throughput: why datagram max_size, whole-datagram parsing and uvloop matter.

1. Receive: another process blasts GLOBAL_POSITION_INT datagrams at a ``MavLink`` on
   ``udpin://127.0.0.1``; messages decoded and dispatched per second, for asyncio with its
   default 256 KiB datagram buffer, asyncio with our 2048-byte buffer, and uvloop.
2. Parse: whole datagrams through ``companion.dialect.datagram.parse_buffer`` (frames split by
   their length bytes) and pymavlink's ``parse_buffer``, vs byte-at-a-time ``parse_char``.
3. Send: packed + sent SET_POSITION_TARGET_LOCAL_NED per second through ``MavLink.send``.

Shared 2-core machine: compare the ratios between rows, not the absolute numbers.
"""

from __future__ import annotations

import asyncio
import os
import platform
import socket
import subprocess
import sys
import textwrap
import time

from bench import results
from companion.dialect import datagram, mavlink
from companion.link.loop import uvloop_available
from companion.link.mavlink_link import MavLink

PORT = 31970  # bench ports: 31000-31999, outside the tests' 20000-29999
BLASTER = textwrap.dedent(
    """
    import socket, sys, time
    from companion.dialect import mavlink as m
    port, seconds = int(sys.argv[1]), float(sys.argv[2])
    mav = m.MAVLink(None, srcSystem=1, srcComponent=1)
    pkt = m.MAVLink_global_position_int_message(0, 473977420, 85455940, 498000, 10000, 1, 2, 3, 0).pack(mav)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    end = time.perf_counter() + seconds
    sent = 0
    while time.perf_counter() < end:
        for _ in range(64):
            try:
                s.sendto(pkt, ("127.0.0.1", port)); sent += 1
            except OSError:
                pass
        time.sleep(0)
    print(sent)
    """
)


async def receive_rate(
    max_size: int | None, raw: bool, seconds: float = 2.0
) -> tuple[float, float]:
    """Messages (or, with ``raw``, bare datagrams before any parsing) handled per second."""
    link = await MavLink(f"udpin://127.0.0.1:{PORT}", sysid=250, heartbeat_hz=0).start()
    tr = link.transport._transport  # type: ignore[attr-defined]
    if max_size is not None and hasattr(tr, "max_size"):
        tr.max_size = max_size
    count = 0

    def on(*_a) -> None:
        nonlocal count
        count += 1

    if raw:
        link.transport.on_receive = on
    else:
        link.add_handler(on)
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-c", BLASTER, str(PORT), str(seconds), stdout=subprocess.PIPE
    )
    await asyncio.sleep(0.3)
    c0, t0 = count, time.perf_counter()
    await asyncio.sleep(seconds - 0.6)
    rate = (count - c0) / (time.perf_counter() - t0)
    out, _ = await proc.communicate()
    sent = int(out.decode().strip() or 0)
    await link.close()
    return rate, sent / seconds


def parse_rates(n: int = 20000) -> tuple[float, float, float]:
    enc = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    pkts = [
        mavlink.MAVLink_global_position_int_message(i, 473977420, 85455940, 1, 2, 3, 4, 5, 0).pack(
            enc
        )
        for i in range(n)
    ]
    p = mavlink.MAVLink(None)
    p.robust_parsing = True
    t0 = time.perf_counter()
    for b in pkts:
        p.parse_buffer(b)
    whole = n / (time.perf_counter() - t0)
    p = mavlink.MAVLink(None)
    p.robust_parsing = True
    t0 = time.perf_counter()
    for b in pkts:
        datagram.parse_buffer(p, b)
    split = n / (time.perf_counter() - t0)
    p = mavlink.MAVLink(None)
    p.robust_parsing = True
    m = n // 4
    t0 = time.perf_counter()
    for b in pkts[:m]:
        for i in range(len(b)):
            p.parse_char(b[i : i + 1])
    bytewise = m / (time.perf_counter() - t0)
    return split, whole, bytewise


async def send_rate(n: int = 20000) -> float:
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", PORT + 1))
    link = await MavLink(f"udpout://127.0.0.1:{PORT + 1}", sysid=1, heartbeat_hz=0).start()
    c = link.codec
    t0 = time.perf_counter()
    for i in range(n):
        link.send(
            c.set_position_target_local_ned_encode(
                i, 1, 1, 1, 1479, 0, 0, 0, 1.0, 2.0, 0.5, 0, 0, 0, 0, 0
            )
        )
    rate = n / (time.perf_counter() - t0)
    await link.close()
    sink.close()
    return rate


def main() -> None:
    rec = results.recorder(__name__)
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    )
    print("\n1. receive + decode + dispatch, GLOBAL_POSITION_INT datagrams from another process")
    print(f"{'event loop':<36} {'datagrams/s':>11} {'msgs/s':>8} {'(offered/s)':>11}")
    rows = [
        ("asyncio, max_size 256 KiB (default)", 256 * 1024, False),
        ("asyncio, max_size 2048 (ours)", None, False),
    ]
    if uvloop_available():
        rows.append(("uvloop", None, True))
    for name, size, uv in rows:
        res = []
        for raw in (True, False):
            coro = receive_rate(size, raw)
            if uv:
                import uvloop

                res.append(uvloop.run(coro))
            else:
                res.append(asyncio.run(coro))
        print(f"{name:<36} {res[0][0]:>11.0f} {res[1][0]:>8.0f} {res[1][1]:>11.0f}")
        if size is None:  # our settings: can one process decode 100 vehicles' onboard streams?
            rec.record(
                f"decode_{'uvloop' if uv else 'asyncio'}",
                f"MavLink receive + decode + dispatch ({'uvloop' if uv else 'asyncio'})",
                res[1][0],
                "msgs/s",
                "GLOBAL_POSITION_INT datagrams from another process over loopback UDP",
                # PX4's onboard streams are ~395 msgs/s per vehicle (reference section 9)
                target=(">=", 100 * 395.0),
            )
    split, whole, bytewise = parse_rates()
    print("\n2. parsing (CPU only)")
    print(f"  datagram.parse_buffer (ours):  {split:>8.0f} msgs/s")
    print(f"  pymavlink parse_buffer:        {whole:>8.0f} msgs/s")
    print(
        f"  pymavlink parse_char per byte: {bytewise:>8.0f} msgs/s  ({whole / bytewise:.1f}x slower)"
    )
    print("\n3. pack + send SET_POSITION_TARGET_LOCAL_NED through MavLink.send")
    print(f"  {asyncio.run(send_rate()):>8.0f} msgs/s")  # fmt: skip


if __name__ == "__main__":
    main()
