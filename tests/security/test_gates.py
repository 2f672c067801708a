"""Plausibility gates, phase confirmation, address pins and bounded peer learning (pure parts)."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

from companion.dialect import mavlink
from companion.link.pinning import AddressPins
from companion.link.transports import UdpTransport
from companion.mission.loader import load_mission
from companion.safety.plausibility import (
    GateConfig,
    OwnTelemetryGate,
    PhaseFilter,
    PlausibilityGate,
    uncertainty_m,
)

DEMO = load_mission("missions/demo.yaml")
Z = np.zeros(3)


def test_neighbour_gate_refuses_each_kind_and_counts_it() -> None:
    g = PlausibilityGate.for_mission(DEMO, own_sysid=2)
    assert g.neighbour(3, np.array([-8.0, -8.0, -10.0]), Z, 0.0)
    cases = [
        (3, [math.nan, 0, -10], Z, "non_finite"),
        (3, [-8, -8, -10], [0, 0, math.inf], "non_finite"),
        (3, [-8, -8, -10], [40.0, 0, 0], "too_fast"),
        (3, [-8, -8.5, -10], [0, 0, 9.0], "too_fast"),
        (1, [0, 300, -10], Z, "outside_fence"),  # the fake leader 300 m east
        (1, [0, 0, -200], Z, "outside_fence"),  # above max_alt 30 m + margin
        (3, [-8, 8, -10], Z, "impossible_jump"),  # 16 m in 10 ms
        (2, [-8, 8, -10], Z, "own_sysid"),
        (7, [0, 0, -10], Z, "not_in_roster"),
    ]
    for sid, p, v, why in cases:
        before = g.rejections.by_reason[why]
        assert not g.neighbour(sid, np.array(p, float), np.array(v, float), 0.01), why
        assert g.rejections.by_reason[why] == before + 1, why
    # the same 16 m is possible after long enough: not forgotten, and not stuck either
    assert g.neighbour(3, np.array([-8.0, 8.0, -10.0]), Z, 2.0)
    assert g.rejections.by_source[3]["impossible_jump"] == 1
    assert g.value(1, "SW_PHASE", 5.0) and not g.value(1, "SW_PHASE", 99.0)
    assert not g.value(1, "SW_HLTH", math.nan) and not g.value(1, "SW_ROLE", 7.0)
    assert not g.value(1, "SW_EVIL", 1.0)
    assert g.value(1, "SW_PACC", 0.5) and g.value(1, "SW_PACC", 0.0)
    assert not g.value(1, "SW_PACC", -0.1) and not g.value(1, "SW_PACC", 5000.0)
    assert uncertainty_m(2.0, g.cfg) > uncertainty_m(1.0, g.cfg) > 0 == uncertainty_m(0.0, g.cfg)
    with pytest.raises(ValueError, match="pos_margin_m"):
        GateConfig(pos_margin_m=math.nan)


def test_phase_ending_needs_consistent_reports() -> None:
    f = PhaseFilter()
    assert f.report(5, 6, 0.0) == 5  # one ENDING: not believed
    assert f.report(5, 5, 0.5) == 5  # the real leader still in formation: reset
    assert f.report(5, 6, 0.6) == 5 and f.report(5, 6, 0.7) == 5 and f.report(5, 6, 0.8) == 5
    assert f.report(5, 6, 1.1) == 5  # three in a row but only 0.5 s
    assert f.report(5, 6, 1.6) == 6  # repeated over a second: the leader really ends
    assert f.report(6, 7, 2.0) == 7  # ENDING -> DONE at once
    assert f.unconfirmed == 5


def gpi(lat_e7: int, lon_e7: int, alt_mm: int, vx: int = 0):
    c = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    return c.global_position_int_encode(0, lat_e7, lon_e7, alt_mm, 10000, vx, 0, 0, 65535)


def test_own_telemetry_gate_refuses_spoof_and_reports_it_once() -> None:
    g = OwnTelemetryGate.for_mission(DEMO, 1)
    home = (473977420, 85455940, 498000)  # 10 m above the origin
    assert g(gpi(*home), 0.0) and not g.refused_since(-1.0)
    spoof = gpi(-250_000_000, home[1], 2_147_000_000)  # ~8000 km south, 2147 km up
    assert not g(spoof, 0.02)
    assert g.refused_since(0.0)  # the tick after the refusal sees it (the agent hovers)
    assert g(gpi(*home), 0.5) and not g.refused_since(0.05)  # the next ticks do not
    assert not g(gpi(*home, vx=5000), 1.1)  # 50 m/s
    assert g.rejections.by_reason == {"outside_fence": 1, "too_fast": 1}
    c = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    local = c.local_position_ned_encode(0, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert not g(local, 1.2) and g.rejections.by_reason["non_finite"] == 1
    assert g(c.heartbeat_encode(2, 12, 0, 0, 3), 1.3)  # other messages pass untouched


def test_pins_hold_until_silence_or_signature() -> None:
    p = AddressPins(silence_s=3.0)
    real, spoof = ("127.0.0.1", 14580), ("127.0.0.1", 40000)
    assert p.admit(1, real, 0.0)
    assert not p.admit(1, spoof, 0.5)  # hijack refused while the real one speaks
    assert p.admit(1, real, 1.0) and not p.admit(1, spoof, 3.9)
    assert p.admit(1, spoof, 4.1)  # the old address fell silent > 3 s: accepted, logged
    assert p.address(1) == spoof and p.moved == 1
    assert p.admit(1, real, 4.2, signed=True)  # a valid signature moves it at once
    p.configure(2, real)
    assert not p.admit(2, spoof, 100.0)  # configured pins do not move on silence
    assert p.admit(5, None, 0.0)  # stream transports are not pinned


def test_a_re_homing_sysid_logs_its_moves_at_most_once_a_minute(caplog) -> None:
    """Moves still happen and are counted; the log gets one line per minute per sysid, and
    that line says how many moves it left out."""
    p = AddressPins(silence_s=3.0)
    with caplog.at_level(logging.WARNING, logger="companion.link.pinning"):
        for k in range(40):  # a new address every 4 s (the old one silent): 40 moves in 160 s
            assert p.admit(7, ("127.0.0.1", 40000 + k), 4.0 * k)
    moves = [r.getMessage() for r in caplog.records if "moved" in r.getMessage()]
    assert p.moved == 39
    assert len(moves) == 3  # at 4 s, 64 s, 124 s
    assert "14 more moves" in moves[1] and "14 more moves" in moves[2]


def test_udp_learns_only_valid_senders_bounded_and_expiring() -> None:
    t = UdpTransport("in", "127.0.0.1", 0, max_peers=2, peer_ttl_s=10.0)
    t.add_peer("127.0.0.1", 15000)
    for k in range(3000):  # junk never reaches learn(): the link only learns valid frames
        t._on_datagram(b"\x00", ("127.0.0.1", 30000 + k))
    assert t.peers() == [("127.0.0.1", 15000)]
    for k in range(5):
        t.learn(("127.0.0.1", 31000 + k), float(k))
    assert len(t.peers()) == 3 and t.peers_refused == 3
    t.expire(20.0)
    assert t.peers() == [("127.0.0.1", 15000)]  # configured peers are permanent


def test_fence_verdicts_reuse_only_what_cannot_have_changed(monkeypatch) -> None:
    """A walk out through the fence and back: every verdict equals the exact check's, and the
    polygon distance runs only when a report may have crossed (not at telemetry rate)."""
    g = PlausibilityGate.for_mission(DEMO, own_sysid=None)
    exact = PlausibilityGate.for_mission(DEMO, own_sysid=None)
    assert g.fence is not None
    calls = {"n": 0}
    real = type(g.fence).horizontal_margin

    def counted(self, pos):
        calls["n"] += 1
        return real(self, pos)

    east = np.concatenate([np.linspace(0.0, 400.0, 800), np.linspace(400.0, 0.0, 800)])
    verdicts, truth = [], []
    for e in east:
        p = np.array([0.0, e, -10.0])
        exact._fence_memo.clear()
        truth.append(exact._outside(p, 1))
    monkeypatch.setattr(type(g.fence), "horizontal_margin", counted)
    for e in east:
        verdicts.append(g._outside(np.array([0.0, e, -10.0]), 1))
    assert verdicts == truth
    assert any(truth) and not all(truth)  # it really went out and came back
    assert calls["n"] < len(east) / 4
