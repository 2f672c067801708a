"""PX4's failsafe action parameters by name (PX4 parameter reference).

One table for the two places that write them: the deploy bundle's .params file and the
agent's set-up (``safety.offboard_loss_action``, set before arming).
"""

from __future__ import annotations

from typing import Literal

OffboardLossAction = Literal[
    "position", "altitude", "manual", "return", "land", "hold", "terminate", "disarm"
]
DatalinkLossAction = Literal["disabled", "hold", "return", "land", "terminate"]
GeofenceAction = Literal["none", "warning", "hold", "return", "terminate", "land"]
OFFBOARD_LOSS_ACTIONS: dict[OffboardLossAction, int] = {  # COM_OBL_RC_ACT
    "position": 0,
    "altitude": 1,
    "manual": 2,
    "return": 3,
    "land": 4,
    "hold": 5,
    "terminate": 6,
    "disarm": 7,
}
DATALINK_LOSS_ACTIONS: dict[DatalinkLossAction, int] = {  # NAV_DLL_ACT
    "disabled": 0,
    "hold": 1,
    "return": 2,
    "land": 3,
    "terminate": 5,
}
GEOFENCE_ACTIONS: dict[GeofenceAction, int] = {  # GF_ACTION
    "none": 0,
    "warning": 1,
    "hold": 2,
    "return": 3,
    "terminate": 4,
    "land": 5,
}
