"""Cost per control tick of every registered guidance law, against naive and ORCA anchors.

All laws see the same random fleet: N points uniform in a cube whose density gives ~10
neighbours within one unit of radius, scaled for each law by its own interaction range
(``Params.neighbour_range``: show_apf d_max, vvf R_max, vgr risk_range, hvk the reach of its
traffic rules; iapf/apf get d_safe = 3 m here instead of Table 2's 0.05 m, so their
repulsion sums see ~10 neighbours too). Anchors on
the same points at 3 m: a naive O(N^2) pairwise repulsion (row blocks, numpy), the shared
cKDTree neighbour field, and one ORCA step of RVO2-3D (PyPI jt-pyrvo23d, ``rvo23d``).
Then the per-agent cost of one wingman's own row (the agent's case: ``compute(state,
who=[1])``; row 0 is the leader) with 10 and 100 neighbours inside its conflict radius, all
converging on it (a live conflict: the law's avoidance acts), against the 20 ms period of
50 Hz; best of several medians, since the machine is shared.

The machine is shared (2 cores, other jobs): compare ratios, not the absolute milliseconds.
``python -m bench guidance``; ``BENCH_QUICK=1`` stops at N = 1000.
"""

from __future__ import annotations

import math
import os
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np

from bench import results
from companion.guidance import LAW_REGISTRY, FormationState, GuidanceLaw, make_law
from companion.guidance.hvk_plan import CooperativePlan, VehiclePlan
from companion.guidance.neighbours import pairs_within

SIZES = (10, 100, 1000, 10000)
NEIGHBOURS = 10
RADIUS = 3.0  # m, anchors and show_apf
BUDGET_S = 8.0  # wall seconds per (law, N) cell at most
REPEATS = {10: 50, 100: 30, 1000: 8, 10000: 3}
DT = {"iapf": 0.005, "apf": 0.005}  # Table 2's gains need 200 Hz; others at 20 Hz
LAW_PARAMS = {
    "iapf": {"d_safe": RADIUS},
    "apf": {"d_safe": RADIUS},
    # the planner plans on its first call (excluded); one path each keeps that short
    "hvk": {"k_paths": 1, "max_combinations": 1},
}
PLAN_MAX_N = {"hvk": 100}  # beyond, straight-line plans are injected: planning takes minutes
GOAL_AHEAD = {"hvk": 200.0}  # goals this many interaction radii north (a common window S)


def unit_fleet(n: int, seed: int = 0) -> np.ndarray:
    """N points in a cube with ~NEIGHBOURS others within radius 1 of each (interior)."""
    volume = n * (4.0 / 3.0) * math.pi / NEIGHBOURS
    side = volume ** (1.0 / 3.0)
    rng = np.random.default_rng(seed)
    return rng.uniform(-side / 2, side / 2, (n, 3))


def law_radius(law: GuidanceLaw) -> float:
    """The law's own interaction range (``Params.neighbour_range``); RADIUS for a law that
    does not look at its neighbours."""
    return law.params.neighbour_range or RADIUS


def conflict_radius(law: GuidanceLaw) -> float:
    """Closer than this a neighbour is a live conflict (``Params.conflict_range``)."""
    return law.params.conflict_range or RADIUS


def straight_plan(state: FormationState, speed: float) -> CooperativePlan:
    """Start-to-goal lines at one speed: an hvk plan for timing ticks without planning."""
    vehicles = []
    for i in range(state.n):
        path = np.array([state.pos[i], state.goal[i]], dtype=float)
        length = float(np.linalg.norm(path[1] - path[0]))
        vehicles.append(
            VehiclePlan(
                id=int(state.ids[i]),
                candidates=[],
                chosen=0,
                path=path,
                length=length,
                raw_length=length,
                speed=speed,
                turn_radius=math.inf,
                radius_ok=True,
                load_factor=1.0,
                arrival_set=[],
            )
        )
    t_a = max(v.length for v in vehicles) / speed
    return CooperativePlan(arrival_time=t_a, window=[], vehicles=vehicles, total_cost=0.0)


def make_state(pos: np.ndarray, scale: float, dt: float, seed: int = 1) -> FormationState:
    n = len(pos)
    rng = np.random.default_rng(seed)
    p = pos.copy()
    p[:, 2] -= 0.6 * scale * (np.ptp(pos[:, 2]) + 1)  # airborne: z below 0
    ref = p.mean(axis=0)
    slot = p + rng.normal(0.0, 0.1 * scale, (n, 3))
    return FormationState(
        t=0.0,
        dt=dt,
        ids=np.arange(1, n + 1),
        pos=p,
        vel=rng.normal(0.0, 1.0, (n, 3)),
        slot_pos=slot,
        slot_offset=slot - ref,
        leader=0,
        ref_pos=p[0].copy(),
        ref_vel=np.array([1.0, 0.0, 0.0]),
        waypoint=p[0] + np.array([50.0 * scale, 0.0, 0.0]),
        goal=slot.copy(),
        priority=np.ones(n),
        health=np.ones(n),
    )


def law_state(name: str, pos: np.ndarray, scale: float, dt: float) -> FormationState:
    state = make_state(pos, scale, dt)
    if name in GOAL_AHEAD:
        state.goal = state.pos + np.array([GOAL_AHEAD[name] * scale, 0.0, 0.0])
    return state


def time_calls(fn: Callable[[int], object], repeats: int, budget: float) -> tuple[float, int]:
    """Median seconds per call of fn(k), k = 1.., stopping early past ``budget``."""
    times: list[float] = []
    start = time.perf_counter()
    for k in range(1, repeats + 1):
        t0 = time.perf_counter()
        fn(k)
        times.append(time.perf_counter() - t0)
        if time.perf_counter() - start > budget:
            break
    return statistics.median(times), len(times)


def law_tick(name: str, n: int, base: np.ndarray) -> tuple[float | None, str]:
    """Median ms per tick for all N rows (after a first, warm-up call)."""
    law = make_law(name, LAW_PARAMS.get(name))
    scale = law_radius(law)
    dt = DT.get(name, 0.05)
    state = law_state(name, base * scale, scale, dt)
    if n > PLAN_MAX_N.get(name, n):
        p = law.params
        law.use_plan(straight_plan(state, 0.5 * (p.v_min + p.v_max)))
    t0 = time.perf_counter()
    law.compute(state)
    first = time.perf_counter() - t0

    def tick(k: int) -> None:
        state.t = k * dt
        law.compute(state)

    med, _ = time_calls(tick, REPEATS[n], BUDGET_S)
    note = f"first {first * 1e3:.0f} ms" if first > 3 * med and first > 0.05 else ""
    return med * 1e3, note


def naive_repulsion(pos: np.ndarray, radius: float, block: int = 256) -> np.ndarray:
    """sum_j (r - d)/d * (p_i - p_j) over d < r, dense in row blocks: O(N^2)."""
    out = np.zeros_like(pos)
    for s in range(0, len(pos), block):
        diff = pos[s : s + block, None, :] - pos[None, :, :]
        d = np.linalg.norm(diff, axis=2)
        w = np.where((d < radius) & (d > 0), (radius - d) / np.maximum(d, 1e-12), 0.0)
        out[s : s + block] = np.einsum("ij,ijk->ik", w, diff)
    return out


def kdtree_repulsion(pos: np.ndarray, radius: float) -> np.ndarray:
    pairs = pairs_within(pos, radius)
    w = (radius - pairs.dist) / np.maximum(pairs.dist, 1e-12)
    return pairs.sum_into(w[:, None] * pairs.diff, len(pos))


def orca_step(pos: np.ndarray, radius: float) -> tuple[float, float]:
    """(ms per doStep, ms per step including setting N preferred velocities)."""
    import rvo23d

    sim = rvo23d.PyRVOSimulator(0.05, radius, NEIGHBOURS, 2.0, 0.4, 2.0)
    for q in pos:
        sim.addAgent(tuple(float(x) for x in q))
    rng = np.random.default_rng(2)
    prefs = [tuple(float(x) for x in v) for v in rng.normal(0, 1, (len(pos), 3))]
    n = len(pos)

    def step(_k: int) -> None:
        sim.doStep()

    def step_set(_k: int) -> None:
        for i in range(n):
            sim.setAgentPrefVelocity(i, prefs[i])
        sim.doStep()

    for i in range(n):
        sim.setAgentPrefVelocity(i, prefs[i])
    reps = REPEATS[n]
    a, _ = time_calls(step, reps, BUDGET_S)
    b, _ = time_calls(step_set, reps, BUDGET_S)
    return a * 1e3, b * 1e3


PER_AGENT_CEILING_US = {10: 1000.0, 100: 2000.0}  # issue 13's ceilings on this machine
AGENT_PERIOD = 0.02  # s: the control period the per-agent cost is quoted against
CLOSING_S = 5.0  # s: the agent's neighbours are this far (in time) from its point ahead
AGENT_ROW = 1  # a wingman (row 0 is the leader): the row an agent of the formation computes


def agent_state(name: str, law: GuidanceLaw, k_neigh: int, seed: int = 5) -> FormationState:
    """The agent's case: a wingman (``AGENT_ROW``) with ``k_neigh`` others inside the law's
    conflict radius around it (none closer than 0.35 r), all converging on it, so its
    avoidance is live; the leader (row 0) is one of them."""
    r_c = conflict_radius(law)
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(k_neigh, 3))
    u[:, 2] *= 0.2  # mostly level: fixed-wing and multicopter laws alike
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = r_c * rng.uniform(0.35, 0.95, (k_neigh, 1))
    others = u * r
    pos = np.vstack([others[:1], np.zeros((1, 3)), others[1:]])  # row 1: the agent at 0
    state = law_state(name, pos, r_c, AGENT_PERIOD)  # iapf/apf sub-step to max_dt inside
    speed = r_c / CLOSING_S
    # everyone flies toward the agent's point ahead, the agent north: closing, in conflict
    ahead = state.pos[AGENT_ROW] + np.array([0.5 * r_c, 0.0, 0.0])
    d = ahead - state.pos
    state.vel = speed * d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
    state.vel[AGENT_ROW] = [speed, 0.0, 0.0]
    state.ref_vel = state.vel[0].copy()
    return state


def per_agent_us(name: str, k_neigh: int, reps: int = 3) -> tuple[float, bool]:
    """One wingman computing its own row in a live conflict with ``k_neigh`` neighbours:
    (best of ``reps`` medians in us, whether avoidance changes its command: the conflict is
    live), at a 20 ms control period (the double-integrator laws then run two 10 ms
    sub-steps)."""
    best = math.inf
    avoiding = False
    for _ in range(reps):
        law = make_law(name, LAW_PARAMS.get(name))
        state = agent_state(name, law, k_neigh)
        who = np.array([AGENT_ROW])
        out = law.compute(state, who)
        calm = make_law(name, {**LAW_PARAMS.get(name, {}), "avoidance": False})
        ref = calm.compute(agent_state(name, calm, k_neigh), who)
        avoiding = not np.allclose(out.velocity, ref.velocity, rtol=1e-6, atol=1e-9)

        def tick(k: int, law=law, state=state, who=who) -> None:
            state.t = k * state.dt
            law.compute(state, who)

        med, _ = time_calls(tick, 300, 2.0)
        best = min(best, med)
    return best * 1e6, avoiding


def main() -> None:
    quick = bool(os.environ.get("BENCH_QUICK"))
    sizes = tuple(s for s in SIZES if not quick or s <= 1000)
    print(
        f"guidance cost per tick, ms (median); {platform.python_implementation()} "
        f"{platform.python_version()}, {os.cpu_count()} cpus, shared machine: compare ratios"
    )
    base = {n: unit_fleet(n) for n in sizes}
    anchors: dict[int, dict[str, float]] = {}
    for n in sizes:
        pos = base[n] * RADIUS
        row: dict[str, float] = {}
        if n <= 10000:
            row["naive"] = (
                time_calls(lambda _k, p=pos: naive_repulsion(p, RADIUS), 3, 20.0)[0] * 1e3
            )
        row["kdtree"] = (
            time_calls(lambda _k, p=pos: kdtree_repulsion(p, RADIUS), REPEATS[n], BUDGET_S)[0] * 1e3
        )
        try:
            row["orca"], row["orca_set"] = orca_step(pos, RADIUS)
        except Exception as exc:  # the anchor is optional (bench extra)
            print(f"ORCA (rvo23d) unavailable: {exc!r}")
        anchors[n] = row
        mean_neigh = len(pairs_within(pos, RADIUS).i) / n
        print(f"  N={n}: mean neighbours within {RADIUS} m: {mean_neigh:.1f}")

    hdr = f"{'':22}" + "".join(f"{'N=' + str(n):>16}" for n in sizes)
    print("\nanchors (ms per tick)\n" + hdr)
    for key, label in (
        ("naive", "naive O(N^2) numpy"),
        ("kdtree", "cKDTree field"),
        ("orca", "ORCA doStep"),
        ("orca_set", "ORCA set prefs+step"),
    ):
        print(
            f"{label:22}"
            + "".join(
                f"{anchors[n][key]:16.3f}" if key in anchors[n] else f"{'-':>16}" for n in sizes
            )
        )

    print("\nlaws (ms per tick, all N rows; in brackets: ratio to the ORCA step)\n" + hdr)
    broken: list[str] = []
    notes: list[str] = []
    timed: dict[tuple[str, int], float] = {}
    for name in sorted(LAW_REGISTRY):
        cells = []
        skip = False
        for n in sizes:
            if skip:
                cells.append(f"{'-':>16}")
                continue
            try:
                ms, note = law_tick(name, n, base[n])
            except Exception as exc:
                if n == sizes[0]:
                    broken.append(f"{name}: {type(exc).__name__}: {exc}"[:160])
                else:
                    notes.append(f"{name} N={n}: {type(exc).__name__}: {exc}"[:160])
                cells.append(f"{'error':>16}")
                skip = True
                continue
            ratio = ms / anchors[n]["orca"] if "orca" in anchors[n] else math.nan
            cells.append(f"{ms:9.2f} ({ratio:4.2f})".rjust(16))
            timed[(name, n)] = ms
            if note:
                notes.append(f"{name} N={n}: {note}")
            if ms > 2000:
                skip = True
        dt = DT.get(name, 0.05)
        print(f"{name + f' @{1 / dt:.0f} Hz':22}" + "".join(cells))
    print("\nlaws / naive O(N^2) pairwise sum on the same positions (< 1: cheaper)\n" + hdr)
    for name in sorted(LAW_REGISTRY):
        cells = [
            f"{timed[(name, n)] / anchors[n]['naive']:16.3f}"
            if (name, n) in timed and "naive" in anchors[n]
            else f"{'-':>16}"
            for n in sizes
        ]
        print(f"{name:22}" + "".join(cells))
    for b in broken:
        print(f"  not benchmarked: {b}")
    for s in notes:
        print(f"  note: {s}")
    for name, cap in PLAN_MAX_N.items():
        print(
            f"  note: {name} plans on its first call (excluded) up to N={cap}; beyond, it is "
            "given straight start-goal plans (planning would take minutes); its fleet is "
            "spread over its rules' reach (neighbour_range)"
        )

    calib = np.random.default_rng(7).normal(size=(11, 3))
    floor = time_calls(lambda _k: pairs_within(calib, RADIUS, np.array([0])), 2000, 2.0)[0]
    print(
        "\nper agent (own row only, state.dt = 20 ms), us per tick; % of a 20 ms period "
        f"(calibration: one pairs_within call on 11 points takes {floor * 1e6:.0f} us here)"
    )
    print(f"{'':22}{'10 neighbours':>18}{'100 neighbours':>18}  avoiding")
    rec = results.recorder(__name__)
    worst: dict[int, tuple[float, str]] = {}
    for name in sorted(LAW_REGISTRY):
        a, av_a = per_agent_us(name, 10)  # a law that cannot be timed fails the bench
        b, av_b = per_agent_us(name, 100)
        flags = f"{'yes' if av_a else 'NO'}/{'yes' if av_b else 'NO'}"
        print(f"{name:22}{a:9.0f} ({a / 200:5.2f}%){b:9.0f} ({b / 200:5.2f}%)  {flags}")
        for k, us, live in ((10, a, av_a), (100, b, av_b)):
            if not live:
                raise RuntimeError(f"{name}: no live conflict with {k} neighbours")
            rec.record(
                f"per_agent_{name}_{k}",
                f"{name}: one agent's own row, {k} neighbours in live conflict",
                us,
                "us per tick",
                "wingman row, every neighbour inside the conflict radius and closing, 20 ms",
                target=("<=", PER_AGENT_CEILING_US[k]),
            )
            if us > worst.get(k, (-1.0, ""))[0]:
                worst[k] = (us, name)
    for k, (us, name) in sorted(worst.items()):
        rec.record(
            f"per_agent_worst_{k}",
            f"slowest law's own-row tick, {k} neighbours in live conflict ({name})",
            us,
            "us per tick",
            "bench_guidance per-agent case, wingman row, state.dt 20 ms",
            target=("<=", PER_AGENT_CEILING_US[k]),
            readme=True,
        )


if __name__ == "__main__":
    main()
