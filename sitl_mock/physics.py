"""Physics steps of mock vehicles: one numpy batch per dynamics model.

The dynamics models (``companion.core.dynamics``) step arrays of vehicles row by row (every
operation is element-wise or a per-row reduction), so a batch gives each vehicle the same
numbers as a step on its own, for a fraction of numpy's per-call overhead. ``MockVehicle.step``
is a batch of one; the fleet (``step_batch``) and the lockstep launcher (``step_physics``)
batch all their vehicles.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np

from companion.core.dynamics import FixedWingModel, KinematicState, MulticopterModel

from .control import Command
from .state import VehicleState

Model = MulticopterModel | FixedWingModel
_CALM = (0.0, 0.0, 0.0)


def step_batch(items: Sequence[tuple[VehicleState, Model, Command]], dt: float) -> None:
    """Fly each vehicle's command for ``dt`` seconds (frozen: stay put on the ground).
    Vehicles whose models are equal share one batch."""
    groups: list[tuple[Model, list[tuple[VehicleState, Command]]]] = []
    for st, model, cmd in items:
        if cmd.frozen:
            st.freeze()
            continue
        for m, rows in groups:
            if m is model or m == model:
                rows.append((st, cmd))
                break
        else:
            groups.append((model, [(st, cmd)]))
    for model, rows in groups:
        _step_group(model, rows, dt)


class Stepped(Protocol):  # a MockVehicle (it imports this module)
    state: VehicleState
    model: Model

    def control(self, now: float) -> Command: ...


def step_physics(vehicles: Sequence[Stepped], now: float) -> None:
    """Control and physics of ``MockVehicle.step`` up to ``now`` for several vehicles in one
    batch (the lockstep launcher's fleet); each vehicle's ``update(now)`` follows."""
    by_dt: dict[float, list[tuple[VehicleState, Model, Command]]] = {}
    for v in vehicles:
        dt = now - v.state.now
        if dt > 0:
            by_dt.setdefault(dt, []).append((v.state, v.model, v.control(now)))
    for dt, items in by_dt.items():
        step_batch(items, dt)


def _step_group(model: Model, rows: list[tuple[VehicleState, Command]], dt: float) -> None:
    ks = KinematicState(
        pos=np.array([st.pos for st, _ in rows], dtype=float),
        vel=np.array([st.vel for st, _ in rows], dtype=float),
        yaw=np.array([st.yaw for st, _ in rows], dtype=float),
        airspeed=np.array([st.airspeed for st, _ in rows], dtype=float),
        track=np.array([st.track for st, _ in rows], dtype=float),
        gamma=np.array([st.gamma for st, _ in rows], dtype=float),
    )
    # NaN: no yaw (rate) command for that vehicle (the models skip non-finite rows)
    yaw = [math.nan if c.yaw is None else c.yaw for _, c in rows]
    yaw_rate = [math.nan if c.yaw_rate is None else c.yaw_rate for _, c in rows]
    windy = any(st.wind != _CALM or any(st.wind_est) for st, _ in rows)
    if windy:  # only then: a calm fleet steps exactly as it did before wind existed
        ks.wind_est = np.array([st.wind_est for st, _ in rows], dtype=float)
        ks.wind_residual = np.array([st.wind_residual for st, _ in rows], dtype=float)
    model.step(
        ks,
        np.array([c.vel for _, c in rows], dtype=float),
        dt,
        yaw_cmd=np.array(yaw, dtype=float),
        yaw_rate_cmd=np.array(yaw_rate, dtype=float),
        wind=np.array([st.wind for st, _ in rows], dtype=float) if windy else None,
    )
    if windy:
        for k, (st, _) in enumerate(rows):
            st.wind_est, st.wind_residual = ks.wind_est[k].tolist(), ks.wind_residual[k].tolist()
    pos, vel, acc = ks.pos.tolist(), ks.vel.tolist(), ks.acc.tolist()
    yaws, airspeed = ks.yaw.tolist(), ks.airspeed.tolist()
    track, gamma = ks.track.tolist(), ks.gamma.tolist()
    for k, (st, _) in enumerate(rows):
        st.apply_kinematics(pos[k], vel[k], acc[k], yaws[k], airspeed[k], track[k], gamma[k], dt)
