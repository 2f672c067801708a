"""Battery model: PX4 SITL's battery simulator plus a current estimate.

PX4 SITL drains the simulated battery only while armed, linearly from full to empty over
SIM_BAT_DRAIN seconds, but never below SIM_BAT_MIN_PCT (default 50 %, so a long SITL
flight does not end in a low-battery failsafe; set it low to test those). The voltage
follows a linear cell curve between BAT1_V_EMPTY and BAT1_V_CHARGED; the current is a
hover-current estimate scaled by effort, and consumed mAh is derived from BAT1_CAPACITY.
SIM_BAT_DRAIN <= 0 switches to plain coulomb counting against BAT1_CAPACITY.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Battery:
    capacity_mah: float = 5000.0
    cells: int = 4
    v_empty: float = 3.6
    v_charged: float = 4.05
    remaining: float = 1.0  # fraction 0..1
    current_a: float = 0.5
    idle_current_a: float = 0.5
    hover_current_a: float = 15.0

    @property
    def consumed_mah(self) -> float:
        return (1.0 - self.remaining) * max(self.capacity_mah, 0.0)

    @property
    def cell_voltage(self) -> float:
        return self.v_empty + (self.v_charged - self.v_empty) * self.remaining

    @property
    def voltage(self) -> float:
        return self.cell_voltage * self.cells

    def step(
        self, dt: float, armed: bool, effort: float, drain_s: float = 60.0, min_pct: float = 50.0
    ) -> None:
        """``effort``: 1 for hover, more when climbing/fast (clipped to 0.3..3)."""
        if armed:
            self.current_a = self.hover_current_a * max(0.3, min(3.0, effort))
        else:
            self.current_a = self.idle_current_a
            return
        floor = max(0.0, min(1.0, min_pct / 100.0))
        if drain_s > 0:
            drop = dt / drain_s
        elif self.capacity_mah > 0:
            drop = self.current_a * dt / 3.6 / self.capacity_mah
        else:
            drop = 0.0
        if self.remaining > floor:
            self.remaining = max(floor, self.remaining - drop)
