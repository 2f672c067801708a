"""Whether PX4 considers a ground station connected (reference 4 and 10).

Any HEARTBEAT with type MAV_TYPE_GCS counts (``companion upload`` is one). Before the first
one nothing can be lost; once one was heard, COM_DL_LOSS_T of silence marks the link lost,
armed or not, until a GCS heartbeat comes back. The failsafe (NAV_DLL_ACT, in the air) and
the arming check (refused while lost and NAV_DLL_ACT > 0) both read this one state.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class GcsLinkMonitor:
    last_heartbeat: float | None = None
    lost: bool = False

    def heartbeat(self, now: float) -> bool:
        """A GCS HEARTBEAT arrived; True when this regains a lost link."""
        self.last_heartbeat = now
        if self.lost:
            self.lost = False
            return True
        return False

    def update(self, now: float, timeout_s: float) -> bool:
        """True at the moment the link becomes lost."""
        if self.lost or self.last_heartbeat is None:
            return False
        if now - self.last_heartbeat > timeout_s:
            self.lost = True
            return True
        return False
