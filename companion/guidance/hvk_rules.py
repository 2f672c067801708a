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
from .neighbours import KDTREE_MIN, pairs_within

HEAD_ON_COS = -0.7  # velocity directions more than ~134 deg apart
OVERTAKE_COS = 0.7  # less than ~46 deg apart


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

    ``who``: only these rows' corrections are needed (an agent's own row). Below
    ``KDTREE_MIN`` vehicles the pairs not touching them are then skipped: the same pairs in
    the same order for those rows, so the same numbers there; other rows are left partial.
    """
    pos = np.asarray(pos, dtype=float)
    vel = np.asarray(vel, dtype=float)
    n = len(pos)
    dv = np.zeros((n, 3))
    cap = np.full(n, np.inf)
    rule = [""] * n
    if n < 2:
        return Resolution(dv, cap, rule)
    reach = settings.radius + settings.horizon * 2.0 * float(np.max(np.linalg.norm(vel, axis=1)))
    if who is not None and n < KDTREE_MIN:
        # pairs touching ``who`` only, as unordered (lower, higher) sorted like the dense
        # full search below returns them (row-major), so labels and sums come in that order
        pr = pairs_within(pos, reach, np.asarray(who, dtype=int))
        code = np.unique(np.minimum(pr.i, pr.j) * n + np.maximum(pr.i, pr.j))
        ii, jj = code // n, code % n
    else:
        pairs = pairs_within(pos, reach)
        keep = pairs.i < pairs.j  # one entry per unordered pair
        ii, jj = pairs.i[keep], pairs.j[keep]
    if len(ii) == 0:
        return Resolution(dv, cap, rule)
    r = pos[jj] - pos[ii]
    v = vel[jj] - vel[ii]
    vv = np.maximum((v * v).sum(1), 1e-12)
    t_cpa = np.clip(-(r * v).sum(1) / vv, 0.0, settings.horizon)
    miss = np.linalg.norm(r + v * t_cpa[:, None], axis=1)
    now = np.linalg.norm(r, axis=1)
    conflict = (miss < settings.radius) | (now < settings.radius)
    speed_i = np.linalg.norm(vel[ii], axis=1)
    speed_j = np.linalg.norm(vel[jj], axis=1)
    cos = (vel[ii] * vel[jj]).sum(1) / np.maximum(speed_i * speed_j, 1e-12)
    prio = np.asarray(priority, dtype=float)
    # the closer the predicted miss, the harder the turn (1x .. 3x right_fraction)
    urgency = np.clip(1.0 - np.minimum(miss, now) / settings.radius, 0.0, 1.0)
    for a, b, c, rel, closing, u in zip(
        ii[conflict],
        jj[conflict],
        cos[conflict],
        r[conflict],
        v[conflict],
        urgency[conflict],
        strict=True,
    ):
        a, b = int(a), int(b)
        first, second = (a, b) if _has_way(a, b, prio, ids) else (b, a)
        if c <= HEAD_ON_COS:
            blocked = [_right_blocked(x, pos, vel, threats, settings) for x in (a, b)]
            if not any(blocked):
                for x in (a, b):
                    dv[x] += _right_of(vel[x]) * settings.right_fraction * (1.0 + 2.0 * u)
                    rule[x] = _add(rule[x], "right-side")
                continue
            # no room on the right: above-passing by priority (the right-of-way one climbs)
            dv[first, 2] -= settings.climb_speed
            rule[first] = _add(rule[first], "above")
            rule[second] = _add(rule[second], "hold-level")
        elif c >= OVERTAKE_COS:
            # the one behind (relative position against its velocity) overtakes from above
            behind = a if float(rel @ vel[a]) > 0 else b
            if float(closing @ rel) < 0 or np.linalg.norm(rel) < settings.radius:
                dv[behind, 2] -= settings.climb_speed
                rule[behind] = _add(rule[behind], "above")
        else:
            # crossing / merging: right of way passes first and above, the other yields
            dv[first, 2] -= settings.climb_speed
            rule[first] = _add(rule[first], "above")
            cap[second] = min(cap[second], settings.v_min)
            rule[second] = _add(rule[second], "yield")
    return Resolution(dv, cap, rule)


def _has_way(a: int, b: int, prio: np.ndarray, ids: np.ndarray) -> bool:
    """True if row a has right of way over row b: higher priority, then lower id."""
    if prio[a] != prio[b]:
        return bool(prio[a] > prio[b])
    return bool(ids[a] < ids[b])


def _right_of(v: np.ndarray) -> np.ndarray:
    """Unit vector to the right of the horizontal velocity (NED: right of north is east)."""
    h = np.array([-v[1], v[0], 0.0])
    n = np.linalg.norm(h)
    return h / n * np.linalg.norm(v[:2]) if n > 1e-9 else h


def _right_blocked(
    x: int, pos: np.ndarray, vel: np.ndarray, threats: Threats | None, s: RuleSettings
) -> bool:
    if threats is None or len(threats) == 0:
        return False
    side = _right_of(vel[x])
    nrm = np.linalg.norm(side)
    if nrm < 1e-9:
        return False
    probe = pos[x, :2] + side[:2] / nrm * s.right_clearance
    return bool(np.any(threats.segment_clearance(pos[x, :2], probe)[0] < 0.0))


def _add(label: str, what: str) -> str:
    return what if not label else (label if what in label.split("+") else f"{label}+{what}")
