"""One MAVLink link of a mock vehicle, without sockets.

Parses whole datagrams with pymavlink's ``parse_buffer`` (robust mode: bad bytes become
counted BAD_DATA, never exceptions; plain ones split by ``companion.dialect.datagram``),
frames outgoing messages with the link's own sequence counter, and packs queued frames into
datagrams the way PX4's UDP transport does (several messages per datagram, up to an MTU).
Replies go to whoever spoke last; before anyone has, to the configured peer on 127.0.0.1
(PX4 SITL's behaviour).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from companion.dialect import datagram
from companion.dialect import mavlink as mavlink2
from companion.dialect.framing import Framer, MessageSpec

from . import input_checks
from .streams import StreamScheduler

log = logging.getLogger(__name__)

Address = tuple[str, int]


def _allow_unsigned(mav, msgid: int) -> bool:
    return msgid == mavlink2.MAVLINK_MSG_ID_RADIO_STATUS


@dataclass
class LinkStats:
    rx_datagrams: int = 0
    rx_bytes: int = 0
    rx_messages: int = 0
    rx_bad: int = 0  # malformed bytes/frames (CRC errors, junk, truncated)
    tx_messages: int = 0
    tx_datagrams: int = 0


class VehicleLink:
    """A vehicle-side MAVLink channel ("onboard" or "gcs")."""

    def __init__(
        self,
        name: str,
        kind: str,
        sysid: int,
        compid: int,
        default_peer: Address,
        now: float,
        mtu: int = 1400,
        sitl_gcs_rates: bool = True,
        streaming: bool = True,
    ) -> None:
        self.name = name
        self.kind = kind
        self.default_peer = default_peer
        self.peer: Address | None = None
        self.mtu = mtu
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self.framer = Framer(self.mav)
        self.streams = StreamScheduler(kind, now, sitl_gcs_rates)
        self.streaming = streaming  # False: no periodic streams on this link (nobody listens)
        self.stats = LinkStats()
        self._frames: list[bytes] = []
        self._size = 0
        self._bad_logged = 0

    # -- signing ------------------------------------------------------------------------
    def set_signing(self, key: bytes | None, timestamp: int, link_id: int = 0) -> None:
        """MAVLink 2 signing (PX4 v1.17+): with a key, outgoing frames are signed and
        unsigned or badly signed incoming ones are rejected (RADIO_STATUS excepted)."""
        sg = self.mav.signing
        if key is None or not any(key):
            sg.secret_key = None
            sg.sign_outgoing = False
            sg.allow_unsigned_callback = None
            return
        sg.secret_key = bytes(key)
        sg.sign_outgoing = True
        sg.link_id = link_id
        sg.timestamp = max(int(timestamp), sg.timestamp)
        sg.allow_unsigned_callback = _allow_unsigned

    @property
    def signing(self) -> bool:
        return self.mav.signing.secret_key is not None

    @property
    def destination(self) -> Address:
        return self.peer if self.peer is not None else self.default_peer

    # -- receive ------------------------------------------------------------------------
    def parse(self, data: bytes, addr: Address | None) -> list[mavlink2.MAVLink_message]:
        st = self.stats
        st.rx_datagrams += 1
        st.rx_bytes += len(data)
        if addr is not None:
            self.peer = addr
        try:
            msgs = datagram.parse_buffer(self.mav, data) or []
        except Exception as exc:  # pymavlink can still raise on pathological input
            self._bad(f"parser error {exc!r}")
            self.mav.buf = bytearray()
            self.mav.buf_index = 0
            return []
        mav = self.mav
        if len(mav.buf) - mav.buf_index > 0:
            # UDP carries whole frames: a partial frame left over is junk, and keeping it
            # would swallow the start of the next datagram.
            self._bad(f"{len(mav.buf) - mav.buf_index} trailing bytes of a truncated frame")
            mav.buf = bytearray()
            mav.buf_index = 0
            mav.expected_length = mavlink2.HEADER_LEN_V1 + 2
            mav.have_prefix_error = False
        good: list[mavlink2.MAVLink_message] = []
        for m in msgs:
            mtype = m.get_type()
            if mtype == "BAD_DATA":
                self._bad(getattr(m, "reason", "bad data"))
            elif mtype.startswith("UNKNOWN_"):
                # an id outside the dialect: its CRC cannot be checked, PX4 drops it too
                self._bad(f"unknown message id ({mtype})")
            else:
                good.append(m)
        good = input_checks.drop_mavlink1(good, self._bad)
        st.rx_messages += len(good)
        return good

    def _bad(self, reason: str) -> None:
        self.stats.rx_bad += 1
        if self._bad_logged < 20:
            self._bad_logged += 1
            log.warning("link %s: malformed MAVLink input (%s)", self.name, reason)

    # -- send ---------------------------------------------------------------------------
    def send_payload(self, spec: MessageSpec, payload: bytes) -> None:
        f = self.framer.frame(spec, payload)
        self._frames.append(f)
        self._size += len(f)

    def send_message(self, msg: mavlink2.MAVLink_message) -> None:
        f = self.framer.pack_message(msg)
        self._frames.append(f)
        self._size += len(f)

    def pending(self) -> int:
        return len(self._frames)

    def drain(self) -> list[bytes]:
        """Queued frames packed into datagrams of at most ``mtu`` bytes."""
        frames = self._frames
        if not frames:
            return []
        self._frames = []
        size, self._size = self._size, 0
        self.stats.tx_messages += len(frames)
        if size <= self.mtu:
            self.stats.tx_datagrams += 1
            return [b"".join(frames)]
        out: list[bytes] = []
        cur: list[bytes] = []
        size = 0
        for f in frames:
            if size + len(f) > self.mtu and cur:
                out.append(b"".join(cur))
                cur, size = [], 0
            cur.append(f)
            size += len(f)
        if cur:
            out.append(b"".join(cur))
        self.stats.tx_datagrams += len(out)
        return out

    def discard(self) -> None:
        self._frames = []
        self._size = 0
