"""Upload a mission to every vehicle at once, read each list back and compare it item by item.

Per vehicle, for the geofence, rally and mission lists in turn: read the current list (the
backup), upload the new one, read it back and compare. PX4 replaces a list only when a
transfer completes, so a failed upload leaves the previous list in place; a list that completed
but reads back differently is put back from the backup. If a later list fails, the lists
already replaced on that vehicle are restored too, so a vehicle never flies half a mission.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field

from companion.core.mission_item import (
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_RALLY,
    MissionItem,
)
from companion.dialect import mavlink
from companion.link.mavlink_link import MavLink
from companion.link.url import ConnectionStringError, parse_url
from companion.vehicle.mission_transfer import (
    MISSION_TYPE_NAMES,
    MissionTransferError,
    download,
    upload,
    verify,
)

from .items import VehicleItems, all_vehicle_items
from .schema import Mission

GCS_SYSID = 255
GCS_COMPID = 190  # MAV_COMP_ID_MISSIONPLANNER, as QGroundControl
SITL_BASE_PORT = 14540
# s to wait for each protocol step before re-sending; the transfer client's default suits
# radios, loopback and WiFi can use PX4's own 0.25 s re-request period
STEP_TIMEOUT_S = 0.6

UPLOAD_ORDER = (MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, MISSION_TYPE_MISSION)

# progress(vehicle_id, phase, done, total): phase is e.g. "mission upload", "fence read-back"
Progress = Callable[[int, str, int, int], None]


@dataclass
class ListResult:
    mission_type: int
    count: int
    ok: bool
    message: str

    @property
    def name(self) -> str:
        return MISSION_TYPE_NAMES[self.mission_type]


@dataclass
class VehicleResult:
    vehicle_id: int
    url: str
    ok: bool = False
    lists: list[ListResult] = field(default_factory=list)
    message: str = ""

    def summary(self) -> str:
        parts = [f"{r.name} {r.count} items: {r.message}" for r in self.lists]
        head = "OK" if self.ok else "FAILED"
        extra = f" - {self.message}" if self.message else ""
        return f"vehicle {self.vehicle_id} ({self.url}): {head}{extra}" + "".join(
            f"\n    {p}" for p in parts
        )


class ConnectionSpecError(ValueError):
    pass


def default_connections(mission: Mission) -> dict[int, str]:
    """Each vehicle's ``connection``, else PX4 SITL's udpin://0.0.0.0:14540+i (i: list index)."""
    return {
        v.id: v.connection or f"udpin://0.0.0.0:{SITL_BASE_PORT + i}"
        for i, v in enumerate(mission.vehicles)
    }


def resolve_connections(mission: Mission, specs: list[str] | None) -> dict[int, str]:
    """``--connect`` values -> vehicle id -> URL.

    One URL: every vehicle on that link (a router); one per vehicle: in mission order;
    ``ID=URL``: that vehicle (the rest keep their defaults).
    """
    out = resolve_specs(mission, specs)
    for vid, url in out.items():
        try:
            parse_url(url)
        except ConnectionStringError as exc:
            raise ConnectionSpecError(f"vehicle {vid}: {exc}") from None
    return out


def resolve_specs(mission: Mission, specs: list[str] | None) -> dict[int, str]:
    out = default_connections(mission)
    if not specs:
        return out
    keyed = [s for s in specs if "=" in s.split("://", 1)[0]]
    plain = [s for s in specs if s not in keyed]
    if keyed and plain:
        raise ConnectionSpecError("--connect: use either ID=URL for every value or plain URLs")
    if keyed:
        for s in keyed:
            vid_text, url = s.split("=", 1)
            try:
                vid = int(vid_text)
            except ValueError:
                raise ConnectionSpecError(
                    f"--connect {s!r}: {vid_text!r} is not a vehicle id"
                ) from None
            if vid not in out:
                raise ConnectionSpecError(
                    f"--connect {s!r}: the mission has no vehicle {vid} (ids {mission.ids})"
                )
            out[vid] = url
        return out
    if len(plain) == 1:
        return dict.fromkeys(out, plain[0])
    if len(plain) != len(mission.ids):
        raise ConnectionSpecError(
            f"--connect: {len(plain)} URLs for {len(mission.ids)} vehicles; give one shared URL, "
            "one per vehicle in mission order, or ID=URL"
        )
    return dict(zip(mission.ids, plain, strict=True))


async def _end_download(link: MavLink, vid: int, mission_type: int) -> None:
    """Repeat the download's closing MISSION_ACK: if it was lost, PX4 would still be serving
    the list and refuse our next MISSION_COUNT with MAV_MISSION_ERROR. Harmless when idle."""
    for _ in range(3):
        link.send(link.codec.mission_ack_encode(vid, 1, mavlink.MAV_MISSION_ACCEPTED, mission_type))
        await asyncio.sleep(0.02)


async def _download(
    link: MavLink,
    vid: int,
    mission_type: int,
    progress: Callable[[int, int], None] | None,
    step_timeout_s: float,
) -> list[MissionItem]:
    try:
        return await download(
            link, mission_type, sysid=vid, progress=progress, timeout_s=step_timeout_s
        )
    finally:
        await _end_download(link, vid, mission_type)


async def _upload(
    link: MavLink,
    vid: int,
    mission_type: int,
    items: list[MissionItem],
    step_timeout_s: float,
    progress: Callable[[int, int], None] | None = None,
    attempts: int = 3,
) -> None:
    """Upload one list (the transfer client retries a vehicle still busy with a read-back)."""
    await upload(link, items, mission_type, sysid=vid, progress=progress, timeout_s=step_timeout_s)


async def _replace_list(
    link: MavLink,
    vid: int,
    mission_type: int,
    items: list[MissionItem],
    progress: Progress | None,
    backups: dict[int, list[MissionItem] | None],
    tmo: float,
) -> ListResult:
    what = MISSION_TYPE_NAMES[mission_type]

    def prog(phase: str) -> Callable[[int, int], None] | None:
        if progress is None:
            return None
        return lambda done, total: progress(vid, f"{what} {phase}", done, total)

    try:
        backups[mission_type] = await download(
            link, mission_type, sysid=vid, progress=prog("backup")
        )
    except MissionTransferError:
        backups[mission_type] = None  # cannot restore, but PX4 still keeps it on failure
    try:
        await _upload(link, vid, mission_type, items, tmo, prog("upload"))
    except MissionTransferError as exc:
        return ListResult(
            mission_type,
            len(items),
            False,
            f"upload failed ({exc.code_name}: {exc}); the vehicle keeps its previous {what}",
        )
    try:
        back = await _download(link, vid, mission_type, prog("read-back"), tmo)
    except MissionTransferError as exc:
        return ListResult(
            mission_type,
            len(items),
            False,
            f"uploaded but could not be read back ({exc.code_name}); {await _restore(link, vid, mission_type, backups, tmo)}",
        )
    diffs = verify(items, back)
    if diffs:
        shown = "; ".join(diffs[:5]) + (f" (+{len(diffs) - 5} more)" if len(diffs) > 5 else "")
        restored = await _restore(link, vid, mission_type, backups, tmo)
        return ListResult(
            mission_type, len(items), False, f"read-back differs: {shown}; {restored}"
        )
    return ListResult(mission_type, len(items), True, "uploaded and verified")


async def _restore(
    link: MavLink,
    vid: int,
    mission_type: int,
    backups: dict[int, list[MissionItem] | None],
    tmo: float,
) -> str:
    what = MISSION_TYPE_NAMES[mission_type]
    old = backups.get(mission_type)
    if old is None:
        return f"the previous {what} could not be saved: clear the vehicle's {what} before flight"
    try:
        await _upload(link, vid, mission_type, old, tmo)
    except MissionTransferError as exc:
        return (
            f"restoring the previous {what} failed ({exc.code_name}): "
            f"clear the vehicle's {what} before flight"
        )
    return f"the previous {what} ({len(old)} items) was put back"


async def upload_vehicle(
    link: MavLink,
    url: str,
    items: VehicleItems,
    *,
    progress: Progress | None = None,
    heartbeat_timeout_s: float = 10.0,
    step_timeout_s: float = STEP_TIMEOUT_S,
) -> VehicleResult:
    """Replace one vehicle's mission, fence and rally lists, all or nothing."""
    vid = items.vehicle_id
    res = VehicleResult(vid, url)
    try:
        await link.wait_heartbeat(vid, timeout=heartbeat_timeout_s)
    except TimeoutError:
        others = sorted(s.sysid for s in link.systems.values() if s.alive)
        seen = f"; heard only system ids {others} there" if others else ""
        res.message = (
            f"no heartbeat from system id {vid} within {heartbeat_timeout_s:g} s{seen}; "
            "nothing uploaded"
        )
        return res
    backups: dict[int, list[MissionItem] | None] = {}
    lists = items.lists()
    # fence and rally first: PX4 checks a mission against the geofence it already holds
    for mission_type in UPLOAD_ORDER:
        lst = lists[mission_type]
        r = await _replace_list(link, vid, mission_type, lst, progress, backups, step_timeout_s)
        if not r.ok:
            for earlier in res.lists:  # nothing half-applied: put the replaced lists back
                note = await _restore(link, vid, earlier.mission_type, backups, step_timeout_s)
                earlier.message += f", then rolled back: {note}"
                earlier.ok = False
            res.lists.append(r)
            res.message = f"{r.name} failed"
            return res
        res.lists.append(r)
    res.ok = True
    return res


async def upload_mission(
    mission: Mission,
    connections: dict[int, str],
    *,
    progress: Progress | None = None,
    heartbeat_timeout_s: float = 10.0,
    step_timeout_s: float = STEP_TIMEOUT_S,
) -> list[VehicleResult]:
    """Upload every vehicle's items concurrently; one link per distinct URL."""
    per_vehicle = all_vehicle_items(mission)
    links: dict[str, MavLink] = {}
    results: list[VehicleResult] = []
    try:
        for url in dict.fromkeys(connections.values()):
            try:
                link = MavLink(
                    url, sysid=GCS_SYSID, compid=GCS_COMPID, mav_type=mavlink.MAV_TYPE_GCS
                )
                await link.start()
            except (OSError, ValueError) as exc:
                for vid, u in connections.items():
                    if u == url:
                        results.append(VehicleResult(vid, url, message=f"cannot open {url}: {exc}"))
                continue
            links[url] = link
        jobs = [
            upload_vehicle(
                links[url],
                url,
                per_vehicle[vid],
                progress=progress,
                heartbeat_timeout_s=heartbeat_timeout_s,
                step_timeout_s=step_timeout_s,
            )
            for vid, url in connections.items()
            if url in links
        ]
        results += await asyncio.gather(*jobs)
    finally:
        for link in links.values():
            with contextlib.suppress(Exception):
                await link.close()
    order = {v: i for i, v in enumerate(mission.ids)}
    return sorted(results, key=lambda r: order.get(r.vehicle_id, 0))
