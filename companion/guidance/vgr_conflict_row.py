"""VGR avoidance decisions for one row (an agent's own) with live conflicts, in scalars.

``VirtualGuidanceRoute._resolve`` / ``_latch`` decide who avoids in every pair and which way
with ~150 numpy calls on arrays of a few pairs (~0.3 ms a tick while a conflict lasts, ~2 %
of a 20 ms control period). An agent only needs its own row, and only its live pairs
(U above the latch's release level) can change anything: the decisions of the others are
masked out of every sum, and the row's riskiest pair is live whenever there is a decision
at all. So this module runs the same formulas, in the same operation order, in ``math``
scalars over those one or two pairs (``vgr_fuzzy.fuzzy_priority_one``,
``vgr_risk.alignment_side_one``, ...). tests/guidance/test_vgr_one_row.py compares outputs
and the latch memory with the vectorised path, tick by tick.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .base import FormationState
from .vgr_fuzzy import fuzzy_priority_one, manoeuvring_potential_one
from .vgr_risk import alignment_side_one, avoidance_side_one

if TYPE_CHECKING:
    from .vgr import VirtualGuidanceRoute

_CODE = 1 << 31  # pair code = lower id * _CODE + higher id (as vgr._CODE)


class RowAvoidance(NamedTuple):
    """The avoidance layer's result for one row in scalars (the one-row path)."""

    risk_max: float = 0.0
    avoiding: bool = False
    d_upsi: float = 0.0
    d_gamma: float = 0.0
    prio_value: float = math.nan
    d_speed: float = 0.0
    alt_target: float = math.nan


class LivePair(NamedTuple):
    """One live pair of the agent's row: the other's row, U and the conflict prediction
    (``vgr_risk.pair_conflicts``' times and miss vector, j relative to the agent)."""

    j: int
    u: float
    t_i: float
    t_j: float
    mx: float
    my: float


class _Views(NamedTuple):
    """A pair's fresh decision from both sides (before the latch)."""

    i_avoids: bool
    side_i: float
    side_j: float
    vs_i: float
    vs_j: float
    val_i: float  # the agent's own fuzzy priority value in this pair
    id_j: int


class _Decision(NamedTuple):
    """A pair's resolved decision from the agent's side: does it avoid, which way."""

    i_avoids: bool
    side: float
    vs: float
    val_i: float  # the agent's own fuzzy priority value in this pair


def resolve_row(
    law: VirtualGuidanceRoute,
    state: FormationState,
    row: int,
    live: list[LivePair],
    u_max: float,
    track: np.ndarray,
    rates: np.ndarray,
    slots: np.ndarray | None,
) -> RowAvoidance:
    """``_resolve`` (and ``_latch``) for one row whose live pairs are ``live`` (pair order).

    ``slots``: every row's slot (the "slot" side rule needs them; None otherwise)."""
    p = law.params
    pos = np.asarray(state.pos, dtype=float)
    vel = np.asarray(state.vel, dtype=float)
    ids = state.ids
    own_id = int(ids[row])
    hier = state.priorities()
    health = state.health
    pxi, pyi, pzi = pos[row].tolist()
    vxi, vyi, vzi = vel[row].tolist()
    own = _Vehicle(
        float(track[row]), float(rates[row]), math.sqrt(vxi * vxi + vyi * vyi + vzi * vzi),
        1.0 if health is None else float(health[row]), vxi, vyi,
    )  # fmt: skip
    slot_rule = p.avoid_side_rule == "slot"
    if slot_rule:
        sxi, syi = slots[row, :2].tolist()
    views = []
    for pair in live:
        j = pair.j
        pxj, pyj, pzj = pos[j].tolist()
        vxj, vyj, vzj = vel[j].tolist()
        oth = _Vehicle(
            float(track[j]), float(rates[j]),
            math.sqrt(vxj * vxj + vyj * vyj + vzj * vzj),
            1.0 if health is None else float(health[j]), vxj, vyj,
        )  # fmt: skip
        side_i = _side(p.avoid_side_rule, own, oth, pair.mx, pair.my)
        side_j = _side(p.avoid_side_rule, oth, own, -pair.mx, -pair.my)
        if slot_rule:
            sxj, syj = slots[j, :2].tolist()
            side_i = _keep_slot_side(side_i, own.track, sxi - sxj, syi - syj, pxi - pxj,
                                     pyi - pyj, p.protect_radius)  # fmt: skip
            side_j = _keep_slot_side(side_j, oth.track, sxj - sxi, syj - syi, pxj - pxi,
                                     pyj - pyi, p.protect_radius)  # fmt: skip
        val_i = _priority_value(own, side_i, p, law)
        val_j = _priority_value(oth, side_j, p, law)
        hi, hj = float(hier[row]), float(hier[j])
        lower_hier = hi < hj or (hi == hj and own_id > int(ids[j]))
        diff = val_i - val_j if p.priority_rule == "table" else val_j - val_i
        i_avoids = diff > 0 if abs(diff) > p.tie_tolerance else lower_hier
        z_i = pzi + vzi * pair.t_i
        z_j = pzj + vzj * pair.t_j
        vs_i = 1.0 if z_i <= z_j else -1.0
        vs_j = 1.0 if z_j <= z_i else -1.0
        views.append(_Views(i_avoids, side_i, side_j, vs_i, vs_j, val_i, int(ids[j])))
    if p.latch_decisions:
        decisions = _latch_row(law, own_id, live, views)
    else:
        decisions = [_Decision(v.i_avoids, v.side_i, v.vs_i, v.val_i) for v in views]
    return _commands(p, law._live_risk, live, decisions, u_max, own.track, pxi, pyi, pos)


class _Vehicle(NamedTuple):
    """What the side rule and the manoeuvring potential need of one vehicle."""

    track: float
    rate: float
    speed: float
    health: float
    vx: float
    vy: float


def _side(rule: str, me: _Vehicle, other: _Vehicle, mx: float, my: float) -> float:
    """The turn direction rule (``alignment_side`` / ``avoidance_side``) for ``me``."""
    if rule in ("align", "slot"):
        return alignment_side_one(me.track, other.track, me.vx, me.vy, mx, my)
    return avoidance_side_one(me.vx, me.vy, mx, my)


def _keep_slot_side(
    side: float, track: float, dsx: float, dsy: float, dpx: float, dpy: float, protect: float
) -> float:
    """The "slot" rule: stay on one's own side of the other's slot when no crossing is
    needed (the current lateral order already is the slot order)."""
    rx, ry = -math.sin(track), math.cos(track)
    lat = dsx * rx + dsy * ry
    if abs(lat) > protect and (dpx * rx + dpy * ry) * lat > 0:
        return 1.0 if lat > 0 else -1.0
    return side


def _priority_value(me: _Vehicle, side: float, p, law: VirtualGuidanceRoute) -> float:
    """Fuzzy priority value (higher = avoids) of ``me`` turning ``side``."""
    mp = manoeuvring_potential_one(
        me.rate, side, me.speed, p.v_min, p.v_max, math.radians(p.mp_turn_rate_deg)
    )
    return fuzzy_priority_one(me.health, mp)


def _latch_row(
    law: VirtualGuidanceRoute, own_id: int, live: list[LivePair], views: list[_Views]
) -> list[_Decision]:
    """``_latch`` for one row's live pairs: a held conflict keeps its decision, a new one
    (U above the threshold) is remembered, the agent's released ones are forgotten."""
    p = law.params
    mem = law._conflicts
    codes = mem["code"].tolist()
    where = {c: k for k, c in enumerate(codes)}
    out = []
    live_codes = set()
    added: list[tuple[int, int, float, float]] = []
    for pair, (i_avoids, side_i, side_j, vs_i, vs_j, val_i, id_j) in zip(live, views, strict=True):
        code = min(own_id, id_j) * _CODE + max(own_id, id_j)
        live_codes.add(code)
        k = where.get(code)
        if k is not None:  # held: the remembered decision
            av_id = int(mem["avoider"][k])
            i_av = av_id == own_id
            side = float(mem["side"][k]) if i_av else side_i
            vs = float(mem["vs"][k]) if i_av else vs_i
        elif pair.u > p.risk_threshold:  # new: decided now, remembered
            i_av = i_avoids
            added.append((code, own_id if i_avoids else id_j, side_i if i_avoids else side_j,
                          vs_i if i_avoids else vs_j))  # fmt: skip
            side, vs = side_i, vs_i
        else:  # live but below the threshold, not remembered: this tick's decision
            i_av, side, vs = i_avoids, side_i, vs_i
        out.append(_Decision(i_av, side, vs, val_i))
    keep = [not _involves(c, own_id) or c in live_codes for c in codes]
    if added or not all(keep):
        _store(law, [k for k, ok in enumerate(keep) if ok], added)
    return out


def _involves(code: int, vid: int) -> bool:
    """Whether pair ``code`` is about vehicle ``vid``."""
    return code // _CODE == vid or code % _CODE == vid


def forget_row(law: VirtualGuidanceRoute, own_id: int) -> None:
    """``_latch`` with no live pair: forget the agent's remembered conflicts."""
    codes = law._conflicts["code"].tolist()
    keep = [k for k, c in enumerate(codes) if not _involves(c, own_id)]
    if len(keep) < len(codes):
        _store(law, keep, [])


def _store(law: VirtualGuidanceRoute, keep: list[int], added: list[tuple]) -> None:
    """The latch memory: rows ``keep`` of the old one plus ``added``, sorted by code."""
    mem = law._conflicts
    rows = [
        (c, a, s, v)
        for c, a, s, v in zip(
            mem["code"][keep].tolist(), mem["avoider"][keep].tolist(),
            mem["side"][keep].tolist(), mem["vs"][keep].tolist(), strict=True,
        )
    ] + added  # fmt: skip
    rows.sort()
    law._conflicts = {
        "code": np.array([r[0] for r in rows], dtype=np.int64),
        "avoider": np.array([r[1] for r in rows], dtype=np.int64),
        "side": np.array([r[2] for r in rows], dtype=float),
        "vs": np.array([r[3] for r in rows], dtype=float),
    }


def _commands(
    p, live_risk: float, live: list[LivePair], dec: list[_Decision], u_max: float,
    trk: float, pxi: float, pyi: float, pos: np.ndarray,
) -> RowAvoidance:  # fmt: skip
    """The corrections of ``_resolve`` from the decided pairs (the same sums in pair order:
    the strongest conflict sets the magnitude, risk-weighted sides the direction)."""
    weight = side_sum = vert_sum = s_max = s_slow = 0.0
    cos_t, sin_t = math.cos(trk), math.sin(trk)
    behind = -0.5 * p.protect_radius
    avoiding = False
    alt_target = math.nan
    held_u = -math.inf
    prio, prio_u = math.nan, -math.inf
    for pair, d in zip(live, dec, strict=True):
        u = pair.u
        if u >= prio_u:  # the riskiest pair (the last of equals, as the lexsort)
            prio, prio_u = d.val_i, u
        if not d.i_avoids:
            continue
        if u > p.risk_threshold:
            avoiding = True
            strength = min(max((u / p.risk_threshold - 1.0) / (p.risk_full - 1.0), 0.0), 1.0)
            weight += u
            side_sum += u * d.side
            vert_sum += u * d.vs
            s_max = max(s_max, strength)
            pxj, pyj = pos[pair.j, :2].tolist()
            if (pxj - pxi) * cos_t + (pyj - pyi) * sin_t >= behind:  # the other is ahead
                s_slow = max(s_slow, strength)
        if p.avoid_vsep > 0 and u > live_risk and u >= held_u:
            # hold a vertical offset from the riskiest held conflict's other vehicle
            held_u = u
            alt_target = -float(pos[pair.j, 2]) + d.vs * p.avoid_vsep
    wsafe = max(weight, 1e-300)
    d_upsi = d_gamma = 0.0
    if weight > 0:
        d_upsi = 0.0 + s_max * math.radians(p.avoid_turn_rate_deg) * side_sum / wsafe
        d_gamma = 0.0 + s_max * math.radians(p.avoid_gamma_deg) * vert_sum / wsafe
    return RowAvoidance(u_max, avoiding, d_upsi, d_gamma, prio, 0.0 - s_slow * p.avoid_speed,
                        alt_target)  # fmt: skip
