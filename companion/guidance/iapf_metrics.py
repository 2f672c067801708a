"""Position-error excursions and recovery times, for the IAPF-vs-APF comparison.

The paper reports "average position error" and "formation recovery time after obstacle
avoidance" without defining them; these are our definitions (docs/guidance/iapf.md):
an excursion is a stretch where a follower's distance to its balance point exceeds
``threshold``; its recovery time runs from the peak error back to below the threshold.
"""

from __future__ import annotations

import math

import numpy as np


def excursions(
    times: np.ndarray, error: np.ndarray, threshold: float
) -> list[tuple[float, float, float]]:
    """(start_s, peak_error_m, recovery_s) per excursion of one error series.

    ``recovery_s`` is inf when the series ends above the threshold (never recovered).
    """
    t = np.asarray(times, dtype=float)
    e = np.asarray(error, dtype=float)
    if t.shape != e.shape or t.ndim != 1:
        raise ValueError(
            f"excursions: times and error must be equal 1-D arrays, got {t.shape}, {e.shape}"
        )
    if threshold <= 0:
        raise ValueError(f"excursions: threshold must be > 0 m, got {threshold}")
    above = e > threshold
    out: list[tuple[float, float, float]] = []
    k = 0
    n = len(e)
    while k < n:
        if not above[k]:
            k += 1
            continue
        start = k
        while k < n and above[k]:
            k += 1
        seg = e[start:k]
        peak = start + int(np.argmax(seg))
        rec = t[k] - t[peak] if k < n else math.inf
        out.append((float(t[start]), float(e[peak]), float(rec)))
    return out


def recovery_time(times: np.ndarray, error: np.ndarray, threshold: float) -> float:
    """The longest recovery of any excursion (0 if none; inf if one never ends)."""
    ex = excursions(times, error, threshold)
    return max((r for _, _, r in ex), default=0.0)
