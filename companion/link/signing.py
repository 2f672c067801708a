"""MAVLink 2 message signing for links whose both ends we own (the swarm bus).

pymavlink does the cryptography (SHA-256 based, 48-bit signatures); this module keeps the
key and the timestamps as the MAVLink signing spec asks:
- the key file holds 32 raw bytes or 64 hex characters and must not be readable by group or
  others (``chmod 600``); an all-zero key (which means "signing off") is refused;
- timestamps count 10 µs since 2015-01-01 UTC, never go backwards, and are persisted beside
  the key (``KEY.timestamp``, every second and at close) together with the newest accepted
  timestamp of every stream, so after a restart a replayed frame is still refused;
- pymavlink records a stream's timestamp *before* it checks the signature, so one forged
  frame with a far-future timestamp would lock out the real sender: ``SigningCodec`` undoes
  that and records why a frame was refused (replayed / bad signature).
"""

from __future__ import annotations

import json
import logging
import os
import stat
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from companion.dialect import mavlink
from companion.link.rejections import Rejections

log = logging.getLogger(__name__)

KEY_LEN = 32
EPOCH_2015 = 1420070400.0
TICKS_PER_S = 100_000  # 10 µs units
PERSIST_EVERY_S = 1.0
NEW_STREAM_WINDOW = 6000 * 1000  # pymavlink's (and the spec's) one minute, in ticks
_MAX_STREAMS = 1024


class KeyFileError(ValueError):
    """A swarm key file that cannot be used; the message names the file and the fix."""


def parse_key(data: bytes, where: str = "key") -> bytes:
    """32 raw bytes, or 64 hex characters (surrounding whitespace allowed)."""
    if len(data) == KEY_LEN:
        key = bytes(data)
    else:
        text = data.strip()
        if len(text) != 2 * KEY_LEN:
            raise KeyFileError(
                f"{where}: expected 32 raw bytes or 64 hex characters, got {len(data)} bytes"
            )
        try:
            key = bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            raise KeyFileError(f"{where}: 64 characters but not hexadecimal") from None
    if not any(key):
        raise KeyFileError(f"{where}: an all-zero key disables signing; make a random key")
    return key


def load_key(path: str | os.PathLike[str]) -> bytes:
    """Read and check a key file: mode 0600 (or stricter), 32 bytes or 64 hex characters."""
    p = Path(path)
    try:
        st = p.stat()
    except OSError as exc:
        raise KeyFileError(f"swarm key file {p}: {exc.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise KeyFileError(f"swarm key file {p}: not a regular file")
    if st.st_mode & 0o077:
        raise KeyFileError(
            f"swarm key file {p} is readable or writable by group/others "
            f"(mode {stat.S_IMODE(st.st_mode):04o}); run: chmod 600 {p}"
        )
    if st.st_size > 4096:
        raise KeyFileError(f"swarm key file {p}: {st.st_size} bytes is not a key")
    return parse_key(p.read_bytes(), f"swarm key file {p}")


def make_key_file(path: str | os.PathLike[str]) -> Path:
    """A new random 32-byte key, created with mode 0600 (never overwrites a file)."""
    p = Path(path)
    fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(os.urandom(KEY_LEN))
    return p


def wall_ticks(wallclock: Callable[[], float] = time.time) -> int:
    return max(0, int((wallclock() - EPOCH_2015) * TICKS_PER_S))


class SigningCodec(mavlink.MAVLink):
    """pymavlink's codec with the stream-table fix and the reason of the last refusal."""

    last_refusal = ""

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        sg = self.signing
        key = (msgbuf[-13], srcSystem, srcComponent)
        had = sg.stream_timestamps.get(key)
        tlow, thigh = self.mav_sign_unpacker.unpack(msgbuf[-12:-6])
        ts = tlow + (thigh << 32)
        old = (had is not None and ts <= had) or (
            had is None and ts + NEW_STREAM_WINDOW < sg.timestamp
        )
        ok = super().check_signature(msgbuf, srcSystem, srcComponent)
        if not ok:
            if had is None:
                sg.stream_timestamps.pop(key, None)
            else:
                sg.stream_timestamps[key] = had
            self.last_refusal = "replayed" if old else "bad_signature"
        elif len(sg.stream_timestamps) > _MAX_STREAMS:  # bounded: drop the oldest streams
            for k, _ in sorted(sg.stream_timestamps.items(), key=lambda kv: kv[1])[:256]:
                del sg.stream_timestamps[k]
        return ok


class Signing:
    """One key and its timestamp state, shared by a link's send and receive codecs."""

    def __init__(
        self,
        key: bytes,
        *,
        state_path: str | os.PathLike[str] | None = None,
        link_id: int = 0,
        wallclock: Callable[[], float] = time.time,
    ) -> None:
        self.key = parse_key(key)
        self.wallclock = wallclock
        self.state_path = Path(state_path) if state_path is not None else None
        st = self.state = mavlink.MAVLinkSigning()
        st.secret_key = self.key
        st.sign_outgoing = True
        st.link_id = link_id & 0xFF
        st.allow_unsigned_callback = None  # nothing unsigned is accepted
        st.timestamp = wall_ticks(wallclock)
        self._restore()
        self._last_persist = -float("inf")
        self._persist_warned = False

    @classmethod
    def from_key_file(
        cls, path: str | os.PathLike[str], *, sysid: int | None = None, **kw: Any
    ) -> Signing:
        """The key of a file; timestamps kept beside it (``KEY.timestamp`` or, when several
        agents share one key file on a machine, ``KEY.<sysid>.timestamp``)."""
        p = Path(path)
        tag = f".{sysid}" if sysid is not None else ""
        return cls(load_key(p), state_path=p.with_name(f"{p.name}{tag}.timestamp"), **kw)

    # --- codecs ----------------------------------------------------------------------------
    def codec(self, sysid: int, compid: int) -> SigningCodec:
        c = SigningCodec(None, srcSystem=sysid, srcComponent=compid)
        c.robust_parsing = True
        c.signing = self.state
        return c

    def attach(self, codec: mavlink.MAVLink) -> None:
        codec.signing = self.state

    def before_send(self) -> None:
        """Timestamps follow the wall clock (10 µs) and never go backwards."""
        st = self.state
        now = wall_ticks(self.wallclock)
        if now > st.timestamp:
            st.timestamp = now

    def classify(self, frame: bytes, parser: Any) -> str:
        """Why a frame that pymavlink refused with 'Invalid signature' was refused."""
        if frame[:1] == b"\xfe":
            return "mavlink1"
        if len(frame) < 3 or not frame[2] & mavlink.MAVLINK_IFLAG_SIGNED:
            return "unsigned"
        return getattr(parser, "last_refusal", "") or "bad_signature"

    # --- persistence -----------------------------------------------------------------------
    def _restore(self) -> None:
        p = self.state_path
        if p is None or not p.exists():
            return
        try:
            d = json.loads(p.read_text())
            margin = int(PERSIST_EVERY_S * TICKS_PER_S)  # what may have been used since
            self.state.timestamp = max(self.state.timestamp, int(d["timestamp"]) + margin)
            for link_id, sysid, compid, ts in d.get("streams", [])[:_MAX_STREAMS]:
                k = (int(link_id) & 0xFF, int(sysid) & 0xFF, int(compid) & 0xFF)
                self.state.stream_timestamps[k] = int(ts) + margin
        except (OSError, ValueError, KeyError, TypeError) as exc:
            # a torn state file must not open a replay window: start one minute ahead
            log.warning("signing state %s unreadable (%s); timestamps start 60 s ahead", p, exc)
            self.state.timestamp += NEW_STREAM_WINDOW

    def maybe_persist(self, mono_now: float) -> None:
        if mono_now - self._last_persist >= PERSIST_EVERY_S:
            self._last_persist = mono_now
            self.persist()

    def persist(self) -> None:
        p = self.state_path
        if p is None:
            return
        st = self.state
        d = {
            "timestamp": st.timestamp,
            "streams": [[k[0], k[1], k[2], v] for k, v in st.stream_timestamps.items()],
        }
        tmp = p.with_name(p.name + ".tmp")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            with os.fdopen(fd, "w") as f:
                json.dump(d, f)
            os.replace(tmp, p)
        except OSError as exc:
            if not self._persist_warned:
                self._persist_warned = True
                log.warning("cannot persist signing timestamps to %s: %s", p, exc)


def count_refusal(rej: Rejections, signing: Signing | None, frame: bytes, parser: Any) -> bool:
    """Count a BAD_DATA frame if it was a signing refusal; True when it was one."""
    if signing is None or len(frame) < 6:
        return False
    reason = signing.classify(frame, parser)
    sysid = frame[3] if frame[0] == 0xFE else frame[5] if len(frame) > 5 else None
    rej.add(reason, sysid)
    return True
