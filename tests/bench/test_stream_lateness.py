"""A starved mock sends fewer messages and counts them; it never sends old samples as new."""

from __future__ import annotations

from companion.dialect import mavlink as M
from sitl_mock.streams import ONBOARD, StreamScheduler

GPI = M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT  # 50 Hz onboard
ATT = M.MAVLINK_MSG_ID_ATTITUDE  # 100 Hz onboard


def _due(s: StreamScheduler, now: float) -> dict[int, int]:
    return dict(s.due(now))


def test_on_time_ticks_send_every_message_including_sub_tick_slots():
    s = StreamScheduler(ONBOARD, 0.0)
    s.physics_period = 0.02
    _due(s, 0.0)  # the first tick at the scheduler's start
    sent = {GPI: 0, ATT: 0}
    for k in range(1, 51):  # one second of 50 Hz ticks
        d = _due(s, k * 0.02)
        for m in sent:
            sent[m] += d.get(m, 0)
    assert sent[GPI] in (49, 50, 51)
    assert sent[ATT] in (99, 100, 101)  # two slots per 50 Hz tick
    assert s.late == 0


def test_a_late_tick_sends_one_fresh_sample_and_counts_the_rest():
    s = StreamScheduler(ONBOARD, 0.0)
    s.physics_period = 0.02
    _due(s, 0.0)
    _due(s, 0.02)
    d = _due(s, 0.12)  # 100 ms late: 5 GPI slots and 10 ATTITUDE slots went by
    assert d[GPI] == 1 and d[ATT] == 1
    assert s.late >= 4 + 9
    assert s.late_by[GPI] == 4 and s.late_by[ATT] == 9  # per stream, for rate checks
    assert sum(s.late_by.values()) == s.late


def test_physics_at_10_hz_cannot_pass_for_50_hz_streams():
    s = StreamScheduler(ONBOARD, 0.0)
    s.physics_period = 0.02  # nominal 50 Hz, but the process only manages 10 Hz
    _due(s, 0.0)
    gpi = sum(_due(s, k * 0.1).get(GPI, 0) for k in range(1, 11))
    assert gpi == 10  # the message rate shows the slow physics (was: ~50 in bursts)
