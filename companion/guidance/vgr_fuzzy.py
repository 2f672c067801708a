"""Fuzzy collision-avoidance priority of virtual-guidance-route.txt.

Two inputs on [0, 1]: vehicle health VH (1 = Excellent .. 0 = Critical) and manoeuvring
potential MP (1 = Very High .. 0 = Very Low). Each has five evenly spaced triangular
membership functions; the paper's 5x5 rule table maps them to an output "priority value"
with five levels (Very Low .. Very High), defuzzified by the weighted mean of the level
centres (min for AND, rule strengths as weights). A HIGHER value means a LOWER priority:
in a conflict that vehicle is the one that avoids (the paper's rule).
"""

from __future__ import annotations

import numpy as np

LEVELS = ("Very Low", "Low", "Medium", "High", "Very High")
HEALTH_LABELS = ("Excellent", "Good", "Fair", "Poor", "Critical")
MP_LABELS = ("Very High", "High", "Medium", "Low", "Very Low")

# rows: health Excellent..Critical; columns: MP Very High..Very Low; entries: index in LEVELS
RULE_TABLE = np.array(
    [
        [0, 0, 1, 2, 3],  # Excellent
        [0, 1, 2, 3, 4],  # Good
        [1, 2, 3, 4, 4],  # Fair
        [2, 3, 4, 4, 4],  # Poor
        [3, 4, 4, 4, 4],  # Critical
    ],
    dtype=int,
)

# crisp centres: health Excellent=1 .. Critical=0; MP Very High=1 .. Very Low=0;
# output level Very Low=0 .. Very High=1
INPUT_CENTRES = np.array([1.0, 0.75, 0.5, 0.25, 0.0])
OUTPUT_CENTRES = np.linspace(0.0, 1.0, 5)


def _clip01(x: np.ndarray) -> np.ndarray:
    """``np.clip(x, 0, 1)`` via the bare ufuncs (np.clip's wrapper costs more on few rows)."""
    return np.minimum(np.maximum(x, 0.0), 1.0)


def memberships(x: np.ndarray | float) -> np.ndarray:
    """Degrees (…, 5) of x in the five triangles centred on ``INPUT_CENTRES`` (width 0.25).

    Inputs are clipped to [0, 1]; the degrees of each x sum to 1 (a partition of unity).
    """
    xa = _clip01(np.asarray(x, dtype=float))
    return _clip01(1.0 - np.abs(xa[..., None] - INPUT_CENTRES) / 0.25)


def fuzzy_priority(health: np.ndarray | float, potential: np.ndarray | float) -> np.ndarray:
    """Crisp priority value in [0, 1] per vehicle (higher = lower priority = avoids).

    Mamdani-style rules with min as AND, defuzzified by the strength-weighted mean of the
    output level centres. At the membership centres it returns the table entry exactly.
    """
    h = np.asarray(health, dtype=float)
    m = np.asarray(potential, dtype=float)
    if not (np.isfinite(h).all() and np.isfinite(m).all()):
        raise ValueError("fuzzy_priority: health and manoeuvring potential must be finite")
    h, m = np.broadcast_arrays(h, m)
    mu_h = memberships(h)  # (..., 5)
    mu_m = memberships(m)
    strength = np.minimum(mu_h[..., :, None], mu_m[..., None, :])  # (..., 5, 5)
    out = OUTPUT_CENTRES[RULE_TABLE]
    num = (strength * out).sum(axis=(-1, -2))
    den = strength.sum(axis=(-1, -2))
    return num / np.maximum(den, 1e-12)


def priority_label(value: float) -> str:
    """The output level nearest a crisp value (for logs and plots)."""
    return LEVELS[int(np.argmin(np.abs(OUTPUT_CENTRES - float(value))))]


def manoeuvring_potential(
    turn_rate: np.ndarray,
    avoid_side: np.ndarray,
    airspeed: np.ndarray,
    v_min: float,
    v_max: float,
    turn_rate_max: float,
) -> np.ndarray:
    """MP in [0, 1]: how easily each vehicle can make the avoidance turn now.

    The paper names the idea ("turning away from a threat is easier than turning into it")
    but no formula; ours: 0.5 in straight flight, up to 1 when already turning the way the
    avoidance needs (``avoid_side`` +1 right, -1 left), down to 0 when turning hard the other
    way; scaled by the speed margin so a vehicle pinned at v_min or v_max has less potential.
    """
    r = np.asarray(turn_rate, dtype=float)
    side = np.sign(np.asarray(avoid_side, dtype=float))
    turn = _clip01(0.5 + 0.5 * r * side / max(turn_rate_max, 1e-9))
    mid = 0.5 * (v_min + v_max)
    half = max(0.5 * (v_max - v_min), 1e-9)
    margin = _clip01(1.0 - np.abs(np.asarray(airspeed, dtype=float) - mid) / half)
    return turn * (0.75 + 0.25 * margin)
