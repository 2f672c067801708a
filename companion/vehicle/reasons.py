"""What the autopilot said around a refusal: STATUSTEXT (chunks joined) and EVENT messages.

PX4 answers a refused command with a bare MAV_RESULT; its reason travels separately, as a
STATUSTEXT (long ones split into 50-byte chunks sharing an ``id``, in ``chunk_seq`` order) and,
for the health and arming checks, as EVENT messages of the events protocol (reference 10.1,
10.2). ``Reasons`` owns that state: it is fed every message of one vehicle by the link, keeps
the last few seconds of words, and answers "what was said within ``window_s`` of this ACK?".
The words are decoded with the shared event table (``companion.dialect.px4_events``); an
unknown event keeps its id and raw arguments.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from companion.clock import Clock
from companion.dialect import mavlink, px4_events

WINDOW_S = 0.5  # words that belong to an ACK arrive within this of it (PX4: a few ms)
CHUNK_BYTES = 50  # STATUSTEXT text field; a shorter (NUL-terminated) chunk is the last one
_SEVERITY = px4_events.LOG_LEVELS[:8]  # MAV_SEVERITY 0..7 use the same names
_PROTOCOL_LEVELS = ("protocol", "disabled")  # events meant for the GCS's state, not the pilot


@dataclass(frozen=True)
class Said:
    """One thing the autopilot said: a (joined) STATUSTEXT or a decoded EVENT."""

    t: float
    source: str  # "STATUSTEXT" | "EVENT"
    text: str
    level: str  # emergency .. debug (protocol for the events' summaries)
    name: str = ""  # event name (or "0x<id>" when unknown); "" for STATUSTEXT
    event_id: int | None = None
    args: dict[str, float | int] = field(default_factory=dict)
    known: bool = True

    @property
    def for_pilot(self) -> bool:
        """Worth showing a pilot: not a protocol-level summary (unknown events always are)."""
        return not self.known or self.level not in _PROTOCOL_LEVELS

    def __str__(self) -> str:
        if self.source == "EVENT":
            return f'EVENT {self.name} "{self.text}" ({self.level})'
        return f'"{self.text}" (STATUSTEXT {self.level})'


def _text(raw: Any) -> str:
    if isinstance(raw, bytes | bytearray):
        raw = bytes(raw).split(b"\0", 1)[0].decode("utf-8", "replace")
    return str(raw).split("\0", 1)[0]


@dataclass
class _Pending:
    t: float
    severity: int
    chunks: dict[int, str]


class Reasons:
    """Recent STATUSTEXTs and EVENTs of one vehicle (``feed`` every message from it)."""

    def __init__(self, clock: Clock, *, keep_s: float = 30.0, maxlen: int = 256) -> None:
        self.clock, self.keep_s = clock, keep_s
        self.said: deque[Said] = deque(maxlen=maxlen)
        self._chunks: dict[int, _Pending] = {}
        self._event_seqs: deque[int] = deque(maxlen=64)  # duplicates (re-sent on request) dropped

    # --- input ------------------------------------------------------------------------
    def feed(self, msg: Any) -> None:
        mid = msg.get_msgId()
        if mid == mavlink.MAVLINK_MSG_ID_STATUSTEXT:
            self._statustext(msg)
        elif mid == mavlink.MAVLINK_MSG_ID_EVENT:
            self._event(msg)

    def _statustext(self, m: Any) -> None:
        now = self.clock.now()
        self._flush_stale(now)
        text = _text(m.text)
        sid = int(getattr(m, "id", 0) or 0)
        last = len(text.encode("utf-8", "replace")) < CHUNK_BYTES
        if sid == 0:
            self._add_text(now, m.severity, text)
            return
        p = self._chunks.setdefault(sid, _Pending(now, m.severity, {}))
        p.chunks[int(getattr(m, "chunk_seq", 0))] = text
        if last:
            self._chunks.pop(sid)
            self._add_text(p.t, p.severity, _join(p.chunks))

    def _flush_stale(self, now: float) -> None:
        """A chunk run whose last chunk never came (lost) is kept as what did arrive."""
        for sid, p in list(self._chunks.items()):
            if now - p.t > WINDOW_S:
                del self._chunks[sid]
                self._add_text(p.t, p.severity, _join(p.chunks))

    def _add_text(self, t: float, severity: int, text: str) -> None:
        text = text.rstrip()  # PX4 ends every text in a tab
        level = _SEVERITY[severity] if 0 <= severity < len(_SEVERITY) else f"severity {severity}"
        self.said.append(Said(t, "STATUSTEXT", text, level))

    def _event(self, m: Any) -> None:
        seq = int(m.sequence)
        if seq in self._event_seqs:
            return
        self._event_seqs.append(seq)
        d = px4_events.decode(int(m.id), bytes(m.arguments), int(m.log_levels))
        self.said.append(
            Said(self.clock.now(), "EVENT", d.text, d.level, d.name, d.id, d.args, d.known)
        )

    # --- queries ------------------------------------------------------------------------
    def between(self, t0: float, t1: float, *, pilot_only: bool = True) -> list[Said]:
        self._flush_stale(self.clock.now())
        out = [s for s in self.said if t0 <= s.t <= t1 and (s.for_pilot or not pilot_only)]
        return sorted(out, key=lambda s: s.t)

    async def around(self, t: float, window_s: float = WINDOW_S) -> list[Said]:
        """What was said within ``window_s`` of time ``t`` (waits until ``t + window_s``)."""
        await self.clock.sleep_until(t + window_s)
        return self.between(t - window_s, t + window_s)

    def recent(self, seconds: float) -> list[Said]:
        now = self.clock.now()
        return self.between(now - seconds, now)


def _join(chunks: dict[int, str]) -> str:
    if not chunks:
        return ""
    top = max(chunks)
    return "".join(chunks.get(i, "…") for i in range(top + 1))


def describe_said(said: list[Said], window_s: float = WINDOW_S) -> str:
    """'PX4 said: ...' or, when nothing came, says so (never an empty reason)."""
    if not said:
        return f"PX4 sent no STATUSTEXT or EVENT within {window_s:g} s of its answer"
    return "PX4 said: " + "; ".join(str(s) for s in said)


def attach(link: Any, sysid: int) -> tuple[Reasons, Callable[[], None]]:
    """A ``Reasons`` fed by every message of ``sysid`` on ``link``; returns it and a remover."""
    r = Reasons(link.clock)
    return r, link.add_handler(r.feed, sysid)
