"""N mock vehicles in one process on asyncio UDP, with PX4 SITL's port conventions.

Vehicle i has sysid i+1; its onboard link binds ``offboard_bind_base + i`` and sends to
``offboard_peer_base + i``; its GCS link binds ``gcs_bind_base + i`` and sends to
``gcs_peer_port``. Each link replies to whoever spoke to it last. Unlike PX4 SITL the
ports never collapse after ten vehicles.

One task ticks physics and streams for every vehicle at ``physics_hz`` (batch dynamics);
incoming datagrams are handled as they arrive and answered at once.

    async with MockFleet(FleetConfig(vehicles=3, params={"COM_OF_LOSS_T": 0.5})) as fleet:
        v = fleet.vehicles[0]; v.armed, v.mode, v.position_ned
"""

from __future__ import annotations

import asyncio
import functools
import logging
import random
from collections.abc import Mapping
from pathlib import Path

from companion.core.dynamics import FixedWingModel, MulticopterModel

from .faults import FaultConfig, FaultState, resolve
from .fleet_config import LAYOUTS as LAYOUTS
from .fleet_config import FleetConfig, FleetConfigError
from .fleet_config import layout_position as layout_position
from .params import ParamError, load_params_file, save_params_file
from .physics import step_batch
from .vehicle import FIXED_WING, GCS_LINK, ONBOARD_LINK, MockVehicle, VehicleConfig

log = logging.getLogger(__name__)


class FleetBindError(OSError):
    """A fleet socket could not be bound (port in use, bad address)."""


class _LinkProtocol(asyncio.DatagramProtocol):
    def __init__(self, fleet: MockFleet, index: int, link: str) -> None:
        self.fleet = fleet
        self.index = index
        self.link = link
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport) -> None:
        self.transport = transport
        if hasattr(transport, "max_size"):
            transport.max_size = 2048  # avoid CPython's 256 KiB recvfrom per datagram

    def datagram_received(self, data: bytes, addr) -> None:
        self.fleet._on_datagram(self.index, self.link, data, addr)

    def error_received(self, exc: Exception) -> None:
        log.debug("vehicle %d %s link: %s", self.index + 1, self.link, exc)


class MockFleet:
    """The live fleet: sockets, the tick task and fault injection around MockVehicles."""

    def __init__(self, config: FleetConfig | None = None) -> None:
        self.config = config or FleetConfig()
        self.config.validate()
        self.vehicles: list[MockVehicle] = []
        self.faults: list[FaultState] = []
        self._transports: dict[tuple[int, str], asyncio.DatagramTransport] = {}
        self._task: asyncio.Task | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self.started_at = 0.0
        self.ticks = 0
        self.overruns = 0
        self.tick_errors = 0  # ticks that raised (logged and counted; tests require 0)
        self._file_params: dict[str, float | int] = {}
        self._mc_model = MulticopterModel(max_xy_speed=25.0, max_up_speed=10.0, max_down_speed=15.0)
        self._fw_models: dict[tuple, FixedWingModel] = {}

    # ------------------------------------------------------------------ lifecycle
    async def __aenter__(self) -> MockFleet:
        await self.start()
        return self

    async def __aexit__(self, *exc) -> None:
        await self.stop()

    def _vehicle_config(self, i: int, file_params: Mapping[str, float | int]) -> VehicleConfig:
        c = self.config
        params: dict[str, float | int | str] = dict(file_params)
        params.update(self._stored_params(i))
        params.update(c.params)
        params.update(c.vehicle_params.get(i, {}))
        if c.vehicles > 1 or "MAV_SYS_ID" not in params:
            params["MAV_SYS_ID"] = i + 1
        sysid = int(params["MAV_SYS_ID"])
        return VehicleConfig(
            sysid=sysid,
            airframe=c.airframe,
            frame_origin=c.home,
            start_ned=c.start_ned(i),
            start_yaw=c.start_yaw,
            params=params,
            onboard_peer=(c.peer_host, c.offboard_peer_base + i),
            gcs_peer=(c.peer_host, c.gcs_peer_port),
            sitl_gcs_rates=c.sitl_gcs_rates,
            seed=None if c.seed is None else c.seed * 1000 + i,
            wall_clock=c.wall_clock,
        )

    def _stored_params(self, i: int) -> dict[str, float | int]:
        """Values saved by a previous run (PX4 keeps a parameter file across restarts)."""
        path = self.config.param_store
        if path is None or not Path(path).exists():
            return {}
        try:
            values = load_params_file(path, sysid=i + 1, strict=False)
        except (OSError, ParamError) as exc:
            raise FleetConfigError(f"param store {path}: {exc}") from None
        values.pop("MAV_SYS_ID", None)
        values.pop("MAV_TYPE", None)
        return values

    def save_params(self, path: str | Path | None = None) -> None:
        """Write every vehicle's parameters as one QGC .params file (sysid per line)."""
        target = path if path is not None else self.config.param_store
        if target is None:
            raise ValueError("no path given and FleetConfig.param_store is not set")
        save_params_file(target, [(v.sysid, v.params) for v in self.vehicles])

    async def start(self) -> None:
        if self._task is not None:
            raise RuntimeError("fleet already started")
        loop = asyncio.get_running_loop()
        self._loop = loop
        c = self.config
        file_params: dict[str, float | int] = {}
        if c.param_file is not None:
            try:
                file_params = load_params_file(c.param_file)
            except (OSError, ParamError) as exc:
                raise FleetConfigError(f"param file {c.param_file}: {exc}") from None
        now = loop.time()
        self.started_at = now
        fault_cfgs = resolve(c.faults, c.vehicles)
        vehicles = []
        for i in range(c.vehicles):
            vehicles.append(MockVehicle(self._vehicle_config(i, file_params), now))
            for lk in vehicles[-1].links.values():  # sub-tick samples only within one tick
                lk.streams.physics_period = 1.0 / c.physics_hz
        self.vehicles = vehicles
        base_seed = c.seed if c.seed is not None else random.randrange(1 << 30)
        self.faults = [
            FaultState(cfg, random.Random(base_seed * 7919 + i)) for i, cfg in enumerate(fault_cfgs)
        ]
        for v, fs in zip(self.vehicles, self.faults, strict=True):
            self._apply_vehicle_faults(v, fs.config)
        for i in range(c.vehicles):
            for link, port in (
                (ONBOARD_LINK, c.offboard_bind_base + i),
                (GCS_LINK, c.gcs_bind_base + i),
            ):
                try:
                    transport, _ = await loop.create_datagram_endpoint(
                        functools.partial(_LinkProtocol, self, i, link),
                        local_addr=(c.bind_host, port),
                    )
                except OSError as exc:
                    self._close_transports()
                    await asyncio.sleep(0)
                    reason = exc.strerror or str(exc)
                    raise FleetBindError(
                        f"cannot bind UDP {c.bind_host}:{port} for vehicle {i} ({link} link): "
                        f"{reason}"
                    ) from exc
                self._transports[(i, link)] = transport
        self._task = asyncio.create_task(self._run(), name="sitl-mock-fleet")
        log.info(
            "sitl-mock: %d %s vehicle(s); onboard %d.. -> %d.., gcs %d.. -> %d",
            c.vehicles,
            c.airframe,
            c.offboard_bind_base,
            c.offboard_peer_base,
            c.gcs_bind_base,
            c.gcs_peer_port,
        )

    async def stop(self) -> None:
        if self._task is not None and self.config.param_store is not None and self.vehicles:
            try:
                self.save_params()
            except OSError as exc:
                log.warning(
                    "sitl-mock: could not save parameters to %s: %s", self.config.param_store, exc
                )
        task, self._task = self._task, None
        if task is not None:
            task.cancel()
            try:
                await task
            except asyncio.CancelledError:
                pass
        self._close_transports()
        await asyncio.sleep(0)  # let the transports really close their sockets (rebinding)

    def _close_transports(self) -> None:
        for t in self._transports.values():
            t.close()
        self._transports.clear()

    async def run_for(self, seconds: float) -> None:
        await asyncio.sleep(seconds)

    # ------------------------------------------------------------------ access
    def vehicle(self, sysid: int) -> MockVehicle:
        for v in self.vehicles:
            if v.sysid == sysid:
                return v
        raise KeyError(f"no vehicle with sysid {sysid}")

    def ports(self, i: int) -> dict[str, int]:
        c = self.config
        return {
            "onboard_bind": c.offboard_bind_base + i,
            "onboard_peer": c.offboard_peer_base + i,
            "gcs_bind": c.gcs_bind_base + i,
            "gcs_peer": c.gcs_peer_port,
        }

    def now(self) -> float:
        assert self._loop is not None
        return self._loop.time()

    # fault API --------------------------------------------------------------------
    def set_faults(self, i: int, config: FaultConfig) -> None:
        self.faults[i].config = config
        self._apply_vehicle_faults(self.vehicles[i], config)

    def _apply_vehicle_faults(self, v: MockVehicle, config: FaultConfig) -> None:
        """The faults the vehicle itself models: GPS noise, wind, the mid-air stall."""
        v.gps_noise_std = config.gps_noise_m
        v.state.wind = (config.wind[0], config.wind[1], 0.0)
        at = config.stall_at
        v.state.stall_at = None if at is None else self.started_at + at

    def freeze(self, i: int, frozen: bool = True) -> None:
        """Vehicle i stops (or resumes) sending; it keeps flying and listening."""
        self.faults[i].frozen = frozen
        self.vehicles[i].silent = frozen

    def drop_out(self, i: int) -> None:
        """Vehicle i is gone: no receive, no send, no physics, for good."""
        self.faults[i].dropped_out = True
        self.vehicles[i].silent = True

    # ------------------------------------------------------------------ I/O
    def _on_datagram(self, i: int, link: str, data: bytes, addr) -> None:
        fs = self.faults[i]
        if fs.dropped_out:
            return
        if fs.config.network_active:
            delays = fs.deliveries()
            for d in delays:
                if d <= 0:
                    self._deliver(i, link, data, addr)
                else:
                    assert self._loop is not None
                    self._loop.call_later(d, self._deliver, i, link, data, addr)
            return
        self._deliver(i, link, data, addr)

    def _deliver(self, i: int, link: str, data: bytes, addr) -> None:
        if self.faults[i].dropped_out or (i, link) not in self._transports:
            return
        v = self.vehicles[i]
        assert self._loop is not None
        v.receive(data, link, addr, self._loop.time())
        self._flush_link(i, link)

    def _flush_link(self, i: int, link: str) -> None:
        v = self.vehicles[i]
        datagrams = v.drain(link)
        if not datagrams:
            return
        transport = self._transports.get((i, link))
        if transport is None:
            return
        dest = v.destination(link)
        fs = self.faults[i]
        if fs.config.network_active:
            assert self._loop is not None
            for d in datagrams:
                for delay in fs.deliveries():
                    if delay <= 0:
                        transport.sendto(d, dest)
                    else:
                        self._loop.call_later(delay, _send_if_open, transport, d, dest)
            return
        for d in datagrams:
            transport.sendto(d, dest)

    # ------------------------------------------------------------------ ticking
    async def _run(self) -> None:
        loop = asyncio.get_running_loop()
        period = 1.0 / self.config.physics_hz
        next_t = loop.time() + period
        last = loop.time()
        while True:
            # always yield, even when late: the loop must get to the sockets between ticks
            await asyncio.sleep(max(0.0, next_t - loop.time()))
            now = loop.time()
            dt = now - last
            last = now
            try:
                self.tick(now, dt)
            except Exception:  # one bad tick must not stop the fleet
                self.tick_errors += 1
                log.exception("sitl-mock: tick failed")
            self.ticks += 1
            next_t += period
            if now - next_t > 5 * period:
                self.overruns += 1
                next_t = now + period

    def tick(self, now: float, dt: float) -> None:
        """Advance every vehicle to ``now``: scheduled faults, batch physics, logic, send."""
        elapsed = now - self.started_at
        for i, fs in enumerate(self.faults):
            c = fs.config
            if c.dropout_at is not None and not fs.dropped_out and elapsed >= c.dropout_at:
                self.drop_out(i)
            if c.freeze_at is not None and not fs.dropped_out:
                end = None if c.freeze_for is None else c.freeze_at + c.freeze_for
                should = elapsed >= c.freeze_at and (end is None or elapsed < end)
                if should != fs.frozen and (should or end is not None):
                    self.freeze(i, should)
        active = [
            (i, v)
            for i, (v, fs) in enumerate(zip(self.vehicles, self.faults, strict=True))
            if not fs.dropped_out
        ]
        if dt > 0:
            self._physics(active, now, dt)
        for i, v in active:
            v.update(now)
            self._flush_link(i, ONBOARD_LINK)
            self._flush_link(i, GCS_LINK)

    def _model_for(self, v: MockVehicle) -> tuple[object, MulticopterModel | FixedWingModel]:
        """Batch group and model: one for multicopters (limits are applied per vehicle in
        its controller), one per distinct FW_AIRSPD_MIN/MAX pair for fixed wings."""
        if v.airframe != FIXED_WING:
            return "mc", self._mc_model
        key = ("fw", v.p("FW_AIRSPD_MIN"), v.p("FW_AIRSPD_MAX"))
        model = self._fw_models.get(key)
        if model is None:
            model = FixedWingModel(v_min=float(key[1]), v_max=float(key[2]))
            self._fw_models[key] = model
        return key, model

    def _physics(self, active: list[tuple[int, MockVehicle]], now: float, dt: float) -> None:
        step_batch([(v.state, self._model_for(v)[1], v.control(now)) for _, v in active], dt)


def _send_if_open(transport: asyncio.DatagramTransport, data: bytes, dest) -> None:
    if not transport.is_closing():
        transport.sendto(data, dest)
