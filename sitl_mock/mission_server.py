"""The vehicle side of the MAVLink mission protocol, as PX4's mavlink_mission.cpp behaves.

Sans-IO: ``handle(msg, now)`` takes parsed pymavlink messages, replies go out through the
``send`` callable as unpacked pymavlink message objects (the vehicle packs them on the link
they came from), and ``poll(now)`` drives the re-request (250 ms) and abort (5 s) timers.
No clock inside, so the same server runs in real time and in lockstep tests.

Missions (type 0), geofence (1) and rally points (2) are stored separately. An upload only
replaces the stored list when it completes with ACCEPTED; any failure or timeout leaves the
previous list as it was.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from companion.core.mission_item import (
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_RALLY,
    MissionItem,
)
from companion.dialect import mavlink as mavlink2
from sitl_mock import geofence, input_checks
from sitl_mock.mission_rules import (
    ACCEPTED,
    CMD_DO_JUMP,
    ERROR,
    FRAME_GLOBAL,
    FRAME_GLOBAL_INT,
    FRAME_GLOBAL_RELATIVE_ALT,
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    FRAME_MISSION,
    INT_GLOBAL_FRAMES,
    INVALID,
    INVALID_SEQUENCE,
    NO_SPACE,
    OPERATION_CANCELLED,
    UNSUPPORTED_FRAME,
    item_error,
    rally_error,
)
from sitl_mock.mission_rules import INVALID_PARAM1 as INVALID_PARAM1
from sitl_mock.mission_rules import UNSUPPORTED as UNSUPPORTED

log = logging.getLogger(__name__)

RETRY_TIMEOUT_S = 0.25  # MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT
PROTOCOL_TIMEOUT_S = 5.0  # MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT
MISSION_TYPE_ALL = 255
MISSION_TYPES = (MISSION_TYPE_MISSION, MISSION_TYPE_FENCE, MISSION_TYPE_RALLY)
COMP_ID_MISSIONPLANNER = 190

MISSION_MESSAGES = frozenset(
    {
        "MISSION_COUNT",
        "MISSION_ITEM_INT",
        "MISSION_ITEM",
        "MISSION_REQUEST_LIST",
        "MISSION_REQUEST_INT",
        "MISSION_REQUEST",
        "MISSION_CLEAR_ALL",
        "MISSION_SET_CURRENT",
        "MISSION_ACK",
    }
)

IDLE = "idle"
GETLIST = "getlist"  # receiving an upload
SENDLIST = "sendlist"  # serving a download

MAV_SEVERITY_CRITICAL = 2
MAV_SEVERITY_INFO = 6


@dataclass
class _Transfer:
    """One upload or download in progress (PX4's _transfer_* members)."""

    kind: str  # GETLIST or SENDLIST
    mission_type: int
    partner: tuple[int, int]
    count: int
    seq: int = 0
    items: list[MissionItem] = field(default_factory=list)
    current_seq: int = -1
    last_sent: float = 0.0
    last_recv: float = 0.0


class MissionServer:
    """PX4's mission manager for one vehicle: upload, download, clear, set current."""

    def __init__(
        self,
        send: Callable[[mavlink2.MAVLink_message], None],
        sysid: int,
        compid: int,
        max_items: int = 500,
        on_change: Callable[[int, str], None] | None = None,
    ) -> None:
        if not 1 <= sysid <= 255 or not 0 <= compid <= 255:
            raise ValueError(f"sysid must be 1..255 and compid 0..255, got {sysid}/{compid}")
        if max_items < 0 or max_items > 65534:
            raise ValueError(f"max_items must be 0..65534, got {max_items}")
        self._send = send
        self.sysid = sysid
        self.compid = compid
        self.max_items = {t: max_items for t in MISSION_TYPES}
        self.on_change = on_change
        # Only used to build messages; packing (and its sequence numbers) is the vehicle's job.
        self._mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._lists: dict[int, list[MissionItem]] = {t: [] for t in MISSION_TYPES}
        self._versions: dict[int, int] = {t: 0 for t in MISSION_TYPES}
        self.version = 0
        self.current_seq = 0
        self.mission_state: int | None = None  # set by the vehicle from its executor
        self._int_mode = True
        self._xfer: _Transfer | None = None
        # Remember the last completed upload so a duplicate last item (lost ACK) is re-ACKed.
        self._last_upload: tuple[tuple[int, int], int, int] | None = None

    # ------------------------------------------------------------------ public state

    @property
    def state(self) -> str:
        return self._xfer.kind if self._xfer else IDLE

    @property
    def busy(self) -> bool:
        return self._xfer is not None

    def items(self, mission_type: int = MISSION_TYPE_MISSION) -> list[MissionItem]:
        if mission_type not in self._lists:
            raise ValueError(f"mission_type must be one of {MISSION_TYPES}, got {mission_type}")
        return list(self._lists[mission_type])

    def version_of(self, mission_type: int) -> int:
        """Increments each time the stored list of that type changes."""
        return self._versions[mission_type]

    @property
    def has_valid_mission(self) -> bool:
        """A non-empty mission whose DO_JUMP targets exist (PX4's feasibility basics)."""
        items = self._lists[MISSION_TYPE_MISSION]
        if not items:
            return False
        for it in items:
            if it.command == CMD_DO_JUMP and not (
                math.isfinite(it.param1) and 0 <= int(it.param1) < len(items)
            ):
                return False
        return True

    def set_current(self, seq: int) -> bool:
        """Set the stored current mission item (no message sent); False if out of range."""
        if not 0 <= seq < len(self._lists[MISSION_TYPE_MISSION]):
            return False
        self.current_seq = seq
        return True

    def mission_current_msg(
        self, mission_state: int | None = None
    ) -> mavlink2.MAVLink_mission_current_message:
        """MISSION_CURRENT as PX4 streams it: total 65535 and state 1 with no mission."""
        count = len(self._lists[MISSION_TYPE_MISSION])
        if mission_state is None:
            mission_state = self.mission_state
        if mission_state is None:
            mission_state = 2 if count else 1
        return self._mav.mission_current_encode(
            self.current_seq if count else 0, count if count else 65535, mission_state
        )

    def store(self, mission_type: int, items: list[MissionItem]) -> None:
        """Replace a stored list directly (tests, a mission file loaded at start)."""
        if mission_type not in self._lists:
            raise ValueError(f"mission_type must be one of {MISSION_TYPES}, got {mission_type}")
        self._commit(mission_type, [replace(it, mission_type=mission_type) for it in items], 0)

    # ------------------------------------------------------------------ message entry

    def handle(self, msg: mavlink2.MAVLink_message, now: float) -> bool:
        """Consume a mission-protocol message addressed to this vehicle; True if consumed."""
        name = msg.get_type()
        if name not in MISSION_MESSAGES:
            return False
        if getattr(msg, "target_system", None) != self.sysid or getattr(
            msg, "target_component", None
        ) not in (self.compid, COMP_ID_MISSIONPLANNER, 0):
            return False
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        handler = getattr(self, "_on_" + name.lower())
        handler(msg, src, now)
        return True

    def poll(self, now: float) -> None:
        """Re-request a lost item after 250 ms; give up after 5 s without hearing the partner."""
        x = self._xfer
        if x is None:
            return
        if x.kind == GETLIST and now - x.last_sent > RETRY_TIMEOUT_S:
            if now - x.last_recv <= PROTOCOL_TIMEOUT_S:
                self._request(x, now)
                return
        if now - x.last_recv > PROTOCOL_TIMEOUT_S:
            log.info("mission transfer (%s, type %d) timed out", x.kind, x.mission_type)
            self._statustext("Operation timeout\t")
            self._xfer = None

    # ------------------------------------------------------------------ upload

    def _on_mission_count(self, msg, src, now: float) -> None:
        mission_type = int(getattr(msg, "mission_type", 0))
        x = self._xfer
        if x is not None:
            if x.kind == GETLIST and src == x.partner and x.seq == 0:
                # PX4: "looks like our MISSION_REQUEST was lost, try again": item 0 of the
                # transfer under way is requested again (this COUNT's count and type are not
                # looked at: a late duplicate of an earlier COUNT must not restart it)
                x.last_recv = now
                self._request(x, now)
                return
            elif x.kind == GETLIST and src == x.partner:
                # PX4 (mavlink_mission.cpp): busy, already receiving: refuse this COUNT and
                # go on with the transfer (a late duplicate of the sender's own COUNT must not
                # end it; a sender that really restarted meets the 5 s timeout).
                x.last_recv = now
                self._statustext("WPM: REJ. CMD: Busy\t")
                self._ack(src, ERROR, x.mission_type)
                return
            else:
                self._ack(src, ERROR, mission_type)
                return
        self._last_upload = None
        if mission_type not in MISSION_TYPES:
            self._ack(src, INVALID, mission_type)
            return
        if msg.count > self.max_items[mission_type]:
            self._ack(src, NO_SPACE, mission_type)
            return
        if msg.count == 0:
            self._commit(mission_type, [], 0)
            self._ack(src, ACCEPTED, mission_type)
            return
        self._xfer = _Transfer(GETLIST, mission_type, src, msg.count, last_recv=now)
        self._request(self._xfer, now)

    def _on_mission_item_int(self, msg, src, now: float) -> None:
        self._int_mode = True
        self._on_item(msg, src, now, int_msg=True)

    def _on_mission_item(self, msg, src, now: float) -> None:
        self._int_mode = False
        self._on_item(msg, src, now, int_msg=False)

    def _on_item(self, msg, src, now: float, int_msg: bool) -> None:
        mission_type = int(getattr(msg, "mission_type", 0))
        x = self._xfer
        if x is None or x.kind != GETLIST:
            if x is None and self._last_upload == (src, mission_type, msg.seq + 1):
                self._ack(src, ACCEPTED, mission_type)  # our final ACK was lost
            elif x is None:
                self._statustext("IGN MISSION_ITEM: No transfer\t")
                self._ack(src, ERROR, mission_type)
            else:
                self._ack(src, ERROR, mission_type)
            return
        if src != x.partner:
            self._statustext("REJ. MIS ITEM: partner id mismatch\t")
            return
        if mission_type != x.mission_type:
            # PX4: "WPM: Unexpected mission type": ERROR, and the transfer goes on
            log.info("item of mission type %d in a type %d upload", mission_type, x.mission_type)
            self._ack(src, ERROR, mission_type)
            return
        x.last_recv = now
        if msg.seq != x.seq:
            if msg.seq >= x.count:
                self._fail(x, INVALID_SEQUENCE, f"item seq {msg.seq} beyond count {x.count}")
            # else: a duplicate or early item; PX4 ignores it and re-requests on its timer
            return
        item = self._to_item(msg, int_msg, mission_type)
        err = input_checks.mission_item_error(msg, int_msg) or self._validate(item, x, int_msg)
        if err is not None:
            self._fail(x, err[0], f"item {item.seq}: {err[1]}")
            return
        x.items.append(item)
        if msg.current:
            x.current_seq = msg.seq
        x.seq += 1
        if x.seq < x.count:
            self._request(x, now)
            return
        if mission_type == MISSION_TYPE_FENCE:
            ferr = geofence.validate_fence_items(x.items)
            if ferr is not None:
                self._fail(x, ferr.ack, str(ferr))
                return
        self._xfer = None
        self._commit(mission_type, x.items, max(x.current_seq, 0))
        self._last_upload = (src, mission_type, x.count)
        self._ack(src, ACCEPTED, mission_type)

    def _validate(self, item: MissionItem, x: _Transfer, int_msg: bool) -> tuple[int, str] | None:
        if x.mission_type == MISSION_TYPE_MISSION:
            return item_error(item, int_msg)
        if x.mission_type == MISSION_TYPE_FENCE:
            if item.frame in INT_GLOBAL_FRAMES and not int_msg:
                return UNSUPPORTED_FRAME, f"frame {item.frame} needs MISSION_ITEM_INT"
            ferr = geofence.check_fence_item(item)
            return None if ferr is None else (ferr.ack, str(ferr))
        return rally_error(item, int_msg)

    @staticmethod
    def _to_item(msg, int_msg: bool, mission_type: int) -> MissionItem:
        if int_msg:
            x, y = int(msg.x), int(msg.y)
        elif msg.frame == FRAME_MISSION:
            x = int(round(msg.x)) if math.isfinite(msg.x) else 0
            y = int(round(msg.y)) if math.isfinite(msg.y) else 0
        else:  # float degrees -> degE7, as PX4 stores lat/lon as doubles
            x = int(round(msg.x * 1e7)) if math.isfinite(msg.x) else 0
            y = int(round(msg.y * 1e7)) if math.isfinite(msg.y) else 0
        return MissionItem(
            seq=int(msg.seq),
            frame=int(msg.frame),
            command=int(msg.command),
            current=int(msg.current),
            autocontinue=int(msg.autocontinue),
            param1=float(msg.param1),
            param2=float(msg.param2),
            param3=float(msg.param3),
            param4=float(msg.param4),
            x=x,
            y=y,
            z=float(msg.z),
            mission_type=mission_type,
        )

    def _request(self, x: _Transfer, now: float) -> None:
        x.last_sent = now
        if self._int_mode:
            m: mavlink2.MAVLink_message = self._mav.mission_request_int_encode(
                *x.partner, x.seq, x.mission_type
            )
        else:
            m = self._mav.mission_request_encode(*x.partner, x.seq, x.mission_type)
        self._send(m)

    def _fail(self, x: _Transfer, code: int, why: str) -> None:
        log.info("mission upload rejected (ACK %d): %s", code, why)
        self._statustext("IGN MISSION_ITEM: Invalid item\t")
        self._xfer = None
        self._ack(x.partner, code, x.mission_type)

    def _commit(self, mission_type: int, items: list[MissionItem], current_seq: int) -> None:
        if mission_type == MISSION_TYPE_FENCE:  # stored the way PX4 stores fence points
            items = [geofence.as_px4_stores(it) for it in items]
        self._lists[mission_type] = list(items)
        self._versions[mission_type] += 1
        self.version += 1
        if mission_type == MISSION_TYPE_MISSION:
            self.current_seq = current_seq if items else 0
            self.mission_state = None
        if self.on_change is not None:
            self.on_change(mission_type, "upload" if items else "clear")

    # ------------------------------------------------------------------ download

    def _on_mission_request_list(self, msg, src, now: float) -> None:
        mission_type = int(getattr(msg, "mission_type", 0))
        x = self._xfer
        if x is not None and x.kind == SENDLIST and x.seq >= x.count:
            self._xfer = x = None  # previous download done, its ACK never came
        if x is not None and not (
            x.kind == SENDLIST and x.partner == src and x.mission_type == mission_type
        ):
            self._statustext("Mission download request ignored, already active\t", info=True)
            return
        if mission_type not in MISSION_TYPES:
            self._ack(src, INVALID, mission_type)
            self._xfer = None
            return
        count = len(self._lists[mission_type])
        self._xfer = _Transfer(SENDLIST, mission_type, src, count, last_recv=now, last_sent=now)
        self._send(self._mav.mission_count_encode(src[0], src[1], count, mission_type))

    def _on_mission_request_int(self, msg, src, now: float) -> None:
        self._int_mode = True
        self._on_request(msg, src, now)

    def _on_mission_request(self, msg, src, now: float) -> None:
        self._int_mode = False
        self._on_request(msg, src, now)

    def _on_request(self, msg, src, now: float) -> None:
        x = self._xfer
        if x is None:
            return  # PX4 silently ignores requests with no transfer
        if src != x.partner:
            self._statustext("WPM: REJ. CMD: partner id mismatch\t")
            return
        if x.kind != SENDLIST:
            self._statustext("WPM: REJ. CMD: Busy\t")
            return
        if int(getattr(msg, "mission_type", 0)) != x.mission_type:
            return
        x.last_recv = now
        if msg.seq == x.seq and x.seq < x.count:
            x.seq += 1
        elif msg.seq != x.seq - 1:
            self._xfer = None
            self._statustext("WPM: REJ. CMD: Req. WP was unexpected\t")
            self._ack(src, ERROR, x.mission_type)
            return
        x.last_sent = now
        self._send(self._item_msg(self._lists[x.mission_type][msg.seq], src))

    def _item_msg(self, it: MissionItem, dst: tuple[int, int]) -> mavlink2.MAVLink_message:
        if it.mission_type == MISSION_TYPE_MISSION:
            current = 1 if it.seq == self.current_seq else 0
        else:  # fence: as stored (1 on seq 0); rally: as uploaded
            current = it.current
        p = (it.param1, it.param2, it.param3, it.param4)
        if self._int_mode:
            return self._mav.mission_item_int_encode(
                dst[0], dst[1], it.seq, it.frame, it.command, current, it.autocontinue,
                *p, it.x, it.y, it.z, it.mission_type,
            )  # fmt: skip
        frame = {
            FRAME_GLOBAL_INT: FRAME_GLOBAL,
            FRAME_GLOBAL_RELATIVE_ALT_INT: FRAME_GLOBAL_RELATIVE_ALT,
        }.get(it.frame, it.frame)
        scale = 1.0 if it.frame == FRAME_MISSION else 1e-7
        return self._mav.mission_item_encode(
            dst[0], dst[1], it.seq, frame, it.command, current, it.autocontinue,
            *p, it.x * scale, it.y * scale, it.z, it.mission_type,
        )  # fmt: skip

    def _on_mission_ack(self, msg, src, now: float) -> None:
        x = self._xfer
        if x is None or src != x.partner:
            return
        if x.kind == SENDLIST and int(getattr(msg, "mission_type", 0)) == x.mission_type:
            self._xfer = None
        elif x.kind == GETLIST and msg.type == OPERATION_CANCELLED:
            self._xfer = None  # the client gave up the upload; keep the old list

    # ------------------------------------------------------------------ clear / set current

    def _on_mission_clear_all(self, msg, src, now: float) -> None:
        mission_type = int(getattr(msg, "mission_type", 0))
        if self._xfer is not None:
            self._statustext("WPM: IGN CLEAR CMD: Busy\t")
            return
        if mission_type == MISSION_TYPE_ALL:
            for t in MISSION_TYPES:
                self._commit(t, [], 0)
        elif mission_type in MISSION_TYPES:
            self._commit(mission_type, [], 0)
        else:
            self._ack(src, ERROR, mission_type)
            return
        self._ack(src, ACCEPTED, mission_type)

    def _on_mission_set_current(self, msg, src, now: float) -> None:
        if self._xfer is not None:
            self._statustext("WPM: IGN WP CURR CMD: Busy\t")
            return
        if not self.set_current(int(msg.seq)):
            self._statustext("WPM: WP CURR CMD: Not in list\t")
            return
        self._send(self.mission_current_msg())
        if self.on_change is not None:
            self.on_change(MISSION_TYPE_MISSION, "current")

    # ------------------------------------------------------------------ helpers

    def _ack(self, dst: tuple[int, int], code: int, mission_type: int) -> None:
        self._send(self._mav.mission_ack_encode(dst[0], dst[1], code, mission_type & 0xFF))

    def _statustext(self, text: str, info: bool = False) -> None:
        sev = MAV_SEVERITY_INFO if info else MAV_SEVERITY_CRITICAL
        self._send(self._mav.statustext_encode(sev, text.encode()[:50]))
