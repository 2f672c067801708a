"""Deterministic lockstep simulator, flight metrics, plots and the papers' reproduction.

``simulate(mission, ...) -> SimResult`` runs a mission without sockets, faster than real time;
``companion.sim.metrics.compute_metrics`` computes the same metrics from any recorded arrays.
"""

from .engine import SimResult, SimulationError, simulate
from .metrics import compute_metrics

__all__ = ["SimResult", "SimulationError", "compute_metrics", "simulate"]
