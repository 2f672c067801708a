"""Mission protocol client: upload, download and clear missions, geofences and rally points.

Public interface (used by ``companion upload`` and the agent)::

    await upload(vehicle_or_link, items, mission_type, *, progress=None)   # -> None
    items = await download(vehicle_or_link, mission_type, *, progress=None)
    await clear(vehicle_or_link, mission_type)
    await upload_verified(vehicle_or_link, items, mission_type)            # upload + read-back

``vehicle_or_link`` is a ``Vehicle`` or a ``MavLink`` (then pass ``sysid=`` unless exactly one
autopilot is on the link). ``mission_type``: 0 mission, 1 geofence, 2 rally. ``progress`` is
called as ``progress(done, total)``. Failures raise ``MissionTransferError`` whose ``code_name``
is the MAV_MISSION_RESULT name (or ``TIMEOUT``).

Retries are built for a 20 %-lossy link: every step is re-sent on a short timeout, and the
retry budget refills whenever the vehicle makes progress. If the final MISSION_ACK is lost,
the count is read back to decide (PX4 does not re-ACK a duplicate last item).
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

from companion.clock import Clock
from companion.core.mission_item import MISSION_TYPE_MISSION, MissionItem, stored_fields
from companion.dialect import mavlink
from companion.link.mavlink_link import MavLink
from companion.vehicle.errors import VehicleError, command_name
from companion.vehicle.reasons import Said, attach, describe_said
from companion.vehicle.tries import REQUEST_RETRIES, Tries
from companion.vehicle.waiting import wait_future

Progress = Callable[[int, int], None]

MISSION_TYPE_NAMES = {0: "mission", 1: "geofence", 2: "rally"}
# A COUNT (and a final ACK) is retried by this side alone, as a PARAM_SET is
TRANSFER_RETRIES = REQUEST_RETRIES
_REQUEST_IDS = {mavlink.MAVLINK_MSG_ID_MISSION_REQUEST, mavlink.MAVLINK_MSG_ID_MISSION_REQUEST_INT}
CANCELLED = mavlink.MAV_MISSION_OPERATION_CANCELLED
_IDS = {
    mavlink.MAVLINK_MSG_ID_MISSION_REQUEST,
    mavlink.MAVLINK_MSG_ID_MISSION_REQUEST_INT,
    mavlink.MAVLINK_MSG_ID_MISSION_ACK,
    mavlink.MAVLINK_MSG_ID_MISSION_COUNT,
    mavlink.MAVLINK_MSG_ID_MISSION_ITEM_INT,
}


class MissionTransferError(VehicleError):
    """A transfer that failed; ``code_name`` is e.g. MAV_MISSION_UNSUPPORTED_FRAME or TIMEOUT."""

    def __init__(
        self,
        message: str,
        code: int | None = None,
        seq: int | None = None,
        said: list[Said] | None = None,
    ) -> None:
        self.code = code
        self.seq = seq
        self.said = said or []
        if code is None:
            self.code_name = "TIMEOUT"
        else:
            e = mavlink.enums["MAV_MISSION_RESULT"].get(code)
            self.code_name = e.name if e is not None else f"MAV_MISSION_RESULT({code})"
        if code is not None:  # a refusal: with the autopilot's words, or that none came
            message = f"{message}: {self.code_name}; {describe_said(self.said)}"
        super().__init__(message)


class MissionVerifyError(MissionTransferError):
    def __init__(self, message: str, differences: list[str]) -> None:
        self.differences = differences
        super().__init__(message + ": " + "; ".join(differences[:10]), code=None)
        self.code_name = "VERIFY_MISMATCH"


class _Session:
    """Mission messages from one vehicle, queued for one transfer."""

    def __init__(self, target: Any, sysid: int | None, compid: int) -> None:
        if isinstance(target, MavLink):
            link = target
            if sysid is None:
                autopilots = [s.sysid for s in link.systems.values() if s.compid == 1 and s.alive]
                if len(autopilots) != 1:
                    raise ValueError(
                        f"link has {len(autopilots)} autopilots ({autopilots}); pass sysid="
                    )
                sysid = autopilots[0]
        else:  # a Vehicle
            link = target.link
            sysid = target.sysid if sysid is None else sysid
            compid = target.compid
        self.link: MavLink = link
        self.sysid: int = sysid
        self.compid = compid
        self.clock: Clock = link.clock
        self.queue: asyncio.Queue[Any] = asyncio.Queue()
        self.other_requests: set[int] = set()  # mission types the vehicle asked items of
        self.t_heard = self.clock.now()  # last message of any kind from the vehicle (tries.py)
        self._remove = link.add_handler(self._on_message, sysid)
        if isinstance(target, MavLink):
            self.reasons, self._remove_reasons = attach(link, sysid)
        else:  # the vehicle already collects them
            self.reasons, self._remove_reasons = target.reasons, lambda: None

    def _on_message(self, m: Any) -> None:
        self.t_heard = self.clock.now()
        if m.get_msgId() in _IDS:
            ts = getattr(m, "target_system", 0)
            if ts in (0, self.link.sysid):
                self.queue.put_nowait(m)

    async def next(self, timeout_s: float, mission_type: int) -> Any | None:
        """The next mission message of this type, or None on timeout."""
        deadline = self.clock.now() + timeout_s
        while True:
            left = deadline - self.clock.now()
            if left <= 0:
                return None
            try:
                m = await wait_future(asyncio.ensure_future(self.queue.get()), left, self.clock)
            except TimeoutError:
                return None
            if getattr(m, "mission_type", 0) == mission_type:
                return m
            if m.get_msgId() in _REQUEST_IDS:
                self.other_requests.add(int(getattr(m, "mission_type", 0)))

    def send(self, msg: Any) -> None:
        self.link.send(msg)

    def tries(self, retries: int, window_s: float) -> Tries:
        return Tries(retries + 1, lambda: self.t_heard, self.clock, window_s)

    def close(self) -> None:
        self._remove()
        self._remove_reasons()

    async def said_around_now(self) -> list[Said]:
        return await self.reasons.around(self.clock.now())

    def __enter__(self) -> _Session:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _check_items(items: list[MissionItem], mission_type: int) -> None:
    if mission_type not in MISSION_TYPE_NAMES:
        raise ValueError(f"mission_type must be 0, 1 or 2, got {mission_type}")
    for i, it in enumerate(items):
        if not isinstance(it, MissionItem):
            raise TypeError(f"item {i} is {type(it).__name__}, not MissionItem")
        if it.seq != i:
            raise ValueError(
                f"item {i} has seq {it.seq}; items must be numbered 0..{len(items) - 1}"
            )
        if it.mission_type != mission_type:
            raise ValueError(
                f"item {i} has mission_type {it.mission_type}, uploading type {mission_type}"
            )
    if len(items) > 65535:
        raise ValueError(f"{len(items)} items: MAVLink missions hold at most 65535")


def _item_msg(s: _Session, it: MissionItem) -> Any:
    return s.link.codec.mission_item_int_encode(
        s.sysid, s.compid, it.seq, it.frame, it.command, it.current, it.autocontinue,
        it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, it.mission_type,
    )  # fmt: skip


def _to_item(m: Any) -> MissionItem:
    return MissionItem(
        seq=m.seq, frame=m.frame, command=m.command, current=m.current,
        autocontinue=m.autocontinue, param1=m.param1, param2=m.param2, param3=m.param3,
        param4=m.param4, x=m.x, y=m.y, z=m.z, mission_type=getattr(m, "mission_type", 0),
    )  # fmt: skip


async def upload(
    target: Any,
    items: list[MissionItem],
    mission_type: int = 0,
    *,
    progress: Progress | None = None,
    sysid: int | None = None,
    compid: int = 1,
    timeout_s: float = 0.6,
    retries: int = TRANSFER_RETRIES,
) -> None:
    """Upload ``items`` (seq 0..n-1) of ``mission_type``; returns once the vehicle ACKs it."""
    items = list(items)
    _check_items(items, mission_type)
    n = len(items)
    what = MISSION_TYPE_NAMES[mission_type]
    with _Session(target, sysid, compid) as s:
        count_msg = s.link.codec.mission_count_encode(s.sysid, s.compid, n, mission_type)
        s.send(count_msg)
        last_sent: int | None = None
        highest = -1
        tries = s.tries(retries, timeout_s)  # renewed whenever the vehicle makes progress
        tries.more()  # the COUNT just sent
        busy_left = 3
        pending: Any = None  # a generic ERROR ACK mid-upload, held until the vehicle goes quiet
        while True:
            m = await s.next(timeout_s, mission_type)
            if m is None and s.other_requests and highest < 0 and tries.counted < retries:
                # The vehicle is receiving a list of another type that nobody sends: a late
                # duplicate COUNT of an upload that had already finished started it, and PX4
                # answers our COUNT with that list's item 0 request. Cancel it, ask again.
                for t in sorted(s.other_requests):
                    s.send(s.link.codec.mission_ack_encode(s.sysid, s.compid, CANCELLED, t))
                s.other_requests.clear()
                s.send(count_msg)
                last_sent, pending = None, None
                tries.counted += 1
                continue
            if m is None and pending is not None and highest == n - 1:
                # Every item went out: the ERROR may answer a late duplicate item that reached
                # the vehicle after it had stored the list (PX4: "No transfer"), with the ACCEPTED
                # lost. The stored count decides, as for a lost final ACK.
                if await _read_count(s, mission_type, timeout_s, 3) == n:
                    if progress:
                        progress(n, n)
                    return
            if m is None and pending is not None:
                raise MissionTransferError(
                    f"{what} upload to sysid {s.sysid} rejected at item {last_sent}",
                    code=pending.type,
                    seq=last_sent,
                    said=await s.said_around_now(),
                )
            if m is None:
                tries.timed_out()  # a window while the vehicle says nothing is no try
                if not tries.more():
                    raise MissionTransferError(
                        f"{what} upload to sysid {s.sysid}: no answer {tries.why()}"
                        f" (last item sent: {last_sent})"
                    )
                if last_sent is None:
                    s.send(count_msg)
                elif last_sent == n - 1 and tries.counted > 2:
                    # the final ACK was probably lost: read the count back to decide
                    got = await _read_count(s, mission_type, timeout_s, 3)
                    if got == n:
                        if progress:
                            progress(n, n)
                        return
                    s.send(count_msg)
                    last_sent, highest = None, -1
                else:
                    s.send(_item_msg(s, items[last_sent]))
                continue
            mid = m.get_msgId()
            if mid in (
                mavlink.MAVLINK_MSG_ID_MISSION_REQUEST_INT,
                mavlink.MAVLINK_MSG_ID_MISSION_REQUEST,
            ):
                if not 0 <= m.seq < n:
                    continue  # stale request from an earlier transfer
                if m.seq < highest:
                    # stale: PX4 re-requested it before our copy arrived and has asked for a
                    # later item since (it never goes back); another copy would only reach it
                    # after the list is stored, and be refused there
                    continue
                pending = None  # the vehicle is still receiving: that ERROR was not the end
                s.send(_item_msg(s, items[m.seq]))
                last_sent = m.seq
                if m.seq > highest:
                    highest = m.seq
                    tries = s.tries(retries, timeout_s)
                    tries.more()  # the item just sent
                    if progress:
                        progress(m.seq, n)
            elif mid == mavlink.MAVLINK_MSG_ID_MISSION_ACK:
                if m.type == mavlink.MAV_MISSION_ACCEPTED:
                    if n == 0 or highest == n - 1:
                        if progress:
                            progress(n, n)
                        return
                    continue  # stale ACK of an earlier transfer
                if m.type == mavlink.MAV_MISSION_ERROR and last_sent is None and busy_left > 0:
                    # Refused before any item moved: the vehicle is still in an earlier
                    # transfer (typically our closing ACK of a read-back was lost on a lossy
                    # link, so it keeps serving that list). Close it and ask again.
                    busy_left -= 1
                    for t in MISSION_TYPE_NAMES:
                        s.send(s.link.codec.mission_ack_encode(s.sysid, s.compid, 0, t))
                    await s.clock.sleep(0.3)
                    s.send(count_msg)
                    continue
                if m.type == mavlink.MAV_MISSION_ERROR and last_sent is not None:
                    # PX4 answers a late duplicate of our own COUNT with ERROR ('Busy') and
                    # goes on receiving: the ERROR ends the upload only if no request follows
                    # within one window (a real abort leaves the vehicle silent)
                    pending = m
                    continue
                raise MissionTransferError(
                    f"{what} upload to sysid {s.sysid} rejected at item {last_sent}",
                    code=m.type,
                    seq=last_sent,
                    said=await s.said_around_now(),
                )


async def _read_count(s: _Session, mission_type: int, timeout_s: float, tries: int) -> int | None:
    req = s.link.codec.mission_request_list_encode(s.sysid, s.compid, mission_type)
    for _ in range(tries):
        s.send(req)
        deadline = s.clock.now() + timeout_s
        while s.clock.now() < deadline:
            m = await s.next(deadline - s.clock.now(), mission_type)
            if m is None:
                break
            if m.get_msgId() == mavlink.MAVLINK_MSG_ID_MISSION_COUNT:
                # end the download the vehicle just started
                s.send(s.link.codec.mission_ack_encode(s.sysid, s.compid, 0, mission_type))
                return int(m.count)
    return None


async def download(
    target: Any,
    mission_type: int = 0,
    *,
    progress: Progress | None = None,
    sysid: int | None = None,
    compid: int = 1,
    timeout_s: float = 0.6,
    retries: int = TRANSFER_RETRIES,
) -> list[MissionItem]:
    """Download every item of ``mission_type`` (empty list when none)."""
    if mission_type not in MISSION_TYPE_NAMES:
        raise ValueError(f"mission_type must be 0, 1 or 2, got {mission_type}")
    what = MISSION_TYPE_NAMES[mission_type]
    with _Session(target, sysid, compid) as s:
        req = s.link.codec.mission_request_list_encode(s.sysid, s.compid, mission_type)
        n: int | None = None
        tries = s.tries(retries, timeout_s)
        while tries.more():
            s.send(req)
            m = await s.next(timeout_s, mission_type)
            while m is not None and m.get_msgId() != mavlink.MAVLINK_MSG_ID_MISSION_COUNT:
                if m.get_msgId() == mavlink.MAVLINK_MSG_ID_MISSION_ACK and m.type != 0:
                    raise MissionTransferError(
                        f"{what} download from sysid {s.sysid}",
                        code=m.type,
                        said=await s.said_around_now(),
                    )
                m = await s.next(timeout_s, mission_type)
            if m is not None:
                n = int(m.count)
                break
            tries.timed_out()
        if n is None:
            raise MissionTransferError(
                f"{what} download from sysid {s.sysid}: no MISSION_COUNT {tries.why()}"
            )
        out: list[MissionItem] = []
        for seq in range(n):
            ask = s.link.codec.mission_request_int_encode(s.sysid, s.compid, seq, mission_type)
            got = None
            tries = s.tries(retries, timeout_s)
            while tries.more():
                s.send(ask)
                m = await s.next(timeout_s, mission_type)
                while m is not None and not (
                    m.get_msgId() == mavlink.MAVLINK_MSG_ID_MISSION_ITEM_INT and m.seq == seq
                ):
                    if m.get_msgId() == mavlink.MAVLINK_MSG_ID_MISSION_ACK and m.type != 0:
                        raise MissionTransferError(
                            f"{what} download from sysid {s.sysid} at item {seq}",
                            code=m.type,
                            seq=seq,
                            said=await s.said_around_now(),
                        )
                    m = await s.next(timeout_s, mission_type)
                if m is not None:
                    got = m
                    break
                tries.timed_out()
            if got is None:
                raise MissionTransferError(
                    f"{what} download from sysid {s.sysid}: item {seq} of {n} never came "
                    f"({tries.why()})"
                )
            out.append(_to_item(got))
            if progress:
                progress(seq + 1, n)
        s.send(s.link.codec.mission_ack_encode(s.sysid, s.compid, 0, mission_type))
        return out


async def clear(
    target: Any,
    mission_type: int = 0,
    *,
    sysid: int | None = None,
    compid: int = 1,
    timeout_s: float = 0.6,
    retries: int = TRANSFER_RETRIES,
) -> None:
    """MISSION_CLEAR_ALL for ``mission_type``; returns on ACCEPTED."""
    if mission_type not in MISSION_TYPE_NAMES:
        raise ValueError(f"mission_type must be 0, 1 or 2, got {mission_type}")
    what = MISSION_TYPE_NAMES[mission_type]
    with _Session(target, sysid, compid) as s:
        msg = s.link.codec.mission_clear_all_encode(s.sysid, s.compid, mission_type)
        tries = s.tries(retries, timeout_s)
        while tries.more():
            s.send(msg)
            m = await s.next(timeout_s, mission_type)
            while m is not None and m.get_msgId() != mavlink.MAVLINK_MSG_ID_MISSION_ACK:
                m = await s.next(timeout_s, mission_type)
            if m is None:
                tries.timed_out()
                continue
            if m.type == mavlink.MAV_MISSION_ACCEPTED:
                return
            raise MissionTransferError(
                f"{what} clear on sysid {s.sysid}", code=m.type, said=await s.said_around_now()
            )
        raise MissionTransferError(f"{what} clear on sysid {s.sysid}: no MISSION_ACK {tries.why()}")


def verify(
    expected: list[MissionItem], actual: list[MissionItem], mission_type: int | None = None
) -> list[str]:
    """Differences between what was uploaded and what the autopilot keeps (empty = same).

    Only the fields PX4 stores for the list's type are compared (``stored_fields``): a fence
    read back with autocontinue 0 is the same fence. Each difference names the item, its
    command and the field.
    """
    if mission_type is None:
        lst = expected or actual
        mission_type = lst[0].mission_type if lst else MISSION_TYPE_MISSION
    fields = stored_fields(mission_type)
    out: list[str] = []
    if len(expected) != len(actual):
        out.append(f"count: uploaded {len(expected)}, read back {len(actual)}")
    for a, b in zip(expected, actual, strict=False):
        for name, mine, theirs in a.field_diffs(b, fields):
            out.append(
                f"item {a.seq} ({command_name(a.command)}): {name} uploaded {mine!r}, "
                f"read back {theirs!r}"
            )
    return out


async def upload_verified(
    target: Any,
    items: list[MissionItem],
    mission_type: int = 0,
    *,
    progress: Progress | None = None,
    **kw: Any,
) -> None:
    """Upload, then download and compare field by field; MissionVerifyError lists differences."""
    await upload(target, items, mission_type, progress=progress, **kw)
    back = await download(target, mission_type, **kw)
    diffs = verify(list(items), back, mission_type)
    if diffs:
        raise MissionVerifyError(f"{MISSION_TYPE_NAMES[mission_type]} read-back", diffs)
