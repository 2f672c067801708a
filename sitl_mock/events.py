"""PX4's events protocol, the sender's side: numbered EVENT messages and their resend buffer.

PX4 reports health, arming and flight events as EVENT (410) messages with a 16-bit sequence
number, broadcast unasked on every link; CURRENT_EVENT_SEQUENCE says which sequence is the
newest so a client can ask for what it missed (REQUEST_EVENT). PX4 keeps a small ring of
recent events for that: an event that fell out of it is answered with RESPONSE_EVENT_ERROR
(reason UNAVAILABLE). Names, texts and argument layouts come from the table both sides
share (``companion.dialect.px4_events``), so the agent decodes what the mock sends.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from companion.dialect import mavlink as M
from companion.dialect.px4_events import BY_NAME, pack_arguments

# log_levels = external level | internal level << 4 (0 emergency .. 8 protocol)
INFO = 0x66
WARNING = 0x44
ERROR = 0x33
CRITICAL_USER = 0x62  # critical for the user, info in the log (the refused arm)
PROTOCOL = 0x88  # summaries: data for the client, not text for a pilot

BUFFER_SIZE = 64


@dataclass
class SentEvent:
    """One EVENT as sent (kept for tests and the conformance report)."""

    time: float
    sequence: int
    name: str
    args: tuple[float | int, ...]
    log_levels: int


@dataclass
class EventReporter:
    """Owns the event sequence, the resend ring and the log of what was sent.

    ``broadcast(msg)`` puts a message on every link; ``boot_ms(now)`` is the vehicle's
    boot-relative clock for ``event_time_boot_ms``.
    """

    broadcast: Callable[[M.MAVLink_message], None]
    boot_ms: Callable[[float], int]
    capacity: int = BUFFER_SIZE
    next_sequence: int = 0
    _ring: deque[M.MAVLink_event_message] = field(default_factory=deque)
    sent: deque[SentEvent] = field(default_factory=lambda: deque(maxlen=500))

    def emit(self, name: str, *args: float | int, now: float, log_levels: int = INFO) -> None:
        """Send event ``name`` (from the shared table) with its arguments."""
        spec = BY_NAME[name]
        seq = self.next_sequence
        self.next_sequence = (seq + 1) & 0xFFFF
        msg = M.MAVLink_event_message(
            0, 0, spec.id, self.boot_ms(now), seq, log_levels, pack_arguments(spec, *args)
        )
        self._ring.append(msg)
        while len(self._ring) > self.capacity:
            self._ring.popleft()
        self.sent.append(SentEvent(now, seq, name, tuple(args), log_levels))
        self.broadcast(msg)

    @property
    def latest_sequence(self) -> int:
        """Sequence of the newest event (65535 before the first one)."""
        return (self.next_sequence - 1) & 0xFFFF

    def current_sequence_message(self) -> M.MAVLink_message:
        return M.MAVLink_current_event_sequence_message(self.latest_sequence, 0)

    def names(self) -> list[str]:
        return [e.name for e in self.sent]

    def handle_request(
        self, msg: M.MAVLink_request_event_message, reply: Callable[[M.MAVLink_message], None]
    ) -> None:
        """REQUEST_EVENT: resend first..last (inclusive, wrapping) from the ring, or say
        which is gone with RESPONSE_EVENT_ERROR and the oldest still available."""
        first, last = int(msg.first_sequence), int(msg.last_sequence)
        count = ((last - first) & 0xFFFF) + 1
        if count > self.capacity:  # more than the ring can ever hold: the front is gone
            count = self.capacity
            first = (last - count + 1) & 0xFFFF
        by_seq = {m.sequence: m for m in self._ring}
        oldest = self._ring[0].sequence if self._ring else self.next_sequence
        for k in range(count):
            seq = (first + k) & 0xFFFF
            found = by_seq.get(seq)
            if found is None:
                reply(
                    M.MAVLink_response_event_error_message(
                        msg.get_srcSystem(),
                        msg.get_srcComponent(),
                        seq,
                        oldest,
                        M.MAV_EVENT_ERROR_REASON_UNAVAILABLE,
                    )
                )
                return
            reply(found)
