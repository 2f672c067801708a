"""Status reporting of the mock vehicle: STATUSTEXT, COMMAND_ACK and broadcasts on its links.

``Reporter`` owns the log of texts sent (``statustexts``, what tests assert on) and the
chunk id of long texts; every other part reports through it instead of touching links.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Mapping
from typing import Any

from companion.dialect import mavlink as M
from companion.dialect.framing import MessageSpec

from .link import VehicleLink
from .messages import S_COMMAND_ACK, S_STATUSTEXT
from .state import GCS_LINK, SEV_INFO, VehicleState

log = logging.getLogger("sitl_mock.vehicle")


class Reporter:
    """PX4's STATUSTEXT (trailing tab, chunked when long), ACKs and broadcasts."""

    def __init__(self, sysid: int, links: Mapping[str, VehicleLink], state: VehicleState) -> None:
        self.sysid = sysid
        self.links = links
        self._state = state
        self.statustexts: deque[tuple[float, int, str]] = deque(maxlen=200)
        self._statustext_id = 0
        self.mission_link: VehicleLink | None = None  # the link the last MISSION_* came in on

    def statustext(self, text: str, severity: int = SEV_INFO, now: float | None = None) -> None:
        """PX4 STATUSTEXT on every link: trailing tab, chunked (same id) when long."""
        t = self._state.now if now is None else now
        self.statustexts.append((t, severity, text))
        log.info("vehicle %d: %s", self.sysid, text)
        raw = (text + "\t").encode("utf-8", "replace")
        if len(raw) <= 50:
            chunks, sid = [raw], 0
        else:
            self._statustext_id = (self._statustext_id % 65535) + 1
            sid = self._statustext_id
            chunks = [raw[i : i + 50] for i in range(0, len(raw), 50)]
        for i, chunk in enumerate(chunks):
            payload = S_STATUSTEXT.payload((severity, chunk, sid, i))
            for lk in self.links.values():
                lk.send_payload(S_STATUSTEXT, payload)

    def ack(
        self, link: VehicleLink, msg: Any, command: int, result: int, progress: int = 0
    ) -> None:
        payload = S_COMMAND_ACK.payload(
            (command, result, progress, 0, msg.get_srcSystem(), msg.get_srcComponent())
        )
        link.send_payload(S_COMMAND_ACK, payload)

    def broadcast(self, msg: M.MAVLink_message) -> None:
        for lk in self.links.values():
            lk.send_message(msg)

    def broadcast_payload(self, out: tuple[MessageSpec, bytes] | None) -> None:
        if out is not None:
            for lk in self.links.values():
                lk.send_payload(*out)

    def mission_send(self, msg: M.MAVLink_message) -> None:
        """The mission server's output: to the link the transfer came in on."""
        link = self.mission_link or self.links[GCS_LINK]
        if isinstance(msg, M.MAVLink_statustext_message):
            self.statustexts.append((self._state.now, msg.severity, str(msg.text)))
        link.send_message(msg)
