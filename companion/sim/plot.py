"""Figures like the papers': paths in the plane, altitude, separation per pair, formation error.

Matplotlib with the Agg backend only (no display needed). Separation is drawn for every pair
up to ``MAX_PAIRS`` pairs; beyond that, the fleet-wide minimum plus the closest pairs.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from companion.mission.schema import Cylinder, PolygonObstacle, Sphere

if TYPE_CHECKING:
    from .engine import SimResult

MAX_PAIRS = 6
MAX_PATHS = 400  # above this, draw a subsample of paths (the figure stays readable and fast)


def _closest_pairs(res: SimResult, k: int) -> list[tuple[int, int]]:
    per = res.metrics.get("per_pair") or {}
    items = sorted((v["min_m"], key) for key, v in per.items() if v.get("min_m") is not None)
    ids = [int(i) for i in res.ids]
    out = []
    for _, key in items[:k]:
        a, b = (int(x) for x in key.split("-"))
        out.append((ids.index(a), ids.index(b)))
    return out


def plot_result(res: SimResult, path: str | Path, title: str | None = None) -> Path:
    """Write a 2x2 figure for one run to ``path`` (PNG/SVG/PDF by extension)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = res.metrics
    ids = [int(i) for i in res.ids]
    n = len(ids)
    t = res.times
    pos = res.positions
    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    ax_xy, ax_alt, ax_sep, ax_err = axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1]

    # paths in the plane: east to the right, north up (a map)
    show = np.arange(n) if n <= MAX_PATHS else np.linspace(0, n - 1, MAX_PATHS).astype(int)
    for i in show:
        label = f"{ids[i]}" if n <= 10 else None
        ax_xy.plot(pos[:, i, 1], pos[:, i, 0], lw=1.0, label=label)
        ax_xy.plot(pos[0, i, 1], pos[0, i, 0], "o", ms=3, color="grey")
        ax_xy.plot(pos[-1, i, 1], pos[-1, i, 0], "s", ms=3, color="black")
    for k, v in enumerate(res.mission.vehicles):
        if v.stalled_at is not None:
            kk = min(int(np.searchsorted(t, v.stalled_at)), len(t) - 1)
            ax_xy.plot(pos[kk, k, 1], pos[kk, k, 0], "rx", ms=9, mew=2)
            ax_xy.annotate(
                f"{ids[k]} stalled", (pos[kk, k, 1], pos[kk, k, 0]), color="red", fontsize=8
            )
    for ob in res.mission.obstacles:
        if isinstance(ob, Cylinder):
            c = plt.Circle((ob.center[1], ob.center[0]), ob.radius, color="tab:red", alpha=0.25)
            ax_xy.add_patch(c)
        elif isinstance(ob, Sphere):
            c = plt.Circle((ob.center[1], ob.center[0]), ob.radius, color="tab:orange", alpha=0.25)
            ax_xy.add_patch(c)
        elif isinstance(ob, PolygonObstacle):
            verts = np.asarray(ob.vertices + [ob.vertices[0]], dtype=float)
            ax_xy.fill(verts[:, 1], verts[:, 0], color="tab:red", alpha=0.25)
    g = res.mission.geofence
    if g is not None:
        for zones, style in ((g.inclusion, "g--"), (g.exclusion, "r--")):
            for z in zones:
                if z.polygon is not None:
                    verts = np.asarray(z.polygon + [z.polygon[0]], dtype=float)
                    ax_xy.plot(verts[:, 1], verts[:, 0], style, lw=1)
                elif z.circle is not None:
                    ax_xy.add_patch(
                        plt.Circle(
                            (z.circle.center[1], z.circle.center[0]),
                            z.circle.radius,
                            fill=False,
                            ls="--",
                            color=style[0],
                        )
                    )
    ax_xy.set_xlabel("east (m)")
    ax_xy.set_ylabel("north (m)")
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_title("paths (o start, ■ end)")
    if n <= 10:
        ax_xy.legend(title="vehicle", fontsize=8)

    for i in show:
        ax_alt.plot(t, -pos[:, i, 2], lw=1.0)
    ax_alt.set_xlabel("time (s)")
    ax_alt.set_ylabel("altitude above origin (m)")
    ax_alt.set_title("altitude")

    # separation per pair with the thresholds
    if n >= 2:
        if n * (n - 1) // 2 <= MAX_PAIRS:
            pairs = [(a, b) for a in range(n) for b in range(a + 1, n)]
        else:
            pairs = _closest_pairs(res, MAX_PAIRS - 1)
            series = m.get("separation_series_m")
            if series is not None:
                ax_sep.plot(t, series, color="black", lw=1.5, label="fleet minimum")
        for a, b in pairs:
            d = np.linalg.norm(pos[:, a] - pos[:, b], axis=1)
            ax_sep.plot(t, d, lw=1.0, label=f"{ids[a]}-{ids[b]}")
        rc, rw = m.get("collision_radius_m"), m.get("warning_radius_m")
        ax_sep.axhline(rc, color="red", ls="--", lw=1, label=f"collision {rc:g} m")
        ax_sep.axhline(rw, color="orange", ls=":", lw=1, label=f"warning {rw:g} m")
        if m.get("min_separation_time_s") is not None:
            ax_sep.plot(m["min_separation_time_s"], m["min_separation_m"], "kx", ms=8)
        ax_sep.set_ylim(bottom=0)
        ax_sep.legend(fontsize=8)
    ax_sep.set_xlabel("time (s)")
    ax_sep.set_ylabel("separation (m)")
    ax_sep.set_title(
        f"separation: min {_fmt(m.get('min_separation_m'))} m at "
        f"{_fmt(m.get('min_separation_time_s'))} s, collisions {m.get('collisions')}"
    )

    err = m.get("formation_error_series_m")
    if err is not None:
        ax_err.plot(t, err, lw=1.2, label="RMS formation error")
        tol = m.get("formation_tolerance_m")
        if tol is not None:
            ax_err.axhline(tol, color="grey", ls=":", lw=1, label=f"tolerance {tol:g} m")
        for tc, shape in res.changes:
            ax_err.axvline(tc, color="purple", ls="--", lw=1)
            ax_err.text(tc, ax_err.get_ylim()[1] * 0.9, f" {shape}", color="purple", fontsize=8)
        ax_err.legend(fontsize=8)
    ax_err.set_xlabel("time (s)")
    ax_err.set_ylabel("error (m)")
    ax_err.set_title(f"formation error: RMS {_fmt(m.get('formation_error_rms_m'))} m")

    av = {True: "with avoidance", False: "without avoidance", None: ""}[res.avoidance]
    fig.suptitle(title or f"{res.mission.name} — {res.law} {av}")
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def _fmt(x) -> str:
    if x is None:
        return "—"
    return f"{x:.3g}" if abs(x) < 1000 else f"{x:.0f}"


def plot_compare(runs: list[tuple[str, SimResult]], path: str | Path, title: str) -> Path:
    """Runs of one mission overlaid: fleet minimum separation and RMS formation error vs time
    (the papers' with/without and method-vs-method figures)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_sep, ax_err) = plt.subplots(1, 2, figsize=(12, 4.5))
    for label, res in runs:
        m = res.metrics
        sep = m.get("separation_series_m")
        if sep is not None:
            ax_sep.plot(res.times, sep, lw=1.3, label=label)
        err = m.get("formation_error_series_m")
        if err is not None:
            ax_err.plot(res.times, err, lw=1.3, label=label)
    m0 = runs[0][1].metrics
    rc, rw = m0.get("collision_radius_m"), m0.get("warning_radius_m")
    if rc is not None:
        ax_sep.axhline(rc, color="red", ls="--", lw=1, label=f"collision {rc:g} m")
    if rw is not None:
        ax_sep.axhline(rw, color="orange", ls=":", lw=1, label=f"warning {rw:g} m")
    for tc, _ in runs[0][1].changes:
        ax_sep.axvline(tc, color="purple", ls="--", lw=0.8)
        ax_err.axvline(tc, color="purple", ls="--", lw=0.8)
    ax_sep.set_ylim(bottom=0)
    ax_sep.set_xlabel("time (s)")
    ax_sep.set_ylabel("minimum separation in the fleet (m)")
    ax_sep.set_title("closest pair, every run")
    ax_sep.legend(fontsize=8)
    ax_err.set_xlabel("time (s)")
    ax_err.set_ylabel("RMS formation error (m)")
    ax_err.set_title("formation error, every run")
    ax_err.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out
