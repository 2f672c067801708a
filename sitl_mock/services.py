"""Small link-level services of the mock vehicle: GCS heartbeats, PING, TIMESYNC, signing,
event re-requests. Each is a handler of the vehicle's message table; ``LinkServices`` owns
nothing but the collaborators it answers with.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from typing import Any

from companion.dialect import mavlink as M

from .events import EventReporter
from .gcs_link import GcsLinkMonitor
from .link import VehicleLink
from .messages import S_TIMESYNC
from .state import TimeBase

log = logging.getLogger("sitl_mock.vehicle")


class LinkServices:
    """Answers the link-level messages that need no flight state."""

    def __init__(
        self,
        sysid: int,
        compid: int,
        links: Mapping[str, VehicleLink],
        time: TimeBase,
        events: EventReporter,
        gcs_link: GcsLinkMonitor,
        on_gcs_regained: Callable[[float], None],
    ) -> None:
        self.sysid = sysid
        self.compid = compid
        self.links = links
        self.time = time
        self.events = events
        self.gcs_link = gcs_link
        self.on_gcs_regained = on_gcs_regained

    def _addressed(self, msg: Any) -> bool:
        return bool(msg.target_system == self.sysid and msg.target_component in (self.compid, 0))

    def on_heartbeat(self, msg: Any, link: VehicleLink, now: float) -> None:
        if msg.type == M.MAV_TYPE_GCS and self.gcs_link.heartbeat(now):
            self.on_gcs_regained(now)

    def on_request_event(self, msg: Any, link: VehicleLink, now: float) -> None:
        if self._addressed(msg):
            self.events.handle_request(msg, link.send_message)

    def on_ping(self, msg: Any, link: VehicleLink, now: float) -> None:
        if msg.target_system == 0 and msg.target_component == 0:
            link.send_message(
                M.MAVLink_ping_message(
                    msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()
                )
            )

    def on_timesync(self, msg: Any, link: VehicleLink, now: float) -> None:
        """A TIMESYNC request (tc1 == 0): our boot-relative nanoseconds and theirs back."""
        if msg.tc1 == 0:
            link.send_payload(S_TIMESYNC, S_TIMESYNC.payload((self.time.boot_ns(now), msg.ts1)))

    def on_setup_signing(self, msg: Any, link: VehicleLink, now: float) -> None:
        if not self._addressed(msg):
            return
        key = bytes(msg.secret_key)
        for i, lk in enumerate(self.links.values()):
            lk.set_signing(key, msg.initial_timestamp, link_id=i)
        state = "enabled" if any(key) else "disabled"
        log.info("vehicle %d: MAVLink signing %s", self.sysid, state)
