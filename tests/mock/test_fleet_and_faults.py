"""Fleet configuration, layouts, the CLI, and fault injection (real UDP where it matters)."""

from __future__ import annotations

import asyncio
import math
import random
import statistics
import time

import pytest

from companion.dialect import mavlink as M
from sitl_mock import cli
from sitl_mock.faults import FaultConfig, FaultConfigError, FaultState, resolve
from sitl_mock.fleet import FleetConfig, FleetConfigError, MockFleet, layout_position
from sitl_mock.modes import FlightMode
from sitl_mock.params import ParamStore, save_params_file
from sitl_mock.testing import fleet_in_thread, running_fleet, wait_until

from .test_pymavlink_client import client, collect, recv

NAN = float("nan")


def test_layouts_and_start_positions():
    assert [layout_position("line", i, 3, 5.0) for i in range(3)] == [
        (0.0, 0.0, 0.0),
        (0.0, 5.0, 0.0),
        (0.0, 10.0, 0.0),
    ]
    grid = [layout_position("grid", i, 4, 2.0) for i in range(4)]
    assert grid == [(0.0, 0.0, 0.0), (0.0, 2.0, 0.0), (2.0, 0.0, 0.0), (2.0, 2.0, 0.0)]
    ring = [layout_position("circle", i, 6, 4.0) for i in range(6)]
    for a, b in zip(ring, ring[1:] + ring[:1], strict=True):
        assert math.dist(a, b) == pytest.approx(4.0)
    cfg = FleetConfig(vehicles=2, start_positions=[(1.0, 2.0), (3.0, 4.0, -20.0)])
    cfg.validate()
    assert cfg.start_ned(1) == (3.0, 4.0, -20.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"vehicles": 0}, "vehicles must be 1..254"),
        ({"layout": "spiral"}, "layout must be one of"),
        ({"params": {"NOT_A_PARAM": 1}}, "unknown PX4 parameter 'NOT_A_PARAM'"),
        ({"params": {"NAV_DLL_ACT": 1.5}}, "NAV_DLL_ACT is an integer"),
        ({"vehicles": 2, "start_positions": [(0, 0)]}, "start_positions has 1 entries"),
        ({"offboard_bind_base": 65535, "vehicles": 3}, "out of range"),
        ({"gcs_bind_base": 14580}, "overlap"),
        ({"spacing": -1.0}, "spacing must be > 0"),
    ],
)
def test_bad_fleet_config_names_the_problem(kwargs, match):
    with pytest.raises(FleetConfigError, match=match):
        MockFleet(FleetConfig(**kwargs))


def test_fault_config_validation_and_resolution():
    with pytest.raises(FaultConfigError, match="loss"):
        FaultConfig(loss=1.5)
    with pytest.raises(FaultConfigError, match="latency_ms"):
        FaultConfig(latency_ms=-1)
    f = FaultConfig(loss=0.1)
    assert resolve(f, 3) == [f, f, f]
    per = resolve({1: f}, 3)
    assert per[1] is f and not per[0].network_active
    with pytest.raises(FaultConfigError, match="index 5"):
        resolve({5: f}, 3)


def test_fault_state_statistics():
    fs = FaultState(
        FaultConfig(loss=0.2, latency_ms=30, jitter_ms=10, duplicate=0.1), random.Random(1)
    )
    outcomes = [fs.deliveries() for _ in range(20000)]
    lost = sum(1 for o in outcomes if not o) / len(outcomes)
    dup = sum(1 for o in outcomes if len(o) == 2) / len(outcomes)
    delays = [d for o in outcomes for d in o]
    assert lost == pytest.approx(0.2, abs=0.015)
    assert dup == pytest.approx(0.08, abs=0.015)  # 10 % of the delivered 80 %
    assert min(delays) >= 0.02 - 1e-9 and max(delays) <= 0.04 + 1e-9
    assert statistics.mean(delays) == pytest.approx(0.03, abs=0.002)


def test_param_file_and_per_vehicle_params(tmp_path, port_block):
    store = ParamStore({"NAV_DLL_ACT": 1, "MIS_TAKEOFF_ALT": 4.0})
    path = tmp_path / "fleet.params"
    save_params_file(path, [(1, store)])
    base = port_block(2)
    with fleet_in_thread(
        2,
        base,
        param_file=str(path),
        params={"MIS_TAKEOFF_ALT": 6.0},
        vehicle_params={1: {"NAV_DLL_ACT": 3}},
    ) as ft:
        vals = ft.call(
            lambda: [
                (
                    v.sysid,
                    v.params["MAV_SYS_ID"],
                    v.params["NAV_DLL_ACT"],
                    v.params["MIS_TAKEOFF_ALT"],
                )
                for v in ft.fleet.vehicles
            ]
        )
    assert vals == [(1, 1, 1, 6.0), (2, 2, 3, 6.0)]  # file < params < vehicle_params


def test_cli_parses_options_and_rejects_bad_ones(tmp_path):
    args = cli.build_parser().parse_args(
        [
            "-n", "3", "--param", "COM_OF_LOSS_T=0.5", "--layout", "circle", "--spacing", "7",
            "--loss", "0.2", "--fault-vehicles", "1", "--home", "47.0,8.0,400",
            "--start", "0,0", "--start", "5,5", "--start", "10,0,-30",
        ]
    )  # fmt: skip
    cfg = cli.config_from_args(args)
    assert cfg.vehicles == 3 and cfg.layout == "circle" and cfg.params == {"COM_OF_LOSS_T": "0.5"}
    assert cfg.home.lat_deg == 47.0 and cfg.home.alt_m == 400.0
    assert cfg.start_ned(2) == (10.0, 0.0, -30.0)
    assert set(cfg.faults) == {1} and cfg.faults[1].loss == 0.2
    for bad, text in [
        (["--param", "NOPE=1"], "unknown PX4 parameter"),
        (["--param", "COM_OF_LOSS_T"], "NAME=VALUE"),
        (["--loss", "2"], "probability"),
        (["--home", "47,8"], "expected 3 numbers"),
    ]:
        with pytest.raises(SystemExit, match=text):
            cli.config_from_args(cli.build_parser().parse_args(bad))


def test_cli_runs_for_duration_on_given_ports(port_block, capsys):
    base = port_block(2)
    t0 = time.monotonic()
    rc = cli.main(
        [
            "-n", "2", "--duration", "0.6", "--bind-host", "127.0.0.1",
            "--offboard-peer-base", str(base), "--offboard-bind-base", str(base + 2),
            "--gcs-bind-base", str(base + 4), "--gcs-peer-port", str(base + 6),
            "--log-level", "WARNING",
        ]
    )  # fmt: skip
    assert rc == 0 and 0.5 < time.monotonic() - t0 < 5.0
    out = capsys.readouterr().out
    assert f"onboard {base + 3} -> {base + 1}" in out


async def test_offboard_failsafe_fires_on_silent_agent_over_lossy_link(port_block):
    base = port_block(1)
    faults = FaultConfig(loss=0.2, latency_ms=20, jitter_ms=10)
    params = {"COM_OF_LOSS_T": 0.5, "MIS_TAKEOFF_ALT": 2.0, "COM_SPOOLUP_TIME": 0.2}
    async with running_fleet(1, base, params=params, faults=faults, seed=3) as fleet:
        v = fleet.vehicles[0]
        v.set_mode(FlightMode.HOLD, fleet.now())
        v.arm(fleet.now())
        v.set_mode(FlightMode.TAKEOFF, fleet.now())
        await wait_until(lambda: v.mode == FlightMode.HOLD and v.in_air, 10.0, "takeoff")
        # an agent streaming setpoints at 20 Hz through the lossy link, then going silent
        loop = asyncio.get_running_loop()
        transport, _ = await loop.create_datagram_endpoint(
            asyncio.DatagramProtocol, local_addr=("127.0.0.1", fleet.config.offboard_peer_base)
        )
        mav = M.MAVLink(None, srcSystem=1, srcComponent=195)  # a companion on the vehicle's sysid
        dest = ("127.0.0.1", fleet.config.offboard_bind_base)
        try:
            for k in range(40):
                sp = M.MAVLink_set_position_target_local_ned_message(
                    0, 1, 1, 1, 0x09C7, 0, 0, 0, 0.5, 0, 0, 0, 0, 0, 0, 0
                )
                transport.sendto(sp.pack(mav), dest)
                mav.seq = (mav.seq + 1) % 256
                if k == 5:
                    cmd = M.MAVLink_command_long_message(1, 1, 176, 0, 129, 6, 0, 0, 0, 0, 0)
                    for _ in range(3):  # resend: 20 % loss
                        transport.sendto(cmd.pack(mav), dest)
                        mav.seq = (mav.seq + 1) % 256
                await asyncio.sleep(0.05)
            assert v.mode == FlightMode.OFFBOARD  # 20 % loss at 20 Hz keeps the signal alive
            await wait_until(lambda: v.mode == FlightMode.RTL, 3.0, "offboard-loss failsafe")
            # the mock's own times: from the last setpoint it received to the failsafe text
            # (a late poll of wait_until on a loaded machine is not part of it)
            fired = [t for t, _, text in v.statustexts if "Failsafe activated" in text]
            assert fired, list(v.statustexts)
            assert 0.45 <= fired[0] - v.last_setpoint_time < 1.3  # COM_OF_LOSS_T = 0.5 s
        finally:
            transport.close()
        assert fleet.faults[0].dropped > 0


def test_latency_and_duplication_seen_by_a_client(port_block):
    base = port_block(1)
    faults = FaultConfig(latency_ms=60, duplicate=1.0)
    with (
        fleet_in_thread(1, base, faults=faults, seed=1) as ft,
        client(ft.config.offboard_peer_base) as c,
    ):
        assert recv(c, "HEARTBEAT", 2.0) is not None
        collect(c, 0.2)
        t0 = time.monotonic()
        c.mav.ping_send(4242, 9, 0, 0)
        pongs = []
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline and len(pongs) < 2:
            m = recv(c, "PING", 0.5, cond=lambda m: m.seq == 9 and m.target_system == 255)
            if m is not None:
                pongs.append((time.monotonic() - t0, m))
        # request duplicated on the way in, reply duplicated on the way out: >= 2 replies
        assert len(pongs) >= 2
        assert pongs[0][0] >= 0.1  # 60 ms each way


def test_gps_noise_scatters_reported_position(port_block):
    base = port_block(1)
    with (
        fleet_in_thread(1, base, faults=FaultConfig(gps_noise_m=2.0), seed=5) as ft,
        client(ft.config.offboard_peer_base) as c,
    ):
        msgs = collect(c, 2.0, "GPS_RAW_INT")
        assert len(msgs) >= 10
        lats = [m.lat for m in msgs]
        spread_m = statistics.pstdev(lats) * 1e-7 * 111_000
        assert 0.5 < spread_m < 6.0
        true_pos = ft.call(lambda: ft.fleet.vehicles[0].position_ned)
        assert true_pos == (0.0, 0.0, 0.0)  # physics untouched; only the report is noisy


async def test_scheduled_freeze_and_dropout(port_block):
    base = port_block(2)
    faults = {0: FaultConfig(freeze_at=0.3, freeze_for=0.5), 1: FaultConfig(dropout_at=0.3)}
    async with running_fleet(2, base, faults=faults) as fleet:
        v0, v1 = fleet.vehicles
        await wait_until(lambda: v0.silent and v1.silent, 2.0, "fault start")
        sent0 = v0.links["onboard"].stats.tx_messages
        await wait_until(lambda: not v0.silent, 2.0, "freeze ends")
        assert fleet.faults[1].dropped_out and v1.silent
        await wait_until(lambda: v0.links["onboard"].stats.tx_messages > sent0, 1.0, "resumed")


async def test_param_store_persists_sets_across_restarts(tmp_path, port_block):
    store = tmp_path / "params.store"
    base = port_block(2)
    async with running_fleet(2, base, param_store=str(store)) as fleet:
        fleet.vehicles[1].params.set("NAV_DLL_ACT", 3)
        fleet.vehicles[0].params.set("MIS_TAKEOFF_ALT", 9.0)
    assert store.exists()
    async with running_fleet(2, base, param_store=str(store)) as fleet:
        v0, v1 = fleet.vehicles
        assert (v0.params["NAV_DLL_ACT"], v1.params["NAV_DLL_ACT"]) == (0, 3)
        assert v0.params["MIS_TAKEOFF_ALT"] == 9.0 and v1.params["MIS_TAKEOFF_ALT"] == 2.5
        assert (v0.params["MAV_SYS_ID"], v1.params["MAV_SYS_ID"]) == (1, 2)


async def test_port_in_use_is_a_clear_error_and_nothing_is_left_bound(port_block):
    from sitl_mock.fleet import FleetBindError
    from sitl_mock.testing import fleet_config, ports_free

    base = port_block(2)
    async with running_fleet(2, base):
        other = MockFleet(fleet_config(2, base))
        with pytest.raises(FleetBindError, match=rf"UDP 127.0.0.1:{base + 2} for vehicle 0"):
            await other.start()
    assert ports_free(base, 2)


async def test_fixed_wing_fleet_batch_physics_climbs_out_and_loiters(port_block):
    base = port_block(2)
    params = {"MIS_TAKEOFF_ALT": 8.0, "NAV_LOITER_RAD": 30.0}
    async with running_fleet(2, base, airframe="fixed_wing", params=params, spacing=50.0) as fleet:
        for v in fleet.vehicles:
            assert v.mav_type == M.MAV_TYPE_FIXED_WING
            assert v.arm(fleet.now())[0]
            v.set_mode(FlightMode.TAKEOFF, fleet.now())
        await wait_until(
            lambda: all(v.mode == FlightMode.HOLD for v in fleet.vehicles), 8.0, "climb-out"
        )
        await asyncio.sleep(1.5)
        for v in fleet.vehicles:
            assert v.altitude >= 7.0 and v.in_air
            speed = math.hypot(*v.velocity_ned[:2])
            assert speed >= float(v.params["FW_AIRSPD_MIN"]) - 0.5  # never hovers
        assert math.dist(fleet.vehicles[0].position_ned, fleet.vehicles[1].position_ned) > 20.0


def test_fixed_wing_airspeed_params_are_per_vehicle_in_the_batch():
    fleet = MockFleet(FleetConfig(vehicles=2, airframe="fixed_wing"))
    from sitl_mock.vehicle import MockVehicle, VehicleConfig

    a = MockVehicle(VehicleConfig(sysid=1, airframe="fixed_wing"), 0.0)
    b = MockVehicle(
        VehicleConfig(sysid=2, airframe="fixed_wing", params={"FW_AIRSPD_MIN": 14.0}), 0.0
    )
    (ka, ma), (kb, mb) = fleet._model_for(a), fleet._model_for(b)
    assert ka != kb and ma.v_min == 10.0 and mb.v_min == 14.0
    assert fleet._model_for(a)[1] is ma  # cached
