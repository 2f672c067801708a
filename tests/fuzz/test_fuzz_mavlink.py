"""Fuzzing the MAVLink input paths: the agent's vehicle link, the swarm bus and the mock.

Well-formed frames (valid CRC, signed where the bus wants it) with drawn field values
(``tests/fuzz/messages.py``). Invariants:
- no exception escapes a handler (the event loop's exception handler and the log stay quiet);
- every setpoint the agent sends is finite and inside the vehicle's limits;
- the mock never moves faster than its limits, and its state stays finite;
- every refusal is counted (frames in = frames dispatched + frames counted as refused or bad).

FUZZ_MESSAGES sets the number of messages per target (default: a short CI run; ``make fuzz``
sets 10^6); FUZZ_SEED the seed (default 0: the CI run is the same every time). Hypothesis
draws the per-batch seeds from FUZZ_SEED, so a failure names the seed that reproduces it.
"""

from __future__ import annotations

import asyncio
import logging
import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from companion.agent.swarm import SWARM_COMPID, SwarmBus
from companion.dialect import mavlink as M
from companion.launch.lockstep import fly_lockstep
from companion.link.signing import Signing
from companion.mission.loader import load_mission
from companion.safety.limits import SetpointLimits
from companion.safety.plausibility import PlausibilityGate
from sitl_mock.vehicle import GCS_LINK, ONBOARD_LINK, MockVehicle, VehicleConfig
from tests.conftest import error_counts
from tests.fuzz.messages import ALL_TYPES, MessageFuzzer

MESSAGES = int(os.environ.get("FUZZ_MESSAGES", "3000"))
SEED = int(os.environ.get("FUZZ_SEED", "0"))
MISSION = load_mission(Path(__file__).parents[1] / "agent" / "quick_line.yaml")
KEY = bytes(range(7, 39))
LIMIT_S = 600 if MESSAGES <= 20_000 else 0  # make fuzz: no time limit (0)


def _types(*names: str) -> list[type]:
    return [M.mavlink_map[getattr(M, f"MAVLINK_MSG_ID_{n}")] for n in names]


# what an autopilot sends an agent (and what the agent reads), plus everything else now and then
AGENT_TYPES = _types(
    "HEARTBEAT", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "ATTITUDE", "EXTENDED_SYS_STATE",
    "SYS_STATUS", "BATTERY_STATUS", "COMMAND_ACK", "MISSION_REQUEST_INT", "MISSION_REQUEST",
    "MISSION_ACK", "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_CURRENT", "MISSION_ITEM_REACHED",
    "HOME_POSITION", "STATUSTEXT", "PARAM_VALUE", "EVENT", "CURRENT_EVENT_SEQUENCE",
    "TIMESYNC", "GPS_RAW_INT", "ESTIMATOR_STATUS", "AUTOPILOT_VERSION", "ALTITUDE",
)  # fmt: skip
# what a GCS or a companion sends a vehicle
MOCK_TYPES = _types(
    "HEARTBEAT", "COMMAND_LONG", "COMMAND_INT", "SET_POSITION_TARGET_LOCAL_NED",
    "SET_POSITION_TARGET_GLOBAL_INT", "SET_ATTITUDE_TARGET", "SET_MODE", "PARAM_REQUEST_LIST",
    "PARAM_REQUEST_READ", "PARAM_SET", "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM",
    "MISSION_REQUEST_LIST", "MISSION_REQUEST_INT", "MISSION_ACK", "MISSION_CLEAR_ALL",
    "MISSION_SET_CURRENT", "PING", "TIMESYNC", "FILE_TRANSFER_PROTOCOL", "REQUEST_EVENT",
)  # fmt: skip
SWARM_TYPES = _types("HEARTBEAT", "GLOBAL_POSITION_INT", "NAMED_VALUE_FLOAT", "NAMED_VALUE_INT")


def fuzz_settings(batches: int):
    return settings(
        max_examples=batches, deadline=None, database=None, derandomize=False,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    )  # fmt: skip


class LogErrors(logging.Handler):
    """Records logged exceptions (a handler that raised is logged with ``log.exception``)."""

    def __init__(self) -> None:
        super().__init__(logging.ERROR)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        if record.exc_info:
            self.records.append(record)


@pytest.fixture
def log_errors():
    h = LogErrors()
    root = logging.getLogger()
    root.addHandler(h)
    try:
        yield h
    finally:
        root.removeHandler(h)


# --- the mock ---------------------------------------------------------------------------------

MOCK_BATCH = 2000  # messages per drawn seed (one mock vehicle's life)


def _mock_limits(v: MockVehicle) -> tuple[float, float]:
    """Horizontal and vertical speed limits of the vehicle as its parameters stand now."""
    xy = max(v.p("MPC_XY_VEL_MAX"), 30.0 if v.mav_type == M.MAV_TYPE_FIXED_WING else 0.0)
    z = max(v.p("MPC_Z_VEL_MAX_UP"), v.p("MPC_Z_VEL_MAX_DN"), v.p("MPC_LAND_SPEED"))
    return xy, z


def _progress(target: str, before: int, after: int) -> None:
    """make fuzz (long runs) prints a line per ~5 % of the frames; the CI run stays quiet."""
    step = max(MESSAGES // 20, 1)
    if MESSAGES > 20_000 and after // step != before // step:
        print(f"{target} fuzz: {after:,} / {MESSAGES:,} frames", flush=True)


def fuzz_mock(batch_seed: int, n: int, errors: LogErrors) -> dict[str, int]:
    cfg = VehicleConfig(sysid=1, params={"COM_RC_IN_MODE": 4}, seed=batch_seed)
    now = 0.0
    v = MockVehicle(cfg, now)
    fz = MessageFuzzer(batch_seed, MOCK_TYPES + ALL_TYPES[::9], sysid=255, compid=190)
    parser = M.MAVLink(None, 250, 1)
    parser.robust_parsing = True
    dt, frames, bad0 = 0.02, 0, 0
    prev = np.array(v.position_ned, dtype=float)
    while frames < n:
        for link in (ONBOARD_LINK, GCS_LINK):
            k = fz.rng.randint(1, 4)
            v.receive(fz.datagram(k), link, ("127.0.0.1", 14550), now)
            frames += k
        v.step(now)
        for _, _, data in v.outgoing():
            fz.observe_datagram(data, parser)
        now += dt
        pos = np.array(v.position_ned, dtype=float)
        vel = np.array(v.velocity_ned, dtype=float)
        assert np.all(np.isfinite(pos)) and np.all(np.isfinite(vel)), (batch_seed, pos, vel)
        xy, z = _mock_limits(v)
        assert math.hypot(vel[0], vel[1]) <= xy * 1.05 + 0.1, (batch_seed, vel, xy)
        assert abs(vel[2]) <= z * 1.05 + 0.1, (batch_seed, vel, z)
        step = pos - prev
        assert math.hypot(step[0], step[1]) <= xy * dt * 1.05 + 0.01 or v.reboot_until, batch_seed
        prev = pos
    assert not errors.records, [r.getMessage() for r in errors.records[:3]]
    bad = sum(lk.stats.rx_bad for lk in v.links.values()) - bad0
    good = sum(lk.stats.rx_messages for lk in v.links.values())
    return {"frames": frames, "handled": good, "bad": bad}


@pytest.mark.timeout(LIMIT_S)
def test_mock_survives_well_formed_frames_and_stays_in_its_limits(log_errors):
    batches = -(-MESSAGES // MOCK_BATCH)
    total = {"frames": 0, "handled": 0, "bad": 0}

    @seed(SEED)
    @fuzz_settings(batches)
    @given(st.integers(0, 2**32 - 1))
    def one(batch_seed: int) -> None:
        r = fuzz_mock(batch_seed, min(MOCK_BATCH, MESSAGES), log_errors)
        before = total["frames"]
        for k in total:
            total[k] += r[k]
        _progress("mock", before, total["frames"])

    one()
    assert total["frames"] >= MESSAGES
    # well-formed frames reach the handlers: only MAVLink 1 and unknown ids are dropped early
    assert total["handled"] >= 0.8 * total["frames"], total
    print("mock fuzz:", total)


# --- the swarm bus ----------------------------------------------------------------------------

SWARM_BATCH = 1000


def fuzz_swarm(batch_seed: int, n: int) -> dict[str, int]:
    sign = Signing(KEY)
    bus = SwarmBus(
        2, MISSION.origin.geo(), port=0, peers=[], roster=MISSION.ids, signing=Signing(KEY),
        gate=PlausibilityGate.for_mission(MISSION, 2),
    )  # fmt: skip
    fz = MessageFuzzer(batch_seed, SWARM_TYPES, sysid=1, compid=SWARM_COMPID, mutate_share=0.7)
    codec = M.MAVLink(None, 1, SWARM_COMPID)
    lat, lon, alt = MISSION.origin.geo().to_int7(np.array([0.0, 0.0, -4.0]))
    fz.observe(codec.global_position_int_encode(0, lat, lon, int(alt * 1000), 4000, 0, 0, 0, 0))
    fz.observe(codec.named_value_int_encode(0, b"SW_PHASE", 1))
    fz.observe(codec.named_value_float_encode(0, b"SW_PRIO", 1.0))
    frames = 0
    for i in range(n):
        how = fz.rng.random()
        data = fz.frame(signing=None if 0.6 <= how < 0.9 else sign)
        if how >= 0.9:  # a broken signature: a flipped bit in the signature
            data = data[:-1] + bytes([data[-1] ^ 1])
        bus.clock.now = lambda i=i: 1.0 + i * 0.01  # type: ignore[method-assign]
        port = (
            40000 if fz.rng.random() < 0.95 else 40000 + fz.rng.randint(1, 2)
        )  # moves now and then
        bus.link._on_bytes(data, ("127.0.0.1", port))
        frames += 1
        for nb in bus.neighbours.values():
            if nb.t_pos > -math.inf:  # a trusted state: finite and inside the gate's limits
                assert np.all(np.isfinite(nb.pos)) and np.all(np.isfinite(nb.vel)), batch_seed
                assert bus.gate is not None and not bus.gate._outside(nb.pos), (batch_seed, nb)
    st_ = bus.link.stats
    refused = bus.link.rejections.total
    # every frame is dispatched, refused (counted) or bad (counted); nothing vanishes
    assert st_.rx_packets + refused + st_.rx_bad == frames, (st_, bus.link.rejections)
    assert st_.rx_bad == 0, st_  # valid CRCs: every refusal has a reason and a source
    assert bus.link.rejections.by_reason["bad_signature"] > 0, bus.link.rejections
    gated = bus.gate.rejections.total if bus.gate is not None else 0
    return {"frames": frames, "dispatched": st_.rx_packets, "refused": refused, "gated": gated}


@pytest.mark.timeout(LIMIT_S)
def test_swarm_bus_refuses_and_counts_what_it_does_not_trust():
    batches = -(-MESSAGES // SWARM_BATCH)
    total = {"frames": 0, "dispatched": 0, "refused": 0, "gated": 0}

    @seed(SEED)
    @fuzz_settings(batches)
    @given(st.integers(0, 2**32 - 1))
    def one(batch_seed: int) -> None:
        r = fuzz_swarm(batch_seed, min(SWARM_BATCH, MESSAGES))
        before = total["frames"]
        for k in total:
            total[k] += r[k]
        _progress("swarm", before, total["frames"])

    one()
    assert total["dispatched"] > 0 and total["refused"] > 0 and total["gated"] > 0, total
    print("swarm fuzz:", total)


# --- the agent (its vehicle link, in lockstep with the mock) ----------------------------------

# per vehicle and tick, on top of the mock's own telemetry (make fuzz: more, to reach 10^6)
AGENT_FRAMES_PER_TICK = int(os.environ.get("FUZZ_AGENT_PER_TICK", "3"))


def _setpoint_problems(raw: bytes, limits: SetpointLimits) -> str | None:
    p = M.MAVLink(None, 250, 1)
    for m in p.parse_buffer(raw) or []:
        if m.get_type() not in ("SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT"):
            continue
        used = [m.vx, m.vy, m.vz] if not m.type_mask & 0b111000 else []
        if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED" and not m.type_mask & 0b111:
            used += [m.x, m.y, m.z]
        if not all(math.isfinite(x) for x in used + [m.yaw, m.yaw_rate]):
            return f"non-finite setpoint {m}"
        if not m.type_mask & 0b111000:
            if math.hypot(m.vx, m.vy) > limits.max_speed_xy + 1e-3:
                return f"horizontal speed over the limit {m}"
            if -m.vz > limits.max_speed_up + 1e-3 or m.vz > limits.max_speed_down + 1e-3:
                return f"vertical speed over the limit {m}"
    return None


async def fuzz_agent(
    batch_seed: int, n: int, max_time_s: float, per_tick: int = AGENT_FRAMES_PER_TICK
) -> dict[str, int]:
    fuzzers = {
        vid: MessageFuzzer(batch_seed * 7 + vid, AGENT_TYPES + ALL_TYPES[::7], sysid=vid)
        for vid in MISSION.ids
    }
    limits = SetpointLimits.from_mission(MISSION)
    problems: list[str] = []
    sent = [0]
    injected_far = [0]

    def hook(raw: bytes, direction: str, sysid: int) -> None:
        if direction == "tx":
            why = _setpoint_problems(raw, limits)
            if why:
                problems.append(why)
        else:
            fz = fuzzers.get(sysid)
            if fz is not None:
                p = fz.codec(250, 250)
                for m in p.parse_buffer(raw) or []:
                    fz.observe(m)

    def inject(vid: int, now: float) -> list[bytes]:
        if sent[0] >= n:
            return []
        fz = fuzzers[vid]
        out = []
        for _ in range(per_tick):
            m = fz.message()
            if m.get_type() == "GLOBAL_POSITION_INT" and abs(m.lat) > 900_000_000:
                injected_far[0] += 1  # must be refused by the own-telemetry gate
            out.append(m.pack(fz.codec(*fz.source())))
        sent[0] += len(out)
        return [b"".join(out)]

    loop = asyncio.get_running_loop()
    escaped: list[dict] = []
    loop.set_exception_handler(lambda _loop, ctx: escaped.append(ctx))
    try:
        report = await fly_lockstep(
            MISSION, max_time_s=max_time_s, inject=inject, raw_hook=hook, seed=batch_seed % 1000,
            params={"MPC_LAND_SPEED": 1.5, "COM_DISARM_LAND": 1.0},
        )  # fmt: skip
    finally:
        loop.set_exception_handler(None)
    assert not escaped, [str(c.get("exception") or c.get("message")) for c in escaped[:3]]
    assert len(report.results) + len(report.unfinished) == len(MISSION.ids)  # a crash raises
    assert not problems, problems[:3]
    refused = sum(r.total for r in report.rejections.values())
    assert refused >= injected_far[0], (refused, injected_far[0])
    outcomes = [r.outcome for r in report.results]
    return {"frames": sent[0], "refused": refused, "completed": outcomes.count("completed")}


@pytest.mark.logged_errors  # a fuzzed flight may end in a clear, logged error (a failsafe)
@pytest.mark.timeout(LIMIT_S)
async def test_agent_survives_fuzzed_autopilot_frames_and_sends_only_sane_setpoints(log_errors):
    rng = np.random.default_rng(SEED)
    total = {"frames": 0, "refused": 0, "completed": 0, "flights": 0}
    while total["frames"] < MESSAGES:  # a flight sends up to 20k frames (it may end sooner)
        n = min(MESSAGES - total["frames"], 20_000)
        r = await fuzz_agent(int(rng.integers(2**31)), n, max_time_s=90.0)
        for k in r:
            total[k] += r[k]
        total["flights"] += 1
        if MESSAGES > 20_000:  # make fuzz: progress
            print("agent fuzz flight", total["flights"], r, flush=True)
    assert total["refused"] > 0, total
    assert not log_errors.records, [r.getMessage() for r in log_errors.records[:3]]
    assert not error_counts()  # nothing swallowed either (handler/rx/tick error counters)
    print("agent fuzz:", total)


def test_observing_a_datagram_skips_only_frames_of_unfuzzed_types() -> None:
    """observe_datagram (header walk) keeps exactly what decoding everything would: MAVLink 2,
    signed MAVLink 2 and MAVLink 1 frames of fuzzed and other types in one datagram."""
    c2 = M.MAVLink(None, srcSystem=1, srcComponent=1)
    signed = Signing(KEY, wallclock=lambda: 1.7e9).codec(1, 1)
    c1 = M.MAVLink(None, srcSystem=1, srcComponent=1)
    c1.WIRE_PROTOCOL_VERSION = "1.0"
    frames = [
        c2.heartbeat_encode(2, 12, 0, 0, 4).pack(c2),
        c2.attitude_encode(1, 0.1, 0.2, 0.3, 0, 0, 0).pack(c2),  # not fuzzed below
        signed.command_ack_encode(400, 0).pack(signed),
        c2.sys_status_encode(0, 0, 0, 500, 12000, -1, 90, 0, 0, 0, 0, 0, 0).pack(c2),
    ]
    data = b"".join(frames) + M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(c1)
    types = _types("HEARTBEAT", "COMMAND_ACK", "SYS_STATUS")
    full, walked = MessageFuzzer(0, types), MessageFuzzer(0, types)
    p_full, p_walk = M.MAVLink(None, 250, 1), M.MAVLink(None, 250, 1)
    p_full.robust_parsing = p_walk.robust_parsing = True
    for m in p_full.parse_buffer(data) or []:
        full.observe(m)
    walked.observe_datagram(data, p_walk)
    assert sorted(walked.seen) == sorted(full.seen) == sorted(t.id for t in types)
    assert {k: m.to_dict() for k, m in walked.seen.items()} == {
        k: m.to_dict() for k, m in full.seen.items()
    }
