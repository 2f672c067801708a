"""Vehicle dynamics shared by the live mock and the offline simulator.

No sockets and no clock: a model advances a batch of vehicles by ``dt`` given a velocity
command for each. The mock steps one fleet at its physics rate; ``companion.sim`` steps
the same code in lockstep, so a mission flies the same in both.

Frame: local NED in metres (x north, y east, z down) about the home position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from companion.core.geometry import wrap_pi

GRAVITY = 9.80665


@dataclass
class KinematicState:
    """State of N vehicles as arrays (one row per vehicle).

    ``airspeed``, ``track`` and ``gamma`` are the fixed-wing point-mass states of
    virtual-guidance-route.txt (v, psi, gamma); a multicopter keeps them consistent with
    ``vel`` so either model can read a state the other wrote.
    """

    pos: np.ndarray  # (N, 3) NED, m
    vel: np.ndarray  # (N, 3) NED, m/s (ground velocity)
    yaw: np.ndarray  # (N,) rad, 0 = north, clockwise positive
    airspeed: np.ndarray  # (N,) m/s
    track: np.ndarray  # (N,) rad
    gamma: np.ndarray  # (N,) flight-path angle, rad, climb positive
    acc: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (N, 3) last acceleration
    # multicopter velocity loop under wind (MulticopterModel.step): the wind its integrator has
    # learnt, and the part of the last step's wind it had not (it drags the vehicle)
    wind_est: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (N, 3) m/s
    wind_residual: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (N, 3) m/s

    def __post_init__(self) -> None:
        if self.acc.size == 0:  # not given: at rest, one row per vehicle
            self.acc = np.zeros_like(self.pos)
        if self.wind_est.size == 0:
            self.wind_est = np.zeros_like(self.pos)
        if self.wind_residual.size == 0:
            self.wind_residual = np.zeros_like(self.pos)

    @classmethod
    def create(
        cls,
        pos: np.ndarray,
        vel: np.ndarray | None = None,
        yaw: np.ndarray | float | None = None,
    ) -> KinematicState:
        pos = np.array(pos, dtype=float).reshape(-1, 3)
        n = len(pos)
        vel = np.zeros((n, 3)) if vel is None else np.array(vel, dtype=float).reshape(n, 3)
        if yaw is None:
            yaw_arr = np.zeros(n)
        else:
            yaw_arr = np.broadcast_to(np.asarray(yaw, dtype=float), (n,)).copy()
        h = np.hypot(vel[:, 0], vel[:, 1])
        speed = np.linalg.norm(vel, axis=1)
        track = np.where(h > 1e-6, np.arctan2(vel[:, 1], vel[:, 0]), yaw_arr)
        gamma = np.where(speed > 1e-6, np.arctan2(-vel[:, 2], np.maximum(h, 1e-9)), 0.0)
        return cls(pos=pos, vel=vel, yaw=yaw_arr, airspeed=speed, track=track, gamma=gamma)

    def __len__(self) -> int:
        return len(self.pos)

    def copy(self) -> KinematicState:
        return KinematicState(
            self.pos.copy(),
            self.vel.copy(),
            self.yaw.copy(),
            self.airspeed.copy(),
            self.track.copy(),
            self.gamma.copy(),
            self.acc.copy(),
            self.wind_est.copy(),
            self.wind_residual.copy(),
        )


class DynamicsModel(Protocol):
    """A batch dynamics backend: velocity command in, state advanced in place."""

    def step(
        self,
        state: KinematicState,
        vel_cmd: np.ndarray,
        dt: float,
        yaw_cmd: np.ndarray | None = None,
        yaw_rate_cmd: np.ndarray | None = None,
        wind: np.ndarray | None = None,
    ) -> None: ...

    def limit_velocity(self, vel_cmd: np.ndarray) -> np.ndarray: ...


@dataclass
class MulticopterModel:
    """First-order velocity tracking with acceleration and speed limits (PX4 MPC_* style).

    The speed limits default to PX4's MPC_XY_VEL_MAX / MPC_Z_VEL_MAX_UP / MPC_Z_VEL_MAX_DN.
    """

    max_xy_speed: float = 12.0
    max_up_speed: float = 3.0
    max_down_speed: float = 1.5
    max_acc: float = 4.0  # m/s^2, total
    tau: float = 0.35  # s, velocity loop time constant
    max_yaw_rate: float = math.radians(200.0)
    yaw_gain: float = 2.5
    ground_down: float = 0.0  # NED z of the ground
    # s: how fast the velocity loop's integral action learns a steady wind (PX4's velocity
    # PID tracks the EKF's velocity over ground; a wind is a disturbance it rejects). About
    # PX4's MPC_XY_VEL_P_ACC / MPC_XY_VEL_I_ACC (1.8 / 0.4).
    wind_tau: float = 4.0
    # s: mass over linear drag of a small quadrotor (1.5 kg, ~0.5 N per m/s of air speed):
    # the wind the integrator has not learnt yet pushes with (w - w_est) / drag_tau, an
    # acceleration the loop's proportional part fights like any other disturbance
    drag_tau: float = 3.0

    def limit_velocity(self, vel_cmd: np.ndarray) -> np.ndarray:
        v = np.array(vel_cmd, dtype=float, copy=True).reshape(-1, 3)
        h = np.hypot(v[:, 0], v[:, 1])
        scale = np.where(h > self.max_xy_speed, self.max_xy_speed / np.maximum(h, 1e-12), 1.0)
        v[:, 0] *= scale
        v[:, 1] *= scale
        v[:, 2] = np.clip(v[:, 2], -self.max_up_speed, self.max_down_speed)
        return v

    def step(
        self,
        state: KinematicState,
        vel_cmd: np.ndarray,
        dt: float,
        yaw_cmd: np.ndarray | None = None,
        yaw_rate_cmd: np.ndarray | None = None,
        wind: np.ndarray | None = None,
    ) -> None:
        target = self.limit_velocity(vel_cmd)
        # ``state.vel`` is over ground, and so is the loop: it tracks the command over ground
        # (first order, accel limited). Wind is a force: the part the integrator has not
        # learnt (``wind_tau``) drags the vehicle with (w - w_est) / drag_tau, and the loop's
        # proportional part sees the velocity error that makes and fights it. A steady wind
        # leaves no drift; a gust, a change of wind or a take-off into wind a transient one
        # of about tau / drag_tau of the unlearnt wind (PX4's velocity PID over EKF velocity).
        acc = (target - state.vel) / max(self.tau, dt)
        norm = np.sqrt((acc * acc).sum(axis=1))
        over = norm > self.max_acc
        if over.any():
            acc[over] *= (self.max_acc / norm[over])[:, None]
        if wind is not None or state.wind_est.any():
            w = np.zeros(3) if wind is None else np.asarray(wind, dtype=float).reshape(-1, 3)
            state.wind_residual = w - state.wind_est
            state.wind_est = state.wind_est + state.wind_residual * min(1.0, dt / self.wind_tau)
            acc = acc + state.wind_residual / self.drag_tau
        state.acc = acc
        state.vel = state.vel + acc * dt
        state.pos = state.pos + state.vel * dt
        below = state.pos[:, 2] > self.ground_down
        if below.any():
            state.pos[below, 2] = self.ground_down
            state.vel[below, 2] = np.minimum(state.vel[below, 2], 0.0)
        _step_yaw(state, yaw_cmd, yaw_rate_cmd, dt, self.max_yaw_rate, self.yaw_gain)
        h = np.hypot(state.vel[:, 0], state.vel[:, 1])
        state.airspeed = np.sqrt((state.vel * state.vel).sum(axis=1))
        state.track = np.where(h > 0.05, np.arctan2(state.vel[:, 1], state.vel[:, 0]), state.yaw)
        state.gamma = np.where(
            state.airspeed > 0.05, np.arctan2(-state.vel[:, 2], np.maximum(h, 1e-9)), 0.0
        )


def _step_yaw(
    state: KinematicState,
    yaw_cmd: np.ndarray | None,
    yaw_rate_cmd: np.ndarray | None,
    dt: float,
    max_rate: float,
    gain: float,
) -> None:
    rate = np.zeros(len(state))
    if yaw_cmd is not None:
        yc = np.broadcast_to(np.asarray(yaw_cmd, dtype=float), rate.shape)
        ok = np.isfinite(yc)
        rate[ok] = gain * wrap_pi(yc[ok] - state.yaw[ok])
    if yaw_rate_cmd is not None:
        yr = np.broadcast_to(np.asarray(yaw_rate_cmd, dtype=float), rate.shape)
        ok = np.isfinite(yr)
        rate[ok] = yr[ok]
    rate = np.clip(rate, -max_rate, max_rate)
    state.yaw = wrap_pi(state.yaw + rate * dt)


@dataclass
class FixedWingModel:
    """Point-mass fixed-wing of virtual-guidance-route.txt.

    States (v, psi, gamma) with inputs u_v, u_psi, u_gamma; v_min <= v <= v_max,
    a_min <= dv/dt <= a_max, |dpsi/dt| <= psi_dot_max. A velocity command is turned into
    those inputs by proportional loops on airspeed, track and flight-path angle.
    Defaults: a small fixed-wing UAV; missions set the papers' jet-like values.
    """

    v_min: float = 12.0
    v_max: float = 30.0
    a_min: float = -3.0
    a_max: float = 3.0
    psi_dot_max: float = math.radians(25.0)
    gamma_max: float = math.radians(20.0)
    gamma_dot_max: float = math.radians(15.0)
    tau_v: float = 1.0
    k_psi: float = 1.2
    k_gamma: float = 1.5
    ground_down: float = 0.0

    def limit_velocity(self, vel_cmd: np.ndarray) -> np.ndarray:
        v = np.array(vel_cmd, dtype=float, copy=True).reshape(-1, 3)
        speed = np.linalg.norm(v, axis=1)
        target = np.clip(speed, self.v_min, self.v_max)
        scale = np.where(speed > 1e-9, target / np.maximum(speed, 1e-12), 0.0)
        return v * scale[:, None]

    def step(
        self,
        state: KinematicState,
        vel_cmd: np.ndarray,
        dt: float,
        yaw_cmd: np.ndarray | None = None,
        yaw_rate_cmd: np.ndarray | None = None,
        wind: np.ndarray | None = None,
    ) -> None:
        v_cmd = np.asarray(vel_cmd, dtype=float).reshape(-1, 3)
        h = np.hypot(v_cmd[:, 0], v_cmd[:, 1])
        speed_cmd = np.linalg.norm(v_cmd, axis=1)
        v_d = np.clip(speed_cmd, self.v_min, self.v_max)
        psi_d = np.where(h > 1e-6, np.arctan2(v_cmd[:, 1], v_cmd[:, 0]), state.track)
        gamma_d = np.clip(
            np.arctan2(-v_cmd[:, 2], np.maximum(h, 1e-9)), -self.gamma_max, self.gamma_max
        )
        gamma_d = np.where(speed_cmd > 1e-6, gamma_d, 0.0)

        u_v = np.clip((v_d - state.airspeed) / self.tau_v, self.a_min, self.a_max)
        u_psi = np.clip(
            self.k_psi * wrap_pi(psi_d - state.track), -self.psi_dot_max, self.psi_dot_max
        )
        u_gamma = np.clip(
            self.k_gamma * (gamma_d - state.gamma), -self.gamma_dot_max, self.gamma_dot_max
        )
        state.airspeed = np.clip(state.airspeed + u_v * dt, self.v_min, self.v_max)
        state.track = wrap_pi(state.track + u_psi * dt)
        state.gamma = np.clip(state.gamma + u_gamma * dt, -self.gamma_max, self.gamma_max)
        cg = np.cos(state.gamma)
        new_vel = np.stack(
            [
                state.airspeed * np.cos(state.track) * cg,
                state.airspeed * np.sin(state.track) * cg,
                -state.airspeed * np.sin(state.gamma),
            ],
            axis=1,
        )
        state.acc = (new_vel - state.vel) / dt
        state.vel = new_vel
        ground_vel = new_vel if wind is None else new_vel + np.asarray(wind).reshape(-1, 3)
        state.pos = state.pos + ground_vel * dt
        below = state.pos[:, 2] > self.ground_down
        if below.any():
            state.pos[below, 2] = self.ground_down
            state.gamma[below] = np.maximum(state.gamma[below], 0.0)
        state.yaw = state.track.copy()

    def min_turn_radius(self, load_factor_max: float) -> float:
        """R_min = V_min^2 / (g * sqrt(n_max^2 - 1)) (hierarchical-voronoi-kshortest.txt)."""
        if load_factor_max <= 1.0:
            raise ValueError("load_factor_max must be > 1 (n_max)")
        return self.v_min**2 / (GRAVITY * math.sqrt(load_factor_max**2 - 1.0))


def position_hold_velocity(
    pos: np.ndarray,
    target: np.ndarray,
    gain: float = 1.0,
    max_speed: float | None = None,
) -> np.ndarray:
    """P position controller giving a velocity command (PX4's position loop, simplified)."""
    err = np.asarray(target, dtype=float) - np.asarray(pos, dtype=float)
    v = gain * err
    if max_speed is not None:
        n = np.linalg.norm(v, axis=-1, keepdims=True)
        v = np.where(n > max_speed, v * (max_speed / np.maximum(n, 1e-12)), v)
    return v


def make_model(airframe: str, **params: float) -> MulticopterModel | FixedWingModel:
    """Build a dynamics model by airframe name ('multicopter' or 'fixed_wing')."""
    if airframe in ("multicopter", "quadrotor", "mc"):
        return MulticopterModel(**params)
    if airframe in ("fixed_wing", "fixedwing", "fw", "plane"):
        return FixedWingModel(**params)
    raise ValueError(f"unknown airframe {airframe!r} (use 'multicopter' or 'fixed_wing')")
