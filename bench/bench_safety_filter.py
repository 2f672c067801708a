"""Cost per agent tick of the separation filter, and why its QP is solved by DAQP.

Scenes: one vehicle flying north at 8 m/s among K neighbours placed uniformly in a shell
4-15 m around it (so every one is "in range": it yields a barrier row), flying random
velocities up to 6 m/s, half of them cooperative; plus a boxed-in scene (six stationary
neighbours on a 2.5 m ring). Timed: the whole ``SeparationFilter.filter`` call (row building
in numpy + the QP), median and 95th percentile over many calls. Targets (issue 18): <= 200 us
per agent tick at 10 neighbours, <= 1 ms at 100.

Solver comparison on the same QPs (rows taken from the filter): DAQP (dual active set,
dense) against OSQP (ADMM, sparse; set up per tick because the rows change every tick, with
its default tolerances and with tight ones): time per solve, and the answer's worst barrier
violation and distance to DAQP's optimum. The machine is shared: compare ratios.
Both neighbour formulations (``cbf`` barrier rows, ``orca`` half-spaces) are timed; the
figures go to bench/results.json (``python -m bench safety_filter``), README's table and
docs/benchmarks.md (``python -m bench.readme``).
"""

from __future__ import annotations

import logging
import math
import platform
import statistics
import time

import daqp
import numpy as np

from bench import results
from companion.safety.filter import FORMULATIONS, FilterConfig, Neighbours, SeparationFilter

SIZES = (10, 100)
TARGET_US = {10: 200.0, 100: 1000.0}
CALLS = 400


def scene(k: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, Neighbours]:
    rng = np.random.default_rng(seed)
    direction = rng.normal(size=(k, 3))
    direction[:, 2] *= 0.2
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    pos = direction * rng.uniform(4.0, 15.0, (k, 1)) + [0.0, 0.0, -10.0]
    vel = rng.uniform(-1, 1, (k, 3)) * [6.0, 6.0, 0.5]
    nb = Neighbours(pos, vel, rng.uniform(0.0, 0.2, k), rng.random(k) < 0.5)
    return np.array([0.0, 0.0, -10.0]), np.array([8.0, 0.0, 0.0]), np.array([8.0, 0.0, 0.0]), nb


def boxed() -> tuple[np.ndarray, np.ndarray, np.ndarray, Neighbours]:
    ring = np.array([[2.5 * math.cos(a), 2.5 * math.sin(a), -10.0] for a in np.arange(6) * 1.047])
    nb = Neighbours(ring, np.zeros((6, 3)), np.zeros(6), np.zeros(6, dtype=bool))
    return np.array([0.0, 0, -10.0]), np.array([5.0, 0, 0]), np.array([8.0, 0, 0]), nb


def time_filter(f: SeparationFilter, scenes: list) -> tuple[float, float, float]:
    """Median and p95 microseconds per call, mean barrier rows."""
    costs, rows = [], []
    for i in range(CALLS):
        p, v, u, nb = scenes[i % len(scenes)]
        t0 = time.perf_counter()
        r = f.filter(p, v, u, nb)
        costs.append((time.perf_counter() - t0) * 1e6)
        rows.append(r.active)
    costs.sort()
    return statistics.median(costs), costs[int(0.95 * len(costs))], statistics.mean(rows)


def qps(f: SeparationFilter, scenes: list) -> list:
    out = []
    for p, v, u, nb in scenes:
        a, b = f.rows(p, v, nb.pos, nb.vel, nb.age, nb.cooperative)
        out.append(f.qp(u, a, b))
    return out


def violation(x: np.ndarray, a: np.ndarray, hi: np.ndarray, lo: np.ndarray) -> float:
    ax = a @ x
    return float(max(0.0, (ax - hi).max(), (lo - ax).max()))


def solve_daqp(h, f, a, hi, lo):
    x, _, flag, info = daqp.solve(h, f, a, hi, lo, np.zeros(len(hi), dtype=np.intc))
    return np.asarray(x), flag >= 1, int(info["iterations"])


def solve_osqp(h, f, a, hi, lo, tight: bool):
    import osqp
    from scipy import sparse

    m = osqp.OSQP()
    kw = {"eps_abs": 1e-7, "eps_rel": 1e-7, "max_iter": 20000} if tight else {}
    # OSQP's own form: infinite bounds instead of DAQP's +-1e6, and a softer slack weight
    # (1e4 instead of 1e8: ADMM converges badly on a Hessian conditioned 1e8)
    h = h.copy()
    h[3, 3] = min(h[3, 3], 2e4)
    lo, hi = np.where(lo <= -1e6, -np.inf, lo), np.where(hi >= 1e6, np.inf, hi)
    m.setup(sparse.csc_matrix(h), f, sparse.csc_matrix(a), lo, hi, verbose=False, **kw)
    r = m.solve()
    return np.asarray(r.x), r.info.status_val == 1, int(r.info.iter)


def compare(problems: list, label: str) -> dict[str, float]:
    """Median microseconds per solve of each solver on the same QPs (printed with accuracy)."""
    ref = [solve_daqp(*q)[0] for q in problems]
    solvers = {
        "DAQP": solve_daqp,
        "OSQP (default eps)": lambda *q: solve_osqp(*q, tight=False),
        "OSQP (eps 1e-7)": lambda *q: solve_osqp(*q, tight=True),
    }
    medians = {}
    for name, solve in solvers.items():
        costs, viol, dist, iters, ok = [], [], [], [], 0
        for q, x_ref in zip(problems, ref, strict=True):
            t0 = time.perf_counter()
            x, good, it = solve(*q)
            costs.append((time.perf_counter() - t0) * 1e6)
            ok += good
            iters.append(it)
            h, f, a, hi, lo = q
            viol.append(violation(x, a, hi, lo) if good else math.inf)
            dist.append(float(np.linalg.norm(x[:3] - x_ref[:3])) if good else math.inf)
        medians[name] = statistics.median(costs)
        print(
            f"  {label:<14} {name:<19} {medians[name]:8.1f} us  "
            f"iter {statistics.median(iters):6.0f}  solved {ok}/{len(problems)}  "
            f"max violation {max(viol):.1e} m/s  max |u - u_daqp| {max(dist):.1e}"
        )
    return medians


SCENE = "one vehicle at 8 m/s, every neighbour in range 4-15 m away, half cooperative"


def main() -> None:
    rec = results.recorder(__name__)
    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}")
    logging.getLogger("companion.safety.filter").setLevel(logging.ERROR)  # boxed-in warnings
    for form in FORMULATIONS:
        f = SeparationFilter(FilterConfig(formulation=form))
        f.filter(*scene(10, 0)[:3])  # warm-up
        print(f"filter() per agent tick (rows + QP), formulation {form}, median / p95:")
        for k in SIZES:
            scenes = [scene(k, s) for s in range(20)]
            med, p95, rows = time_filter(f, scenes)
            print(f"  {k:>3} neighbours in range: {med:7.1f} us / {p95:7.1f} us ({rows:.0f} rows)")
            rec.record(
                f"filter_{form}_{k}",
                f"safety filter ({form}) per agent tick, median",
                med,
                "us",
                f"{SCENE}, {k} neighbours, rows + DAQP",
                target=("<=", TARGET_US[k]),
                readme=form == "cbf",
            )
        med, p95, rows = time_filter(f, [boxed()])
        print(f"  boxed in (6 on a 2.5 m ring): {med:7.1f} us / {p95:7.1f} us")
        rec.record(
            f"filter_{form}_boxed",
            f"safety filter ({form}) per agent tick, boxed in, median",
            med,
            "us",
            "six stationary neighbours on a 2.5 m ring, keep-out 3 m",
        )
    f = SeparationFilter(FilterConfig())
    print("the same QPs, solver against solver (median per solve):")
    for k in SIZES:
        med = compare(qps(f, [scene(k, s) for s in range(50)]), f"{k} neighbours")
        for name, key in (("DAQP", "daqp"), ("OSQP (default eps)", "osqp")):
            rec.record(
                f"solver_{key}_{k}",
                f"filter QP solve, {name}, median",
                med[name],
                "us",
                f"the filter's QPs with {k} neighbours in range (cbf rows)",
            )
    compare(qps(f, [boxed()] * 20), "boxed in")


if __name__ == "__main__":
    main()
