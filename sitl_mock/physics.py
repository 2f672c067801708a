"""One vehicle's physics step on its own (``MockVehicle.step``; the fleet batches instead).

The dynamics models (``companion.core.dynamics``) step arrays of vehicles; this wraps one
``VehicleState`` as a batch of one and takes the result back.
"""

from __future__ import annotations

import numpy as np

from companion.core.dynamics import FixedWingModel, KinematicState, MulticopterModel

from .control import Command
from .state import VehicleState


def step_alone(
    st: VehicleState, model: MulticopterModel | FixedWingModel, cmd: Command, dt: float
) -> None:
    """Fly ``cmd`` for ``dt`` seconds (frozen: stay put on the ground)."""
    if cmd.frozen:
        st.freeze()
        return
    ks = KinematicState(
        pos=np.array([st.pos]),
        vel=np.array([st.vel]),
        yaw=np.array([st.yaw]),
        airspeed=np.array([st.airspeed]),
        track=np.array([st.track]),
        gamma=np.array([st.gamma]),
    )
    model.step(
        ks,
        np.array([cmd.vel]),
        dt,
        yaw_cmd=None if cmd.yaw is None else np.array([cmd.yaw]),
        yaw_rate_cmd=None if cmd.yaw_rate is None else np.array([cmd.yaw_rate]),
    )
    st.apply_kinematics(
        ks.pos[0].tolist(),
        ks.vel[0].tolist(),
        ks.acc[0].tolist(),
        float(ks.yaw[0]),
        float(ks.airspeed[0]),
        float(ks.track[0]),
        float(ks.gamma[0]),
        dt,
    )
