"""A MAVLink 2 link over any transport: codec, routing by sysid, heartbeat, link-loss detection.

One ``MavLink`` is a small router endpoint: it remembers which transport address each
remote sysid speaks from and sends messages addressed to that sysid only there, so several
vehicles can share one link. Whole datagrams go through ``parse_buffer`` (never byte at a
time; ``companion.dialect.datagram`` splits plain datagrams without pymavlink's state
machine); on datagram links a truncated tail is dropped so it cannot swallow the next
datagram. Garbage is counted, never raised.

Nothing from the network is trusted: each sysid is pinned to the address it was first heard
from (``AddressPins``: a forged HEARTBEAT from elsewhere cannot redirect our sends), the
transport learns only senders of valid frames, an optional ``accept`` filter refuses frames
before they are dispatched, and with ``signing`` every frame out is signed and every unsigned,
badly signed, replayed or MAVLink 1 frame in is refused. Refusals are counted in
``rejections`` by reason and claimed sysid.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from companion.clock import Clock, MonotonicClock
from companion.dialect import datagram, mavlink
from companion.dialect.framing import Framer
from companion.link.pinning import AddressPins
from companion.link.rejections import Rejections
from companion.link.signing import Signing, count_refusal
from companion.link.transports import Transport, make_transport

log = logging.getLogger(__name__)

MAV_COMP_ID_ONBOARD_COMPUTER = 191
_BAD_TYPES = (mavlink.MAVLink_bad_data, mavlink.MAVLink_unknown)
Handler = Callable[[Any], None]
Accept = Callable[[Any, Any], str | None]  # (msg, addr) -> None to accept, or a refusal reason
RawHook = Callable[[bytes, str, int], None]  # (packet bytes, "rx"/"tx", remote or own sysid)


@dataclass
class LinkStats:
    rx_packets: int = 0
    rx_bad: int = 0
    rx_bytes: int = 0
    tx_packets: int = 0
    tx_bytes: int = 0


@dataclass
class RemoteSystem:
    """What the link knows about one remote sysid (from its HEARTBEATs)."""

    sysid: int
    compid: int = 0
    mav_type: int = 0
    autopilot: int = 0
    last_heartbeat: float = float("-inf")
    last_message: float = float("-inf")
    alive: bool = False
    addr: Any = None
    heartbeat: Any = None
    times_lost: int = field(default=0)


def new_codec(sysid: int, compid: int) -> mavlink.MAVLink:
    codec = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    codec.robust_parsing = True
    return codec


class MavLink:
    """MAVLink 2 endpoint with our own sysid/compid (companion default compid 191)."""

    def __init__(
        self,
        transport: Transport | str,
        *,
        sysid: int = 1,
        compid: int = MAV_COMP_ID_ONBOARD_COMPUTER,
        clock: Clock | None = None,
        heartbeat_hz: float = 1.0,
        mav_type: int = mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
        link_timeout_s: float = 3.0,
        signing: Signing | None = None,
        accept: Accept | None = None,
        mavlink2_only: bool = False,
    ) -> None:
        if not 1 <= sysid <= 255:
            raise ValueError(f"sysid must be 1..255, got {sysid}")
        if not 0 <= compid <= 255:
            raise ValueError(f"compid must be 0..255, got {compid}")
        self.transport = make_transport(transport) if isinstance(transport, str) else transport
        self.sysid, self.compid = sysid, compid
        self.clock: Clock = clock or MonotonicClock()
        self.heartbeat_hz = heartbeat_hz
        self.mav_type = mav_type
        self.link_timeout_s = link_timeout_s
        self.codec = new_codec(sysid, compid)
        self._framer = Framer(self.codec)
        self.stats = LinkStats()
        self.systems: dict[int, RemoteSystem] = {}
        self.signing = signing
        self.accept = accept
        self.mavlink2_only = mavlink2_only
        self.pins = AddressPins(silence_s=link_timeout_s)
        self.rejections = Rejections()
        if signing is not None:
            signing.attach(self.codec)
            self._parser: mavlink.MAVLink = signing.codec(sysid, compid)
        else:
            self._parser = new_codec(sysid, compid)
        self._handlers: dict[int | None, list[Handler]] = {None: []}
        self._raw_hooks: list[RawHook] = []
        self._lost_listeners: list[Callable[[int, bool], None]] = []
        self._hb_waiters: list[tuple[int | None, asyncio.Future[int]]] = []
        self._tasks: list[asyncio.Task[None]] = []
        self.transport.on_receive = self._on_bytes
        self.started = False

    # --- lifecycle -----------------------------------------------------------------
    async def start(self) -> MavLink:
        if self.started:
            return self
        await self.transport.open()
        loop = asyncio.get_running_loop()
        if self.heartbeat_hz > 0:
            self._tasks.append(loop.create_task(self._heartbeat_loop()))
        self._tasks.append(loop.create_task(self._watchdog_loop()))
        self.started = True
        return self

    async def close(self) -> None:
        for t in self._tasks:
            t.cancel()
        for t in self._tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await t
        self._tasks.clear()
        if self.signing is not None:
            self.signing.persist()
        self.transport.close()
        for _, fut in self._hb_waiters:
            if not fut.done():
                fut.cancel()
        self._hb_waiters.clear()
        self.started = False

    async def __aenter__(self) -> MavLink:
        return await self.start()

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    # --- subscriptions -----------------------------------------------------------------
    def add_handler(self, fn: Handler, sysid: int | None = None) -> Callable[[], None]:
        """Call ``fn(msg)`` for every message (from ``sysid`` only, if given); returns a remover."""
        self._handlers.setdefault(sysid, []).append(fn)

        def remove() -> None:
            with contextlib.suppress(ValueError):
                self._handlers.get(sysid, []).remove(fn)

        return remove

    def add_raw_hook(self, fn: RawHook) -> Callable[[], None]:
        """Every packet in and out as raw bytes (for .tlog writers)."""
        self._raw_hooks.append(fn)
        return lambda: self._raw_hooks.remove(fn) if fn in self._raw_hooks else None

    def on_link_change(self, fn: Callable[[int, bool], None]) -> None:
        """``fn(sysid, alive)`` when a remote system is lost (no HEARTBEAT) or comes back."""
        self._lost_listeners.append(fn)

    def alive(self, sysid: int) -> bool:
        s = self.systems.get(sysid)
        return bool(s and s.alive)

    async def wait_heartbeat(self, sysid: int | None = None, timeout: float = 5.0) -> int:
        """Wait for a HEARTBEAT (from ``sysid`` or anyone but ourselves); returns its sysid."""
        for s in self.systems.values():
            if s.alive and (sysid is None or s.sysid == sysid):
                return s.sysid
        fut: asyncio.Future[int] = asyncio.get_running_loop().create_future()
        entry = (sysid, fut)
        self._hb_waiters.append(entry)
        try:
            return await asyncio.wait_for(fut, timeout)
        except TimeoutError:
            who = f"sysid {sysid}" if sysid is not None else "any system"
            raise TimeoutError(f"no HEARTBEAT from {who} within {timeout} s") from None
        finally:
            with contextlib.suppress(ValueError):
                self._hb_waiters.remove(entry)

    # --- send --------------------------------------------------------------------------
    def send(self, msg: Any) -> bytes:
        """Pack with our ids and send: to the sender address of ``target_system`` if known."""
        if self.signing is not None:
            self.signing.before_send()
        buf = self._framer.pack(msg)  # pymavlink's bytes, its sequence counter
        target = getattr(msg, "target_system", 0)
        addr = None
        if target:
            s = self.systems.get(target)
            if s is not None:
                addr = s.addr
        self.transport.send(buf, addr)
        self.stats.tx_packets += 1
        self.stats.tx_bytes += len(buf)
        for hook in self._raw_hooks:
            hook(buf, "tx", self.sysid)
        return buf

    def send_heartbeat(self) -> None:
        self.send(
            self.codec.heartbeat_encode(
                self.mav_type, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE
            )
        )

    # --- receive -----------------------------------------------------------------------
    def _on_bytes(self, data: bytes, addr: Any) -> None:
        self.stats.rx_bytes += len(data)
        parser = self._parser
        try:
            msgs = datagram.parse_buffer(parser, data)
        except Exception:  # robust_parsing should prevent this; never let bytes crash us
            self.stats.rx_bad += 1
            msgs = None
            self._reset_parser()
        if self.transport.is_datagram and parser.buf_len():
            # UDP never splits a frame across datagrams: a tail is a truncated frame, and
            # keeping it would swallow the next sender's datagram.
            self.stats.rx_bad += 1
            self._reset_parser()
        if not msgs:
            return
        now = self.clock.now()
        for msg in msgs:
            if isinstance(msg, _BAD_TYPES):  # neither has subclasses: same as a type() check
                reason = getattr(msg, "reason", "")
                if "signature" in reason and count_refusal(
                    self.rejections, self.signing, bytes(msg.data), self._parser
                ):
                    continue
                self.stats.rx_bad += 1
                continue
            self._dispatch(msg, addr, now)

    def _reset_parser(self) -> None:
        p = self._parser
        p.buf = bytearray()
        p.buf_index = 0
        p.expected_length = mavlink.HEADER_LEN_V1 + 2
        p.have_prefix_error = False

    def _dispatch(self, msg: Any, addr: Any, now: float) -> None:
        src = msg.get_srcSystem()
        if src == self.sysid and msg.get_srcComponent() == self.compid:
            return  # our own echo
        if self.mavlink2_only and msg.get_msgbuf()[:1] == b"\xfe":
            self.rejections.add("mavlink1", src)
            return
        if self.accept is not None:
            why = self.accept(msg, addr)
            if why is not None:
                self.rejections.add(why, src)
                return
        if not self.pins.admit(src, addr, now, bool(getattr(msg, "_signed", False))):
            self.rejections.add("address", src)
            return
        self.transport.learn(addr, now)
        self.stats.rx_packets += 1
        s = self.systems.get(src)
        if s is None:
            s = self.systems[src] = RemoteSystem(src)
        s.addr = addr
        s.last_message = now
        if self._raw_hooks:
            raw = bytes(msg.get_msgbuf())
            for hook in self._raw_hooks:
                hook(raw, "rx", src)
        if msg.get_msgId() == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
            self._on_heartbeat(s, msg, now)
        for fn in self._handlers.get(src, ()):
            fn(msg)
        for fn in self._handlers[None]:
            fn(msg)

    def _on_heartbeat(self, s: RemoteSystem, msg: Any, now: float) -> None:
        # Several components may share a sysid; the autopilot (compid 1) or the first wins.
        if s.compid == 0 or msg.get_srcComponent() == 1 or s.compid == msg.get_srcComponent():
            s.compid = msg.get_srcComponent()
            s.mav_type, s.autopilot = msg.type, msg.autopilot
            s.heartbeat = msg
        s.last_heartbeat = now
        if not s.alive:
            s.alive = True
            for fn in self._lost_listeners:
                fn(s.sysid, True)
        for want, fut in list(self._hb_waiters):
            if not fut.done() and (want is None or want == s.sysid):
                fut.set_result(s.sysid)

    # --- background --------------------------------------------------------------------
    async def _heartbeat_loop(self) -> None:
        period = 1.0 / self.heartbeat_hz
        deadline = self.clock.now()
        while True:
            self.send_heartbeat()
            deadline += period
            now = self.clock.now()
            if deadline < now:  # we fell behind (suspended process): skip, never burst
                deadline = now + period
            await self.clock.sleep_until(deadline)

    async def _watchdog_loop(self) -> None:
        period = min(0.5, self.link_timeout_s / 4)
        while True:
            await self.clock.sleep(period)
            self.check_links()
            now = self.clock.now()
            self.transport.expire(now)
            if self.signing is not None:
                self.signing.maybe_persist(now)

    def check_links(self) -> None:
        now = self.clock.now()
        for s in self.systems.values():
            if s.alive and now - s.last_heartbeat > self.link_timeout_s:
                s.alive = False
                s.times_lost += 1
                log.warning(
                    "link to sysid %d lost (no HEARTBEAT for %.1f s)",
                    s.sysid,
                    now - s.last_heartbeat,
                )
                for fn in self._lost_listeners:
                    fn(s.sysid, False)


async def connect(url: str, **kwargs: Any) -> MavLink:
    """Open a link for a connection string: ``link = await connect("udpin://0.0.0.0:14540")``."""
    return await MavLink(url, **kwargs).start()
