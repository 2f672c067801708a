"""Traffic rules of hierarchical-voronoi-kshortest.txt as a reactive conflict resolver.

A conflict is a pair closer than ``radius`` now or predicted to pass closer than ``radius``
within ``horizon`` seconds (closest point of approach). The encounter is classified by the
angle between the two velocities and resolved by the paper's rules:

- lead priority: at a crossing / merge the vehicle with right of way (the leader, else the lower
  id) passes first; the other slows down to ``v_min``;
- above-passing: an overtaking vehicle passes above the one ahead; at a crossing the lower-id
  vehicle (the paper's choice) passes above;
- right-side passing: head-on, both turn slightly right if the right side is free of threats,
  otherwise the above-passing rule applies by priority.

Output is a velocity correction per vehicle plus a label saying which rule acted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .hvk_graph import Threats
from .neighbours import pairs_within

HEAD_ON_COS = -0.7  # velocity directions more than ~134 deg apart
OVERTAKE_COS = 0.7  # less than ~46 deg apart
RIGHT_SIDE, ABOVE, HOLD_LEVEL, YIELD = range(4)  # rule codes, LABELS[code] in Resolution.rule
LABELS = ("right-side", "above", "hold-level", "yield")


@dataclass(frozen=True)
class RuleSettings:
    radius: float = 1000.0  # m: conflict distance
    horizon: float = 30.0  # s: look-ahead for the closest point of approach
    climb_speed: float = 15.0  # m/s: above-passing climb rate
    right_fraction: float = 0.5  # lateral right turn / speed (x up to 3 as the miss shrinks)
    right_clearance: float = 2000.0  # m: threats closer than this on the right block the turn
    v_min: float = 0.0  # m/s: speed of a yielding vehicle


@dataclass
class Resolution:
    dv: np.ndarray  # (N, 3) velocity corrections
    speed_cap: np.ndarray  # (N,) m/s cap (inf: none)
    rule: list[str]  # per row: "" or the rule(s) applied


def resolve_conflicts(
    pos: np.ndarray,
    vel: np.ndarray,
    ids: np.ndarray,
    priority: np.ndarray,
    settings: RuleSettings,
    threats: Threats | None = None,
    who: np.ndarray | None = None,
) -> Resolution:
    """Velocity corrections for every row from the traffic rules (pure, vectorised by pair).

    Pairs are taken as unordered (lower row, higher row) in row-major order and the rules'
    effects are applied in that order, so a row's sum and label do not depend on how the pairs
    were found. ``who``: only these rows' corrections are needed (an agent's own row): only
    pairs touching them are examined, at any fleet size; other rows are then left partial.
    """
    pos = np.asarray(pos, dtype=float)
    vel = np.asarray(vel, dtype=float)
    n = len(pos)
    dv = np.zeros((n, 3))
    cap = np.full(n, np.inf)
    rule = [""] * n
    c = _conflicts(pos, vel, ids, priority, settings, threats, who) if n > 1 else None
    if c is None:
        return Resolution(dv, cap, rule)
    ev_row, ev_val, ev_lab, yielding = _events(c, settings)
    np.add.at(dv, ev_row, ev_val)
    cap[yielding] = settings.v_min
    wanted = np.unique(ev_row) if who is None else np.intersect1d(ev_row, who)
    for x in wanted.tolist():
        codes = ev_lab[ev_row == x].tolist()
        rule[x] = "+".join(LABELS[k] for k in dict.fromkeys(codes))
    return Resolution(dv, cap, rule)


def _reach(vel: np.ndarray, s: RuleSettings) -> float:
    """Pairs farther apart than this cannot come within ``radius`` inside the horizon."""
    return s.radius + s.horizon * 2.0 * float(np.sqrt((vel * vel).sum(1).max()))


@dataclass
class _Conflicts:
    """Conflicting pairs (a < b, row-major) and the per-pair facts the rules branch on."""

    a: np.ndarray
    b: np.ndarray
    urgency: np.ndarray  # 0 .. 1: how close the predicted miss is (right turn 1x .. 3x)
    head_on: np.ndarray
    overtaking: np.ndarray
    a_has_way: np.ndarray  # higher priority, then lower id
    a_behind: np.ndarray  # a is the one behind (b lies ahead along a's velocity)
    overtake_now: np.ndarray  # closing in, or already inside the conflict radius
    blocked: np.ndarray  # (N,) rows with a threat on their right (head-on rows only)
    right_a: np.ndarray  # (P, 3) a's horizontal velocity turned right
    right_b: np.ndarray


def _conflicts(
    pos: np.ndarray,
    vel: np.ndarray,
    ids: np.ndarray,
    priority: np.ndarray,
    s: RuleSettings,
    threats: Threats | None,
    who: np.ndarray | None,
) -> _Conflicts | None:
    """Pairs closer than ``radius`` now or at their closest approach within ``horizon``."""
    reach = _reach(vel, s)
    ii, jj = _unordered_pairs(pos, reach, who)
    if len(ii) == 0:
        return None
    r = pos[jj] - pos[ii]
    v = vel[jj] - vel[ii]
    vv = np.maximum((v * v).sum(1), 1e-12)
    t_cpa = np.minimum(np.maximum(-(r * v).sum(1) / vv, 0.0), s.horizon)
    miss = _norm(r + v * t_cpa[:, None])
    now = _norm(r)
    conflict = (miss < s.radius) | (now < s.radius)
    if not conflict.any():
        return None
    a, b, r, v = ii[conflict], jj[conflict], r[conflict], v[conflict]
    miss, now = miss[conflict], now[conflict]
    va, vb = vel[a], vel[b]
    cos = (va * vb).sum(1) / np.maximum(_norm(va) * _norm(vb), 1e-12)
    prio = np.asarray(priority, dtype=float)
    ids = np.asarray(ids)
    head = cos <= HEAD_ON_COS
    return _Conflicts(
        a=a,
        b=b,
        urgency=np.minimum(np.maximum(1.0 - np.minimum(miss, now) / s.radius, 0.0), 1.0),
        head_on=head,
        overtaking=~head & (cos >= OVERTAKE_COS),
        a_has_way=(prio[a] > prio[b]) | ((prio[a] == prio[b]) & (ids[a] < ids[b])),
        a_behind=(r * va).sum(1) > 0,
        overtake_now=((v * r).sum(1) < 0) | (now < s.radius),
        blocked=_right_blocked(pos, vel, threats, s, a[head], b[head]),
        right_a=_right_of(va),
        right_b=_right_of(vb),
    )


Events = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _events(c: _Conflicts, s: RuleSettings) -> Events:
    """Each pair's effects as (row, dv, rule code) events, slot 0 then slot 1, pair by pair,
    and the rows that yield."""
    a, b = c.a, c.b
    first = np.where(c.a_has_way, a, b)
    second = np.where(c.a_has_way, b, a)
    right = c.head_on & ~(c.blocked[a] | c.blocked[b])
    up = c.head_on & ~right
    overtake = c.overtaking & c.overtake_now
    crossing = ~c.head_on & ~c.overtaking
    climb = np.array([0.0, 0.0, -s.climb_speed])
    # every rule acts on at most two rows per pair: slot 0 then slot 1, pair by pair
    p = len(a)
    row = np.zeros((p, 2), dtype=int)
    val = np.zeros((p, 2, 3))
    lab = np.full((p, 2), -1)
    gain = s.right_fraction * (1.0 + 2.0 * c.urgency[right])[:, None]
    row[right] = np.column_stack([a[right], b[right]])
    val[right, 0] = c.right_a[right] * gain
    val[right, 1] = c.right_b[right] * gain
    lab[right] = RIGHT_SIDE
    row[up] = np.column_stack([first[up], second[up]])
    val[up, 0] = climb
    lab[up] = (ABOVE, HOLD_LEVEL)
    row[overtake, 0] = np.where(c.a_behind, a, b)[overtake]
    val[overtake, 0] = climb
    lab[overtake, 0] = ABOVE
    row[crossing] = np.column_stack([first[crossing], second[crossing]])
    val[crossing, 0] = climb
    lab[crossing] = (ABOVE, YIELD)
    act = lab.ravel() >= 0
    return row.ravel()[act], val.reshape(-1, 3)[act], lab.ravel()[act], second[crossing]


def _unordered_pairs(
    pos: np.ndarray, reach: float, who: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Unordered pairs (lower, higher) closer than ``reach``, row-major (touching ``who``)."""
    n = len(pos)
    if who is None:
        pr = pairs_within(pos, reach)
        keep = pr.i < pr.j
        code = np.sort(pr.i[keep] * n + pr.j[keep])
    else:
        pr = pairs_within(pos, reach, np.asarray(who, dtype=int))
        code = np.unique(np.minimum(pr.i, pr.j) * n + np.maximum(pr.i, pr.j))
    return code // n, code % n


def _norm(x: np.ndarray) -> np.ndarray:
    return np.sqrt((x * x).sum(1))


def _right_of(v: np.ndarray) -> np.ndarray:
    """Per row, the horizontal velocity turned 90 deg right (NED: right of north is east)."""
    return np.column_stack([-v[:, 1], v[:, 0], np.zeros(len(v))])


def _right_blocked(
    pos: np.ndarray,
    vel: np.ndarray,
    threats: Threats | None,
    s: RuleSettings,
    *row_sets: np.ndarray,
) -> np.ndarray:
    """(N,) True for the given rows with a threat within ``right_clearance`` on their right."""
    out = np.zeros(len(pos), dtype=bool)
    if threats is None or len(threats) == 0:
        return out
    rows = np.unique(np.concatenate(row_sets)) if row_sets else np.zeros(0, dtype=int)
    side = _right_of(vel[rows])[:, :2]
    nrm = _norm(side)
    ok = nrm >= 1e-9
    rows, side, nrm = rows[ok], side[ok], nrm[ok]
    if len(rows):
        start = pos[rows, :2]
        probe = start + side / nrm[:, None] * s.right_clearance
        out[rows] = np.any(threats.segment_clearance(start, probe) < 0.0, axis=1)
    return out
