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
_MEMORY = {"code": np.int64, "avoider": np.int64, "side": np.float64, "vs": np.float64}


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


class _Decision(NamedTuple):
    """A pair's decision from the agent's side: does it avoid, which way (side and vs
    matter only when it avoids)."""

    i_avoids: bool
    side: float
    vs: float


class _Vehicle(NamedTuple):
    """What the side rule and the manoeuvring potential need of one vehicle."""

    track: float
    rate: float
    speed: float
    health: float
    vx: float
    vy: float


def _vehicle(state: FormationState, k: int, track: np.ndarray, rates: np.ndarray) -> _Vehicle:
    """Row ``k``'s track, track rate, speed (the array form's sqrt of the summed squares,
    bit for bit), health (1 if unknown) and horizontal velocity."""
    vx, vy, vz = np.asarray(state.vel[k], dtype=float).tolist()
    health = 1.0 if state.health is None else float(state.health[k])
    return _Vehicle(float(track[k]), float(rates[k]), math.sqrt(vx * vx + vy * vy + vz * vz),
                    health, vx, vy)  # fmt: skip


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

    A held conflict (latched) needs no fresh decision: its remembered one is used, and only
    the riskiest pair's own fuzzy value is computed (the ``priority_value`` diagnostic).
    ``slots``: every row's slot (the "slot" side rule needs them; None otherwise)."""
    p = law.params
    pos = np.asarray(state.pos, dtype=float).tolist()  # rows as lists: one call, not one a row
    slots = slots.tolist() if slots is not None else None
    ids = state.ids
    own_id = int(ids[row])
    own = _vehicle(state, row, track, rates)
    pxi, pyi, pzi = pos[row]
    vzi = float(state.vel[row][2])
    mp_rate = math.radians(p.mp_turn_rate_deg)
    latch = p.latch_decisions
    mem = law._conflicts
    where = {c: k for k, c in enumerate(mem["code"].tolist())} if latch else {}
    riskiest = max(range(len(live)), key=lambda n: (live[n].u, n))  # the last of equals
    hier = None
    decisions = []
    live_codes = set()
    added: list[tuple[int, int, float, float]] = []
    prio = math.nan
    for n, pair in enumerate(live):
        j = pair.j
        id_j = int(ids[j])
        code = min(own_id, id_j) * _CODE + max(own_id, id_j)
        live_codes.add(code)
        k = where.get(code)
        if k is not None:  # held: the remembered decision
            i_av = int(mem["avoider"][k]) == own_id
            side, vs = (float(mem["side"][k]), float(mem["vs"][k])) if i_av else (0.0, 0.0)
            decisions.append(_Decision(i_av, side, vs))
            if n == riskiest:
                side_i = _side(p, own, _vehicle(state, j, track, rates), pair, row, j, pos, slots)
                prio = _priority_value(own, side_i, p, mp_rate)
            continue
        # a fresh decision: both vehicles' sides and fuzzy values (lower value keeps course)
        oth = _vehicle(state, j, track, rates)
        rev = LivePair(row, pair.u, pair.t_j, pair.t_i, -pair.mx, -pair.my)
        side_i = _side(p, own, oth, pair, row, j, pos, slots)
        side_j = _side(p, oth, own, rev, j, row, pos, slots)
        val_i = _priority_value(own, side_i, p, mp_rate)
        val_j = _priority_value(oth, side_j, p, mp_rate)
        if n == riskiest:
            prio = val_i
        if hier is None:
            hier = state.priorities()
        hi, hj = float(hier[row]), float(hier[j])
        lower_hier = hi < hj or (hi == hj and own_id > id_j)
        diff = val_i - val_j if p.priority_rule == "table" else val_j - val_i
        i_avoids = diff > 0 if abs(diff) > p.tie_tolerance else lower_hier
        z_i = pzi + vzi * pair.t_i
        z_j = pos[j][2] + float(state.vel[j][2]) * pair.t_j
        vs_i = 1.0 if z_i <= z_j else -1.0
        vs_j = 1.0 if z_j <= z_i else -1.0
        decisions.append(_Decision(i_avoids, side_i, vs_i))
        if latch and pair.u > p.risk_threshold:  # a new conflict: remember the decision
            added.append((code, own_id if i_avoids else id_j, side_i if i_avoids else side_j,
                          vs_i if i_avoids else vs_j))  # fmt: skip
    if latch:
        # keep live decisions and those about other vehicles; forget the agent's released ones
        keep = [k for c, k in where.items() if c in live_codes or not _involves(c, own_id)]
        if added or len(keep) < len(where):
            _store(law, keep, added)
    return _commands(p, law._live_risk, live, decisions, u_max, prio, own.track, pxi, pyi, pos)


def _side(
    p, me: _Vehicle, other: _Vehicle, pair: LivePair, k: int, j: int, pos: list[list[float]],
    slots: list[list[float]] | None,
) -> float:  # fmt: skip
    """The turn direction (+1 right) of row ``k`` (``me``) in its conflict with row ``j``
    (``pair``: seen from ``k``): ``alignment_side`` / ``avoidance_side``, and the "slot"
    rule's own side of the other's slot when no crossing is needed (the current lateral
    order already is the slot order)."""
    if p.avoid_side_rule == "miss":
        return avoidance_side_one(me.vx, me.vy, pair.mx, pair.my)
    side = alignment_side_one(me.track, other.track, me.vx, me.vy, pair.mx, pair.my)
    if p.avoid_side_rule == "slot" and slots is not None:
        (skx, sky, _), (sjx, sjy, _) = slots[k], slots[j]
        (pkx, pky, _), (pjx, pjy, _) = pos[k], pos[j]
        rx, ry = -math.sin(me.track), math.cos(me.track)
        lat = (skx - sjx) * rx + (sky - sjy) * ry
        if abs(lat) > p.protect_radius and ((pkx - pjx) * rx + (pky - pjy) * ry) * lat > 0:
            return 1.0 if lat > 0 else -1.0
    return side


def _priority_value(me: _Vehicle, side: float, p, mp_rate: float) -> float:
    """Fuzzy priority value (higher = avoids) of ``me`` turning ``side``."""
    mp = manoeuvring_potential_one(me.rate, side, me.speed, p.v_min, p.v_max, mp_rate)
    return fuzzy_priority_one(me.health, mp)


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
    """The latch memory: rows ``keep`` of the old one plus ``added``, sorted by code (the
    vectorised ``_latch``'s np.unique order; codes are unique)."""
    mem = law._conflicts
    old = list(zip(*(mem[key].tolist() for key in _MEMORY), strict=True))
    rows = sorted([old[k] for k in keep] + added)
    law._conflicts = {
        key: np.array([r[n] for r in rows], dtype=dtype)
        for n, (key, dtype) in enumerate(_MEMORY.items())
    }


def _commands(
    p, live_risk: float, live: list[LivePair], dec: list[_Decision], u_max: float,
    prio: float, trk: float, pxi: float, pyi: float, pos: list[list[float]],
) -> RowAvoidance:  # fmt: skip
    """The corrections of ``_resolve`` from the decided pairs (the same sums in pair order:
    the strongest conflict sets the magnitude, risk-weighted sides the direction)."""
    weight = side_sum = vert_sum = s_max = s_slow = 0.0
    cos_t, sin_t = math.cos(trk), math.sin(trk)
    behind = -0.5 * p.protect_radius
    avoiding = False
    alt_target = math.nan
    held_u = -math.inf
    for pair, d in zip(live, dec, strict=True):
        u = pair.u
        if not d.i_avoids:
            continue
        if u > p.risk_threshold:
            avoiding = True
            strength = min(max((u / p.risk_threshold - 1.0) / (p.risk_full - 1.0), 0.0), 1.0)
            weight += u
            side_sum += u * d.side
            vert_sum += u * d.vs
            s_max = max(s_max, strength)
            pxj, pyj, _ = pos[pair.j]
            if (pxj - pxi) * cos_t + (pyj - pyi) * sin_t >= behind:  # the other is ahead
                s_slow = max(s_slow, strength)
        if p.avoid_vsep > 0 and u > live_risk and u >= held_u:
            # hold a vertical offset from the riskiest held conflict's other vehicle
            held_u = u
            alt_target = -pos[pair.j][2] + d.vs * p.avoid_vsep
    wsafe = max(weight, 1e-300)
    d_upsi = d_gamma = 0.0
    if weight > 0:
        d_upsi = 0.0 + s_max * math.radians(p.avoid_turn_rate_deg) * side_sum / wsafe
        d_gamma = 0.0 + s_max * math.radians(p.avoid_gamma_deg) * vert_sum / wsafe
    return RowAvoidance(u_max, avoiding, d_upsi, d_gamma, prio, 0.0 - s_slow * p.avoid_speed,
                        alt_target)  # fmt: skip
