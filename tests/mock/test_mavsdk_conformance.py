"""MAVSDK 4.1 (asyncio API) as the client, real UDP on 127.0.0.1, the fleet in real time."""

from __future__ import annotations

import asyncio
import math

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.action import ActionError
from mavsdk.plugins.offboard import OffboardError, PositionNedYaw, VelocityNedYaw
from mavsdk.plugins.telemetry import FlightMode as MavsdkMode
from mavsdk.plugins.telemetry import LandedState

from sitl_mock.modes import FlightMode
from sitl_mock.testing import running_fleet

from .mavsdk_helpers import first_match, mavsdk_systems, wait_for

pytestmark = pytest.mark.timeout(60)


async def test_discovers_several_vehicles_as_distinct_systems(port_block):
    base = port_block(3)
    async with running_fleet(3, base) as fleet:
        ports = [fleet.config.offboard_peer_base + i for i in range(3)]
        async with mavsdk_systems(*ports, timeout=3.0) as (_, systems):
            ids = sorted([await s.get_system_id() for s in systems])
            assert ids == [1, 2, 3]
            positions = {}
            for s in systems:
                tel = TelemetryAsync(s)
                pos = await first_match(
                    tel.subscribe_position(), lambda p: math.isfinite(p.latitude_deg), 2.0
                )
                positions[await s.get_system_id()] = (pos.latitude_deg, pos.longitude_deg)
            # line layout, 5 m apart eastwards: distinct longitudes, same latitude
            lons = [positions[i][1] for i in (1, 2, 3)]
            assert lons[0] < lons[1] < lons[2]
            assert positions[1][0] == pytest.approx(positions[3][0], abs=1e-6)


async def test_arm_takeoff_hold_land_disarm(port_block, fast_flight_params):
    base = port_block(1)
    async with running_fleet(1, base, params=fast_flight_params) as fleet:
        v = fleet.vehicles[0]
        async with mavsdk_systems(fleet.config.offboard_peer_base) as (_, systems):
            s = systems[0]
            act, tel = ActionAsync(s), TelemetryAsync(s)
            await first_match(tel.subscribe_health_all_ok(), bool, 3.0)
            await act.arm()
            assert await first_match(tel.subscribe_armed(), bool, 2.0)
            await act.takeoff()
            await first_match(tel.subscribe_in_air(), bool, 5.0)
            mode = await first_match(
                tel.subscribe_flight_mode(), lambda m: m == MavsdkMode.HOLD, 8.0
            )
            assert mode == MavsdkMode.HOLD
            pos = await first_match(tel.subscribe_position(), lambda p: True, 1.0)
            assert pos.relative_altitude_m == pytest.approx(2.0, abs=0.4)
            await act.land()
            state = await first_match(
                tel.subscribe_landed_state(), lambda st: st == LandedState.ON_GROUND, 8.0
            )
            assert state == LandedState.ON_GROUND
            assert not await first_match(tel.subscribe_armed(), lambda a: not a, 4.0)
            assert "Disarmed by landing" in [t for _, _, t in v.statustexts]


async def test_failing_check_denies_arm_in_air_disarm_denied_kill_works(
    port_block, fast_flight_params
):
    base = port_block(1)
    async with running_fleet(1, base, params=fast_flight_params) as fleet:
        v = fleet.vehicles[0]
        async with mavsdk_systems(fleet.config.offboard_peer_base) as (_, systems):
            s = systems[0]
            act = ActionAsync(s)
            v.fail_arming_check("Preflight Fail: simulated gyro failure")
            with pytest.raises(ActionError) as err:
                await act.arm()
            assert err.value.result.name == "COMMAND_DENIED"
            assert not v.armed
            v.fail_arming_check(None)
            await act.arm()
            await act.takeoff()
            await wait_for(lambda: v.in_air and v.altitude > 1.0, 6.0, "airborne")
            with pytest.raises(ActionError):
                await act.disarm()
            assert v.armed
            await act.kill()
            await wait_for(lambda: not v.armed, 1.0, "killed")


async def test_offboard_velocity_and_position_then_rtl(port_block, fast_flight_params):
    base = port_block(1)
    params = dict(fast_flight_params, MPC_XY_VEL_MAX=6.0, RTL_RETURN_ALT=4.0)
    async with running_fleet(1, base, params=params) as fleet:
        v = fleet.vehicles[0]
        async with mavsdk_systems(fleet.config.offboard_peer_base) as (_, systems):
            s = systems[0]
            act, off, tel = ActionAsync(s), OffboardAsync(s), TelemetryAsync(s)
            await first_match(tel.subscribe_health_all_ok(), bool, 3.0)
            with pytest.raises(OffboardError):
                await off.start()  # no setpoint yet
            await act.arm()
            await act.takeoff()
            await wait_for(lambda: v.mode == FlightMode.HOLD and v.in_air, 8.0, "takeoff->hold")
            await off.set_velocity_ned(VelocityNedYaw(2.0, 0.0, 0.0, 0.0))
            await off.start()
            assert v.mode == FlightMode.OFFBOARD
            await asyncio.sleep(1.5)
            assert v.velocity_ned[0] == pytest.approx(2.0, abs=0.2)
            await off.set_velocity_ned(VelocityNedYaw(20.0, 0.0, 0.0, 0.0))
            await asyncio.sleep(1.5)
            assert v.velocity_ned[0] == pytest.approx(6.0, abs=0.3)  # MPC_XY_VEL_MAX
            await off.set_position_ned(PositionNedYaw(6.0, 3.0, -3.0, 90.0))
            await wait_for(
                lambda: math.dist(v.local_position_ned, (6.0, 3.0, -3.0)) < 0.3, 10.0, "position"
            )
            assert v.yaw == pytest.approx(math.pi / 2, abs=0.1)
            await off.stop()
            await act.return_to_launch()
            max_alt = 0.0

            def landed_home() -> bool:
                nonlocal max_alt
                max_alt = max(max_alt, v.altitude)
                return not v.armed

            await wait_for(landed_home, 20.0, "RTL lands and disarms")
            assert max_alt == pytest.approx(4.0, abs=0.5)  # RTL_RETURN_ALT
            assert math.hypot(*v.local_position_ned[:2]) < 1.0


async def test_offboard_loss_failsafe_when_client_goes_silent(port_block, fast_flight_params):
    base = port_block(1)
    params = dict(fast_flight_params, COM_OF_LOSS_T=0.5)
    async with running_fleet(1, base, params=params) as fleet:
        v = fleet.vehicles[0]
        async with mavsdk_systems(fleet.config.offboard_peer_base) as (_, systems):
            s = systems[0]
            act, off = ActionAsync(s), OffboardAsync(s)
            await wait_for(lambda: v.links["onboard"].stats.rx_messages > 0, 2.0, "client")
            await act.arm()
            await act.takeoff()
            await wait_for(lambda: v.mode == FlightMode.HOLD and v.in_air, 8.0, "takeoff")
            await off.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
            await off.start()
            await asyncio.sleep(1.0)
            assert v.mode == FlightMode.OFFBOARD
        # MAVSDK destroyed: the setpoint stream stops without a mode change
        t_silent = fleet.now()
        await wait_for(lambda: v.mode == FlightMode.RTL, 3.0, "failsafe RTL")
        assert fleet.now() - t_silent < 1.5
        texts = [t for _, _, t in v.statustexts]
        assert "Failsafe activated" in texts
        assert v.system_status() == 5  # MAV_STATE_CRITICAL


async def test_params_get_set_and_list(port_block):
    base = port_block(1)
    async with running_fleet(1, base, params={"COM_OF_LOSS_T": 0.5}) as fleet:
        v = fleet.vehicles[0]
        async with mavsdk_systems(fleet.config.offboard_peer_base) as (_, systems):
            par = ParamAsync(systems[0])
            assert await par.get_param_float("COM_OF_LOSS_T") == pytest.approx(0.5)
            assert await par.get_param_int("COM_OBL_RC_ACT") == 0
            assert await par.get_param_int("MAV_SYS_ID") == 1
            await par.set_param_int("NAV_DLL_ACT", 2)
            assert v.params["NAV_DLL_ACT"] == 2
            await par.set_param_float("MIS_TAKEOFF_ALT", 7.5)
            assert v.params["MIS_TAKEOFF_ALT"] == pytest.approx(7.5)
            everything = await par.get_all_params()
            names = {p.name for p in everything.int_params} | {
                p.name for p in everything.float_params
            }
            assert names == set(v.params.names())
            ints = {p.name: p.value for p in everything.int_params}
            assert ints["NAV_DLL_ACT"] == 2 and ints["COM_DL_LOSS_T"] == 10


async def test_set_rate_changes_measured_rate(port_block):
    base = port_block(1)
    async with running_fleet(1, base) as fleet:
        async with mavsdk_systems(fleet.config.offboard_peer_base) as (_, systems):
            tel = TelemetryAsync(systems[0])
            await tel.set_rate_position(4.0)
            await asyncio.sleep(0.3)
            count = 0
            gen = tel.subscribe_position()

            async def count_for(seconds: float) -> None:
                nonlocal count
                async for _ in gen:
                    count += 1

            with pytest.raises(TimeoutError):
                await asyncio.wait_for(count_for(2.0), 2.0)
            await gen.aclose()
            assert count / 2.0 == pytest.approx(4.0, abs=1.0)  # default is 50 Hz


async def test_silent_vehicle_is_seen_disconnected(port_block):
    base = port_block(2)
    async with running_fleet(2, base) as fleet:
        ports = [fleet.config.offboard_peer_base + i for i in range(2)]
        async with mavsdk_systems(*ports, timeout=3.0) as (_, systems):
            by_id = {await s.get_system_id(): s for s in systems}
            assert await by_id[2].is_connected()
            fleet.freeze(1)
            loop = asyncio.get_running_loop()
            t0 = loop.time()
            while await by_id[2].is_connected():
                assert loop.time() - t0 < 4.5, "not seen as disconnected within 4 s"
                await asyncio.sleep(0.1)
            assert await by_id[1].is_connected()
            fleet.freeze(1, False)
            t0 = loop.time()
            while not await by_id[2].is_connected():
                assert loop.time() - t0 < 3.0
                await asyncio.sleep(0.1)
