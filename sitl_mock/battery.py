"""A simple battery drain model: enough for BATTERY_STATUS/SYS_STATUS to move like PX4's.

Current draw depends on whether the motors run and how hard (hover vs. climb/cruise);
remaining charge is coulomb-counted against BAT1_CAPACITY and the voltage follows a
linear cell curve between BAT1_V_EMPTY and BAT1_V_CHARGED. BAT_SIM_DRAIN scales drain
so tests can empty a battery in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Battery:
    capacity_mah: float = 5000.0
    cells: int = 4
    v_empty: float = 3.6
    v_charged: float = 4.05
    consumed_mah: float = 0.0
    current_a: float = 0.5
    idle_current_a: float = 0.5
    hover_current_a: float = 15.0

    @property
    def remaining(self) -> float:
        """Fraction 0..1."""
        if self.capacity_mah <= 0:
            return 1.0
        return max(0.0, 1.0 - self.consumed_mah / self.capacity_mah)

    @property
    def cell_voltage(self) -> float:
        return self.v_empty + (self.v_charged - self.v_empty) * self.remaining

    @property
    def voltage(self) -> float:
        return self.cell_voltage * self.cells

    def step(self, dt: float, motors_on: bool, effort: float, drain_scale: float = 1.0) -> None:
        """``effort``: 1 for hover, more when climbing/fast (clipped to 0..3)."""
        if motors_on:
            self.current_a = self.hover_current_a * max(0.3, min(3.0, effort))
        else:
            self.current_a = self.idle_current_a
        self.consumed_mah += self.current_a * dt / 3.6 * max(0.0, drain_scale)
