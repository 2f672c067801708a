"""How a mock vehicle is set up: ``VehicleConfig``, its parameters, links, battery, dynamics
model and its state at boot.

Pure construction (no parts, no links): the airframe name resolved, PX4's airframe
defaults applied under the caller's parameters, and the ``VehicleState`` of a vehicle on
the ground at its spawn point (or armed and holding when spawned in the air).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from companion.core.dynamics import FixedWingModel, MulticopterModel
from companion.core.geodesy import DEFAULT_HOME, GeoOrigin
from companion.core.geometry import wrap_pi
from companion.dialect import mavlink as M

from .battery import Battery
from .geo import ScalarProjection
from .link import Address, VehicleLink
from .params import MULTICOPTER_DEFAULTS, ParamStore
from .state import FIXED_WING, GCS_LINK, LANDED_IN_AIR, MULTICOPTER, ONBOARD_LINK, VehicleState
from .streams import NORMAL, ONBOARD


@dataclass
class VehicleConfig:
    """How one mock vehicle is set up (the fleet fills this in per vehicle)."""

    sysid: int = 1
    compid: int = 1
    airframe: str = MULTICOPTER
    frame_origin: GeoOrigin = DEFAULT_HOME
    start_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start_yaw: float = 0.0
    params: Mapping[str, float | int | str] = field(default_factory=dict)
    onboard_peer: Address = ("127.0.0.1", 14540)
    gcs_peer: Address = ("127.0.0.1", 14550)
    sitl_gcs_rates: bool = True
    # False: the GCS link sends no periodic streams (lockstep: no GCS listens there, and
    # ~200 messages/s per vehicle were encoded for no one); its replies and texts still go out
    gcs_streams: bool = True
    seed: int | None = None
    mission_max_items: int = 500
    # Unix time in seconds, read once at boot for SYSTEM_TIME / PING (lockstep: a constant)
    wall_clock: Callable[[], float] = time.time


def resolve_airframe(name: str) -> str:
    if name in ("fixed_wing", "fixedwing", "fw", "plane"):
        return FIXED_WING
    if name in ("multicopter", "quadrotor", "mc"):
        return MULTICOPTER
    raise ValueError(f"unknown airframe {name!r} (multicopter or fixed_wing)")


def mav_type(airframe: str) -> int:
    return M.MAV_TYPE_FIXED_WING if airframe == FIXED_WING else M.MAV_TYPE_QUADROTOR


def param_overrides(config: VehicleConfig, airframe: str) -> dict[str, float | int | str]:
    """The caller's parameters over the airframe's defaults (PX4's rc.*_defaults)."""
    overrides = dict(config.params)
    overrides.setdefault("MAV_SYS_ID", config.sysid)
    overrides["MAV_TYPE"] = mav_type(airframe)
    if airframe == FIXED_WING:
        overrides.setdefault("SYS_AUTOSTART", 2100)
        overrides.setdefault("CA_AIRFRAME", 1)
    else:
        for name, value in MULTICOPTER_DEFAULTS.items():
            overrides.setdefault(name, value)
    return overrides


def initial_state(
    config: VehicleConfig, airframe: str, params: ParamStore, now: float
) -> VehicleState:
    """The state at boot: EKF origin and home at the spawn point on the ground."""
    proj = ScalarProjection(config.frame_origin)
    sx, sy, sz = (float(c) for c in config.start_ned)
    origin_ned = (sx, sy, 0.0)
    lat, lon, alt = proj.to_geodetic(sx, sy, 0.0)
    origin = GeoOrigin(lat, lon, alt)
    yaw = float(wrap_pi(config.start_yaw))
    pos = [sx, sy, min(sz, 0.0)]
    st = VehicleState(
        sysid=config.sysid,
        airframe=airframe,
        frame_origin=config.frame_origin,
        proj=proj,
        origin_ned=origin_ned,
        origin=origin,
        home_ned=origin_ned,
        home=origin,
        pos=pos,
        yaw=yaw,
        now=now,
        track=yaw,
        landed_at=now,
        hold_target=(pos[0], pos[1], pos[2]),
        takeoff_started=now,
        rtl_phase_since=now,
        rtl_climb_xy=(sx, sy),
        land_xy=(sx, sy),
    )
    if sz < -0.5:  # spawned in the air: armed and holding there
        st.armed = True
        st.landed = False
        st.landed_state = LANDED_IN_AIR
        st.took_off_since_arming = True
        st.hold_target = (sx, sy, sz)
        if airframe == FIXED_WING:
            trim = float(params["FW_AIRSPD_TRIM"])
            st.airspeed = trim
            st.vel = [trim * math.cos(yaw), trim * math.sin(yaw), 0.0]
    return st


def make_links(config: VehicleConfig, sysid: int, now: float) -> dict[str, VehicleLink]:
    """The onboard link (offboard API, onboard rates) and the GCS link (normal rates)."""
    return {
        ONBOARD_LINK: VehicleLink(
            ONBOARD_LINK, ONBOARD, sysid, config.compid, config.onboard_peer, now
        ),
        GCS_LINK: VehicleLink(
            GCS_LINK,
            NORMAL,
            sysid,
            config.compid,
            config.gcs_peer,
            now,
            sitl_gcs_rates=config.sitl_gcs_rates,
            streaming=config.gcs_streams,
        ),
    }


def make_battery(params: ParamStore) -> Battery:
    return Battery(
        capacity_mah=float(params["BAT1_CAPACITY"]),
        cells=int(params["BAT1_N_CELLS"]),
        v_empty=float(params["BAT1_V_EMPTY"]),
        v_charged=float(params["BAT1_V_CHARGED"]),
    )


def make_model(airframe: str, params: ParamStore) -> MulticopterModel | FixedWingModel:
    if airframe == FIXED_WING:
        return FixedWingModel(
            v_min=float(params["FW_AIRSPD_MIN"]), v_max=float(params["FW_AIRSPD_MAX"])
        )
    # The vehicle applies PX4's MPC_* limits itself (they are per-vehicle parameters);
    # the model's own limits are the airframe's physical ones.
    return MulticopterModel(max_xy_speed=25.0, max_up_speed=10.0, max_down_speed=15.0)
