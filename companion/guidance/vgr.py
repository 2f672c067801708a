"""Virtual guidance route formation law (virtual-guidance-route.txt).

Each wingman builds a short guidance route from its slot error (directing when far, parallel
to the leader when close, blended by d_k between two error ellipses), follows it with the
paper's cross-track/heading steering and speed law, and superimposes TTCA-risk avoidance
(Delta u_psi, Delta u_gamma) when it is the lower-priority vehicle of a conflicting pair
(fuzzy priority from health x manoeuvring potential, ties by hierarchy). Obstacles ahead
morph the formation (lateral d_avoid, longitudinal d_long) and it re-forms once past.

Outputs are velocity commands for a fixed-wing autopilot (``FixedWingModel``): the track
rate u_psi is realised through the autopilot's heading gain ``k_ap``. Formulas, defaults
and every deviation from the printed paper: docs/guidance/vgr.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import field_validator, model_validator

from companion.core.geometry import wrap_pi

from .base import FormationState, GuidanceLaw, GuidanceOutput, LawParams, check_finite, rows
from .formation import body_to_world
from .neighbours import pairs_within
from .vgr_fuzzy import fuzzy_priority, manoeuvring_potential
from .vgr_morph import MorphResult, MorphSettings, morph_formation
from .vgr_risk import alignment_side, avoidance_side, collision_risk, vertical_side
from .vgr_route import (
    blend_dk,
    desired_position,
    guidance_route,
    heading_rate_command,
    heading_unit,
    right_unit,
    route_errors,
    speed_command,
    switch_dk,
    velocity_from_commands,
)

Pair = tuple[float, float]
_CODE = np.int64(1 << 31)  # pair code = lower id * _CODE + higher id


def _clip(x, lo, hi):
    """np.clip via the bare ufuncs: np.clip's wrapper dominates on one agent's few rows."""
    return np.minimum(np.maximum(x, lo), hi)


def _isin(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.isin(a, b)``; for small arrays one broadcast comparison (np.isin's set machinery
    costs ~30 us per call on a handful of conflict codes)."""
    if len(a) * len(b) > 4096:
        return np.isin(a, b)
    return (a[:, None] == b[None, :]).any(axis=1)


class VGRParams(LawParams):
    """Parameters of the VGR law. The paper prints no numbers except 300 m spacing, 170 m/s
    and the 150 m safety distance; the defaults here are ours, sized for those (see docs)."""

    # --- guidance route -------------------------------------------------------------------
    delta: float = 500.0  # m, route waypoint distance
    inner_ellipse: Pair = (400.0, 150.0)  # m, semi-axes (along-track, cross-track)
    outer_ellipse: Pair = (2000.0, 600.0)  # m
    blend: Literal["linear", "switch"] = "linear"
    route_form: Literal["blended", "printed"] = "blended"
    route_direction: Literal["heading", "printed"] = "heading"
    slot_form: Literal["rotation", "printed"] = "rotation"
    # --- speed law -------------------------------------------------------------------------
    k1: float = 0.2  # 1/s, along-track error gain
    k2: float = 0.5  # speed-difference gain
    speed_feedforward: Literal["slot", "leader"] = "slot"
    v_min: float = 120.0  # m/s
    v_max: float = 250.0  # m/s
    leader_speed: float | None = None  # m/s of a real leader; None: hold its airspeed
    # --- steering --------------------------------------------------------------------------
    k_path: float = 0.0015  # rad/s per m of cross-track error
    k_head: float = 1.0  # 1/s
    cross_track_sat: float = 100.0  # m, e_ct -> sat*tanh(e_ct/sat); 0 = printed linear term
    turn_feedforward: bool = True
    psi_dot_max_deg: float = 10.0  # deg/s
    gamma_max_deg: float = 20.0  # deg
    k_ap: float = 1.2  # 1/s, the autopilot's heading gain (FixedWingModel.k_psi)
    k_h: float = 0.003  # rad per m of altitude error
    climb_law: Literal["angle", "printed_rate"] = "angle"
    k_gamma_ap: float = 1.5  # 1/s, autopilot flight-path gain (FixedWingModel.k_gamma)
    turn_rate_tau: float = 0.5  # s, low-pass on the leader's measured turn rate
    # --- TTCA collision risk ---------------------------------------------------------------
    collision_avoidance: bool = True
    k_t: float = 1.0  # 1/s^2
    k_tij: float = 100.0  # 1/s^2: 2.5 s arrival difference (~425 m at 170 m/s) ~ 25 s to go
    k_d: float = 0.0278  # 1/m^2: 150 m vertical separation weighs like 25 s to go
    risk_time: Literal["min", "own"] = "min"
    risk_threshold: float = 0.001  # U at which avoidance starts (t ~ 32 s, same arrival)
    risk_full: float = 2.0  # avoidance at full strength from risk_full * risk_threshold
    risk_range: float = 2500.0  # m, neighbours considered (30 s at 80 m/s closing)
    sin_parallel: float = 0.02  # tracks closer to parallel than this use closest approach
    parallel_miss: float = 150.0  # m, parallel tracks conflict only if they pass closer
    protect_radius: float = 150.0  # m, closer than this is a conflict now (t = 0)
    miss_radius: float = 0.0  # m, >0: ignore conflicts whose straight-line miss is larger
    avoid_speed: float = 30.0  # m/s the avoider slows by at full strength (other not behind)
    avoid_turn_rate_deg: float = 10.0  # deg/s, full Delta u_psi
    avoid_gamma_deg: float = 10.0  # deg, full Delta gamma
    avoid_vsep: float = 200.0  # m above/below the other the avoider holds (0: off)
    avoid_side_rule: Literal["slot", "align", "miss"] = "slot"
    latch_decisions: bool = True  # hold who-avoids / which side per conflict (docs)
    latch_release: float = 0.5  # release a conflict below this fraction of risk_threshold
    # --- fuzzy priority --------------------------------------------------------------------
    priority_rule: Literal["table", "inverted"] = "table"
    tie_tolerance: float = 0.05
    mp_turn_rate_deg: float = 10.0  # deg/s turn rate that makes MP 0 or 1
    # --- morphing --------------------------------------------------------------------------
    morph: bool = True
    morph_clearance: float = 120.0
    morph_min_separation: float = 250.0
    morph_lookahead: float = 6000.0
    morph_behind: float = 600.0
    morph_lateral_range: float = 3000.0
    morph_lateral_step: float = 50.0
    morph_long_step: float = 300.0
    morph_max_long_steps: int = 6
    morph_long_weight: float = 1.0
    morph_period: float = 1.0  # s between morph decisions

    @field_validator(
        "delta",
        "v_min",
        "v_max",
        "psi_dot_max_deg",
        "gamma_max_deg",
        "k_ap",
        "k_gamma_ap",
        "turn_rate_tau",
        "risk_threshold",
        "risk_range",
        "mp_turn_rate_deg",
        "morph_min_separation",
        "morph_lookahead",
        "morph_lateral_step",
        "morph_long_step",
        "morph_period",
    )
    @classmethod
    def _positive(cls, v: float, info) -> float:
        if not (v > 0 and math.isfinite(v)):
            raise ValueError(f"{info.field_name} must be a finite number > 0, got {v}")
        return v

    @field_validator(
        "k1",
        "k2",
        "k_path",
        "k_head",
        "cross_track_sat",
        "k_h",
        "k_t",
        "k_tij",
        "k_d",
        "sin_parallel",
        "parallel_miss",
        "protect_radius",
        "miss_radius",
        "avoid_speed",
        "avoid_turn_rate_deg",
        "avoid_gamma_deg",
        "avoid_vsep",
        "tie_tolerance",
        "latch_release",
        "morph_clearance",
        "morph_behind",
        "morph_lateral_range",
        "morph_max_long_steps",
        "morph_long_weight",
    )
    @classmethod
    def _non_negative(cls, v: float, info) -> float:
        if not (v >= 0 and math.isfinite(v)):
            raise ValueError(f"{info.field_name} must be a finite number >= 0, got {v}")
        return v

    @field_validator("inner_ellipse", "outer_ellipse")
    @classmethod
    def _axes(cls, v: Pair, info) -> Pair:
        if not all(a > 0 and math.isfinite(a) for a in v):
            raise ValueError(f"{info.field_name} semi-axes must be > 0 m, got {v}")
        return v

    @field_validator("leader_speed")
    @classmethod
    def _leader_speed(cls, v: float | None) -> float | None:
        if v is not None and not v > 0:
            raise ValueError(f"leader_speed must be > 0 m/s or null, got {v}")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> VGRParams:
        (ai, bi), (ao, bo) = self.inner_ellipse, self.outer_ellipse
        if not (ai < ao and bi < bo):
            raise ValueError(
                f"inner_ellipse {self.inner_ellipse} must lie strictly inside "
                f"outer_ellipse {self.outer_ellipse} (both semi-axes smaller)"
            )
        if not self.v_min < self.v_max:
            raise ValueError(f"v_min ({self.v_min}) must be < v_max ({self.v_max})")
        if self.leader_speed is not None and not (self.v_min <= self.leader_speed <= self.v_max):
            raise ValueError(
                f"leader_speed ({self.leader_speed}) must be within v_min..v_max "
                f"({self.v_min}..{self.v_max})"
            )
        if not self.risk_full > 1.0:
            raise ValueError(f"risk_full must be > 1, got {self.risk_full}")
        if self.sin_parallel >= 1.0:
            raise ValueError(f"sin_parallel must be < 1, got {self.sin_parallel}")
        return self

    @property
    def neighbour_range(self) -> float:
        """TTCA risk is evaluated for neighbours within ``risk_range``."""
        return self.risk_range

    @property
    def conflict_range(self) -> float:
        """Inside the protected zone a pair is in conflict now, whatever its tracks."""
        return self.protect_radius


@dataclass
class Avoidance:
    """The avoidance layer's corrections and diagnostics per output row (arrays of length m)."""

    risk_max: np.ndarray
    avoiding: np.ndarray
    d_upsi: np.ndarray
    d_gamma: np.ndarray
    prio_value: np.ndarray
    d_speed: np.ndarray
    alt_target: np.ndarray

    @classmethod
    def none(cls, m: int) -> Avoidance:
        """No conflict: zero corrections, NaN where a value only exists in a conflict."""
        return cls(np.zeros(m), np.zeros(m, dtype=bool), np.zeros(m), np.zeros(m),
                   np.full(m, np.nan), np.zeros(m), np.full(m, np.nan))  # fmt: skip


class VirtualGuidanceRoute(GuidanceLaw[VGRParams]):
    """VGR formation keeping + TTCA/fuzzy-priority collision avoidance + morphing."""

    name = "vgr"
    title = "Virtual guidance route with TTCA risk, fuzzy priority and formation morphing"
    paper = "virtual-guidance-route.txt"
    Params = VGRParams

    def __init__(self, params: VGRParams | dict | None = None) -> None:
        super().__init__(params)
        # per-parameter constants, once (params are frozen)
        p = self.params
        self._psi_max = math.radians(p.psi_dot_max_deg)
        self._gamma_max = math.radians(p.gamma_max_deg)
        self._live_risk = p.risk_threshold * p.latch_release  # a conflict is held above this

    def reset(self) -> None:
        # per vehicle id (sorted): last time, track and track rate
        self._track: dict[str, np.ndarray] = {
            "id": np.zeros(0, dtype=np.int64),
            "t": np.zeros(0),
            "track": np.zeros(0),
            "rate": np.zeros(0),
        }
        self._track_t: float | None = None  # the time of every remembered track, if all share it
        self._ref: tuple[float, float, float] | None = None  # (t, yaw, filtered rate)
        self._dk: dict[int, float] = {}
        self._leader_wp: tuple[np.ndarray, np.ndarray] | None = None  # (previous, current)
        self._morph: tuple[float, tuple[int, ...], MorphResult] | None = None
        # latched conflict decisions per pair code (sorted)
        self._conflicts: dict[str, np.ndarray] = {
            "code": np.zeros(0, dtype=np.int64),
            "avoider": np.zeros(0, dtype=np.int64),
            "side": np.zeros(0),
            "vs": np.zeros(0),
        }

    # --- memory ---------------------------------------------------------------------------

    def _update_rates(self, state: FormationState, track: np.ndarray) -> np.ndarray:
        """Per-row track rate (rad/s) by finite differences, remembered by vehicle id."""
        ids = np.asarray(state.ids, dtype=np.int64)
        mem = self._track
        if ids.tobytes() == mem["id"].tobytes():  # array_equal, 20x cheaper on a few rows
            # steady case (same fleet, same order): every row is known at k = row, so skip
            # the id lookup; the same update as below, in place
            t0 = self._track_t
            if t0 is not None:
                # every track was taken at t0 (the usual tick): one dt, no masks
                if not state.t > t0:
                    return mem["rate"].copy()
                rates = track - mem["track"]  # wrap_pi in place, then / dt
                rates += math.pi
                np.remainder(rates, 2.0 * math.pi, out=rates)
                rates -= math.pi
                rates /= state.t - t0
                mem["t"].fill(state.t)
                mem["track"] = track.copy()
                mem["rate"] = rates.copy()
                self._track_t = state.t
                return rates
            dt = state.t - mem["t"]
            fresh = dt > 0
            raw = np.asarray(wrap_pi(track - mem["track"])) / np.where(fresh, dt, 1.0)
            rates = np.where(fresh, raw, mem["rate"])
            mem["t"][fresh] = state.t
            mem["track"][fresh] = track[fresh]
            mem["rate"][fresh] = rates[fresh]
            self._track_t = state.t if fresh.all() else None
            return rates
        self._track_t = None
        k = np.searchsorted(mem["id"], ids)
        k_ok = np.minimum(k, max(len(mem["id"]) - 1, 0))
        known = (k < len(mem["id"])) & (mem["id"][k_ok] == ids) if len(mem["id"]) else k < 0
        rates = np.zeros(len(ids))
        if np.any(known):
            kk = k_ok[known]
            dt = state.t - mem["t"][kk]
            fresh = dt > 0
            raw = np.asarray(wrap_pi(track[known] - mem["track"][kk])) / np.where(fresh, dt, 1.0)
            rate = np.where(fresh, raw, mem["rate"][kk])
            rates[known] = rate
            upd = kk[fresh]
            mem["t"][upd] = state.t
            mem["track"][upd] = track[known][fresh]
            mem["rate"][upd] = rate[fresh]
        if np.any(~known):
            new_ids = np.concatenate([mem["id"], ids[~known]])
            order = np.argsort(new_ids, kind="stable")
            self._track = {
                "id": new_ids[order],
                "t": np.concatenate([mem["t"], np.full((~known).sum(), state.t)])[order],
                "track": np.concatenate([mem["track"], track[~known]])[order],
                "rate": np.concatenate([mem["rate"], np.zeros((~known).sum())])[order],
            }
        return rates

    def _ref_turn_rate(self, state: FormationState) -> float:
        p = self.params
        if self._ref is None:
            self._ref = (state.t, state.ref_yaw, 0.0)
            return 0.0
        t0, yaw0, rate0 = self._ref
        if state.t <= t0:
            return rate0
        dt = state.t - t0
        raw = float(wrap_pi(float(state.ref_yaw) - float(yaw0))) / dt
        a = dt / (p.turn_rate_tau + dt)
        rate = rate0 + a * (raw - rate0)
        self._ref = (state.t, state.ref_yaw, rate)
        return rate

    def _morphed_offsets(self, state: FormationState) -> MorphResult | None:
        p = self.params
        if not (p.morph and p.avoidance) or state.obstacles.count == 0:
            return None
        key = tuple(state.ids.tolist())
        if self._morph is not None:
            t0, ids0, res = self._morph
            if ids0 == key and 0.0 <= state.t - t0 < p.morph_period:
                return res
        order = np.argsort(-state.priorities(), kind="stable")
        fixed = np.zeros(state.n, dtype=bool)
        if state.leader >= 0:
            fixed[state.leader] = True
        settings = MorphSettings(
            clearance=p.morph_clearance,
            min_separation=p.morph_min_separation,
            lookahead=p.morph_lookahead,
            behind=p.morph_behind,
            lateral_range=p.morph_lateral_range,
            lateral_step=p.morph_lateral_step,
            long_step=p.morph_long_step,
            max_long_steps=int(p.morph_max_long_steps),
            long_weight=p.morph_long_weight,
        )
        res = morph_formation(
            state.ref_pos, state.ref_yaw, state.slot_offset, state.obstacles, order, fixed, settings
        )
        self._morph = (state.t, key, res)
        return res

    # --- the law --------------------------------------------------------------------------

    def compute(self, state: FormationState, who: np.ndarray | None = None) -> GuidanceOutput:
        check_finite("vgr", state, np.asarray(state.pos, dtype=float), np.asarray(state.vel))
        p = self.params
        idx = rows(state, who)
        pos = np.asarray(state.pos, dtype=float)
        vel = np.asarray(state.vel, dtype=float)
        track = np.arctan2(vel[:, 1], vel[:, 0])
        speed = np.sqrt((vel * vel).sum(axis=1))  # linalg.norm costs more on few rows
        rates = self._update_rates(state, track)
        omega = self._ref_turn_rate(state)
        psi_max, gamma_max = self._psi_max, self._gamma_max
        morph = self._morphed_offsets(state)
        slots = self._slots(state, morph)

        m = len(idx)
        v_d = np.zeros(m)
        u_psi = np.zeros(m)
        gamma_d = np.zeros(m)
        dk_out = np.full(m, np.nan)
        is_leader = idx == state.leader if state.leader >= 0 else np.zeros(m, dtype=bool)
        w = np.flatnonzero(~is_leader)
        if len(w):
            rw = idx[w]
            self._wingmen(state, rw, w, slots, track, speed, omega, v_d, u_psi, gamma_d, dk_out)
        if np.any(is_leader):
            k = int(np.flatnonzero(is_leader)[0])
            lr = state.leader
            v_d[k], u_psi[k], gamma_d[k] = self._leader(state, float(speed[lr]), float(track[lr]))

        # TTCA collision avoidance (Delta u_psi, Delta gamma) for the lower-priority vehicle
        av = Avoidance.none(m)
        if p.avoidance and p.collision_avoidance and state.n > 1:
            self._avoid(state, idx, track, speed, rates, slots, av)
            tgt = np.isfinite(av.alt_target)
            if np.any(tgt):
                gamma_d[tgt] = self._climb(av.alt_target[tgt] + pos[idx[tgt], 2])
            v_d = _clip(v_d + av.d_speed, *self._speed_bounds(state))

        # superposition with precedence: the nominal command is clipped to the headroom the
        # avoidance correction leaves inside the rate / angle limits
        d_upsi, d_gamma = av.d_upsi, av.d_gamma
        u_room = np.maximum(psi_max - np.abs(d_upsi), 0.0)
        u_total = _clip(_clip(u_psi, -u_room, u_room) + d_upsi, -psi_max, psi_max)
        if p.climb_law == "angle":
            g_room = np.maximum(gamma_max - np.abs(d_gamma), 0.0)
            g_total = _clip(_clip(gamma_d, -g_room, g_room) + d_gamma, -gamma_max, gamma_max)
        else:  # printed: u_gamma is a flight-path-angle rate, realised by the autopilot gain
            horiz = np.maximum(np.hypot(vel[idx, 0], vel[idx, 1]), 1e-9)
            gamma_now = np.arctan2(-vel[idx, 2], horiz)
            g_total = np.clip(gamma_now + (gamma_d + d_gamma) / p.k_gamma_ap, -gamma_max, gamma_max)
        v_cmd = velocity_from_commands(v_d, track[idx], u_total, g_total, p.k_ap)
        info = {
            "d_k": dk_out,
            "risk_max": av.risk_max,
            "avoiding": av.avoiding,
            "priority_value": av.prio_value,
            "u_psi": u_total,
            **self._morph_info(morph, idx),
        }
        return GuidanceOutput(velocity=v_cmd, slots=slots[idx], info=info)

    def _slots(self, state: FormationState, morph: MorphResult | None) -> np.ndarray:
        """Every row's desired position now (morphed if an obstacle is ahead); a real
        leader's slot is where it is."""
        p = self.params
        pos = np.asarray(state.pos, dtype=float)
        offsets = morph.offsets if morph is not None else np.asarray(state.slot_offset, float)
        psi_l = float(state.ref_yaw)
        ref = np.asarray(state.ref_pos, dtype=float)
        if p.slot_form == "printed":
            slots = np.empty((state.n, 3))
            slots[:, :2] = desired_position(
                ref[:2], psi_l, -offsets[:, 0], offsets[:, 1], "printed"
            )
            slots[:, 2] = ref[2] + offsets[:, 2]
        elif morph is not None:
            slots = body_to_world(ref, psi_l, offsets)
        else:
            slots = np.asarray(state.slot_pos, dtype=float).copy()
        if state.leader >= 0:
            slots[state.leader] = pos[state.leader]
        return slots

    @staticmethod
    def _morph_info(morph: MorphResult | None, idx: np.ndarray | list[int]) -> dict:
        """The morphing diagnostics of rows ``idx``."""
        m = len(idx)
        if morph is None:
            return {
                "morphed": np.zeros(m, dtype=bool),
                "d_avoid": np.zeros(m),
                "d_long": np.zeros(m),
            }
        d_avoid, d_long = morph.d_avoid[idx], morph.d_long[idx]
        return {"morphed": (d_avoid != 0) | (d_long != 0), "d_avoid": d_avoid, "d_long": d_long}

    # --- nominal commands -----------------------------------------------------------------

    def _wingmen(self, state, rw, w, slots, track, speed, omega, v_d, u_psi, gamma_d, dk_out):
        p = self.params
        psi_l = float(state.ref_yaw)
        pos = np.asarray(state.pos, dtype=float)
        pxy = pos[rw, :2]
        sxy = slots[rw, :2]
        e = sxy - pxy
        h = heading_unit(psi_l)
        r = right_unit(psi_l)
        e_long = e @ h
        e_lat = e @ r
        if p.blend == "linear":
            dk = blend_dk(e_long, e_lat, p.inner_ellipse, p.outer_ellipse)
        else:
            prev = np.array([self._dk.get(int(i), np.nan) for i in state.ids[rw]])
            dk = switch_dk(e_long, e_lat, p.inner_ellipse, p.outer_ellipse, prev)
            for i, d in zip(state.ids[rw].tolist(), dk.tolist(), strict=True):
                self._dk[i] = d
        g1, g2 = guidance_route(pxy, sxy, psi_l, dk, p.delta, p.route_form, p.route_direction)
        psi_r, e_ct, e_head = route_errors(pxy, track[rw], g1, g2, psi_l)
        u = heading_rate_command(e_ct, e_head, p.k_path, p.k_head, p.cross_track_sat)
        if p.turn_feedforward:
            u = u + dk * omega
        ref_vel = np.asarray(state.ref_vel, dtype=float)
        if p.speed_feedforward == "slot":
            arm = slots[rw, :2] - np.asarray(state.ref_pos, dtype=float)[:2]
            sv = ref_vel[None, :2] + omega * np.stack([-arm[:, 1], arm[:, 0]], axis=1)
            v_ref = np.hypot(np.hypot(sv[:, 0], sv[:, 1]), ref_vel[2])
        else:
            v_ref = np.full(len(rw), float(np.linalg.norm(ref_vel)))
        vd = speed_command(v_ref, e_long, speed[rw], track[rw], psi_r, p.k1, p.k2)
        alt_err = -(slots[rw, 2] - pos[rw, 2])  # desired altitude - altitude
        v_d[w] = _clip(vd, *self._speed_bounds(state))
        u_psi[w] = u
        gamma_d[w] = self._climb(alt_err)
        dk_out[w] = dk

    def _speed_bounds(self, state: FormationState) -> tuple[float, float]:
        """The paper's v_min..v_max for fixed-wing; a multicopter may hover (0..max_speed)."""
        p = self.params
        if state.airframe == "fixed_wing":
            return p.v_min, p.v_max
        return 0.0, min(p.v_max, float(state.max_speed))

    def _climb(self, alt_err: np.ndarray) -> np.ndarray:
        """Flight-path command from the altitude error (desired - actual), per row."""
        g = self.params.k_h * alt_err
        if self.params.climb_law == "angle":
            return _clip(g, -self._gamma_max, self._gamma_max)
        return g

    def _climb_one(self, alt_err: float) -> float:
        """``_climb`` for one row in scalars."""
        g = self.params.k_h * alt_err
        if self.params.climb_law == "angle":
            return min(max(g, -self._gamma_max), self._gamma_max)
        return g

    def _leader(self, state: FormationState, spd: float, trk: float) -> tuple[float, float, float]:
        """A real leader flies its route: path following on the segment to its waypoint.

        One row: scalar ``math`` arithmetic (same formulas as ``route_errors`` /
        ``heading_rate_command`` / ``_climb``), since numpy calls on 1-element arrays cost
        more than the arithmetic itself. ``spd``/``trk``: its speed and track.
        Returns (v_d, u_psi, gamma_d).
        """
        p = self.params
        lr = state.leader
        px, py, pz = np.asarray(state.pos[lr], dtype=float).tolist()
        lo, hi = self._speed_bounds(state)
        v = min(max(p.leader_speed if p.leader_speed is not None else spd, lo), hi)
        wp = state.waypoint
        if wp is None:
            return v, 0.0, 0.0
        wx, wy, wz = np.asarray(wp, dtype=float).tolist()
        mem = self._leader_wp
        if mem is None:
            mem = (np.array([px, py, pz]), np.array([wx, wy, wz]))
        else:
            prev = mem[1].tolist()
            if prev != [wx, wy, wz] and not all(
                abs(a - b) <= 1e-8 + 1e-5 * abs(b) for a, b in zip(prev, (wx, wy, wz), strict=True)
            ):  # np.allclose(previous waypoint, wp)
                mem = (mem[1], np.array([wx, wy, wz]))
        self._leader_wp = mem
        qx, qy = mem[0].tolist()[:2]
        if math.hypot(wx - px, wy - py) < 1e-6:
            e_ct = e_head = 0.0
        else:
            dx, dy = wx - qx, wy - qy
            psi_r = math.atan2(dy, dx) if math.hypot(dx, dy) > 1e-9 else trk
            e_ct = (qx - px) * -math.sin(psi_r) + (qy - py) * math.cos(psi_r)
            e_head = float(wrap_pi(psi_r - trk))
        if p.cross_track_sat > 0:
            e_ct = p.cross_track_sat * math.tanh(e_ct / p.cross_track_sat)
        return v, p.k_path * e_ct + p.k_head * e_head, self._climb_one(pz - wz)

    # --- avoidance ------------------------------------------------------------------------

    def _avoid(self, state, idx, track, speed, rates, slots, av: Avoidance) -> None:
        """TTCA risk over every pair of rows ``idx``; decisions into ``av``."""
        p = self.params
        pos = np.asarray(state.pos, dtype=float)
        vel = np.asarray(state.vel, dtype=float)
        pr = pairs_within(pos, p.risk_range, None if len(idx) == state.n else idx)
        i, j = pr.i, pr.j
        if len(i) == 0:
            return
        u, ct = collision_risk(
            pos[i], vel[i], pos[j], vel[j], p.k_t, p.k_tij, p.k_d, p.risk_time,
            p.sin_parallel, p.parallel_miss, p.protect_radius, p.miss_radius,
        )  # fmt: skip
        out_row = np.full(state.n, -1, dtype=int)
        out_row[idx] = np.arange(len(idx))
        oi = out_row[i]
        np.maximum.at(av.risk_max, oi[oi >= 0], u[oi >= 0])
        if not (u > self._live_risk).any():
            # fast path (steady formation flight): nothing to decide, forget old conflicts
            if len(self._conflicts["code"]):
                self._latch(state, idx, i, j, u, u > 1, u, u, u, u)
            return
        self._resolve(state, idx, i, j, oi, u, ct, track, speed, rates, slots, av)

    def _resolve(self, state, idx, i, j, oi, u, ct, track, speed, rates, slots, av: Avoidance):
        """Who avoids in each live pair (fuzzy priority, latched) and the corrections.

        ``oi`` maps each pair to its output row (-1: a row not asked about)."""
        p = self.params
        pos = np.asarray(state.pos, dtype=float)
        vel = np.asarray(state.vel, dtype=float)
        avoiding, d_upsi, d_gamma, d_speed = av.avoiding, av.d_upsi, av.d_gamma, av.d_speed
        pv, alt_target = av.prio_value, av.alt_target
        # both directions of every pair in one call each (i's view, then j's)
        ij, ji = np.concatenate([i, j]), np.concatenate([j, i])
        miss = np.concatenate([ct.miss, -ct.miss])
        if p.avoid_side_rule in ("align", "slot"):
            side = alignment_side(vel[ij], vel[ji], miss)
            if p.avoid_side_rule == "slot" and slots is not None:
                # keep each vehicle on its own side of the other's slot: never cross over
                # (dot products with each track's right unit (-sin, cos), column by column)
                dsx, dsy = slots[ij, 0] - slots[ji, 0], slots[ij, 1] - slots[ji, 1]
                dpx, dpy = pos[ij, 0] - pos[ji, 0], pos[ij, 1] - pos[ji, 1]
                rx, ry = -np.sin(track[ij]), np.cos(track[ij])
                lat = dsx * rx + dsy * ry
                # only where no crossing is needed (current order = slot order)
                keep = (np.abs(lat) > p.protect_radius) & ((dpx * rx + dpy * ry) * lat > 0)
                side = np.where(keep, np.sign(lat), side)
        else:
            side = avoidance_side(vel[ij], miss)
        health = np.ones(state.n) if state.health is None else np.asarray(state.health, dtype=float)
        mp_rate = math.radians(p.mp_turn_rate_deg)
        mp = manoeuvring_potential(rates[ij], side, speed[ij], p.v_min, p.v_max, mp_rate)
        val = fuzzy_priority(health[ij], mp)
        n_pairs = len(i)
        side_i, side_j = side[:n_pairs], side[n_pairs:]
        val_i, val_j = val[:n_pairs], val[n_pairs:]
        hier = state.priorities()
        lower_hier = (hier[i] < hier[j]) | ((hier[i] == hier[j]) & (state.ids[i] > state.ids[j]))
        if p.priority_rule == "table":
            diff = val_i - val_j
        else:
            diff = val_j - val_i
        i_avoids = np.where(np.abs(diff) > p.tie_tolerance, diff > 0, lower_hier)
        z_i = pos[i, 2] + vel[i, 2] * ct.t_i
        z_j = pos[j, 2] + vel[j, 2] * ct.t_j
        vs = vertical_side(z_i, z_j)
        if p.latch_decisions:
            i_avoids, side_i, vs = self._latch(state, idx, i, j, u, i_avoids, side_i, side_j, vs,
                                               vertical_side(z_j, z_i))  # fmt: skip
        strength = _clip((u / p.risk_threshold - 1.0) / (p.risk_full - 1.0), 0.0, 1.0)
        act = i_avoids & (u > p.risk_threshold)
        rate_full = math.radians(p.avoid_turn_rate_deg)
        gam_full = math.radians(p.avoid_gamma_deg)
        a = act & (oi >= 0)
        # several conflicts: the strongest sets the magnitude, risk-weighted sides the direction
        weight = np.zeros(len(idx))
        side_sum = np.zeros(len(idx))
        vert_sum = np.zeros(len(idx))
        s_max = np.zeros(len(idx))
        np.add.at(weight, oi[a], u[a])
        np.add.at(side_sum, oi[a], u[a] * side_i[a])
        np.add.at(vert_sum, oi[a], u[a] * vs[a])
        np.maximum.at(s_max, oi[a], strength[a])
        wsafe = np.maximum(weight, 1e-300)
        d_upsi += np.where(weight > 0, s_max * rate_full * side_sum / wsafe, 0.0)
        # give way by dropping behind: slow down unless every conflicting other is behind
        ahead_by = (pos[j, 0] - pos[i, 0]) * np.cos(track[i]) + (pos[j, 1] - pos[i, 1]) * np.sin(
            track[i]
        )  # the other's position along our track
        ahead = ahead_by >= -0.5 * p.protect_radius
        s_slow = np.zeros(len(idx))
        np.maximum.at(s_slow, oi[a & ahead], strength[a & ahead])
        d_speed -= s_slow * p.avoid_speed
        d_gamma += np.where(weight > 0, s_max * gam_full * vert_sum / wsafe, 0.0)
        avoiding[oi[a]] = True
        if p.avoid_vsep > 0:
            # hold a vertical offset from the other while the (latched) conflict lasts, so a
            # wingman whose slot is across another's lane can pass over or under it instead
            # of being pushed back by its own altitude hold
            held = i_avoids & (u > self._live_risk) & (oi >= 0)
            if np.any(held):
                q = np.flatnonzero(held)
                q = q[np.lexsort((u[q], oi[q]))]
                last = np.concatenate([oi[q][1:] != oi[q][:-1], [True]])
                q = q[last]
                alt_target[oi[q]] = -pos[j[q], 2] + vs[q] * p.avoid_vsep
        # each row's own fuzzy value in its riskiest pair (diagnostics)
        have = np.flatnonzero(oi >= 0)
        if len(have):
            order = have[np.lexsort((u[have], oi[have]))]  # by row, then risk ascending
            last = np.concatenate([oi[order][1:] != oi[order][:-1], [True]])
            pv[oi[order][last]] = val_i[order][last]

    def _latch(self, state, idx, i, j, u, i_avoids, side_i, side_j, vs_i, vs_j):
        """Hold each conflict's decision (who avoids, which way) until its risk subsides.

        Re-deciding every tick lets the turn itself flip the predicted miss side and the
        manoeuvring potential, so both vehicles end up weaving (the oscillation the paper's
        priority logic is meant to prevent). A pair's decision is taken when U first exceeds
        the threshold and released when U falls below ``latch_release`` times it.
        Stored per pair code (lower id, higher id) in sorted arrays: no per-pair Python.
        """
        p = self.params
        ids = np.asarray(state.ids, dtype=np.int64)
        a_id, b_id = ids[i], ids[j]
        code = np.minimum(a_id, b_id) * _CODE + np.maximum(a_id, b_id)
        mem = self._conflicts
        live = u > p.risk_threshold * p.latch_release
        # look up existing decisions
        k = np.searchsorted(mem["code"], code)
        k_ok = np.minimum(k, max(len(mem["code"]) - 1, 0))
        found = (mem["code"][k_ok] == code) if len(mem["code"]) else np.zeros(len(code), bool)
        found &= live
        new = live & ~found & (u > p.risk_threshold)
        av_id = np.where(i_avoids, a_id, b_id)
        av_side = np.where(i_avoids, side_i, side_j)
        av_vs = np.where(i_avoids, vs_i, vs_j)
        dec_id = np.where(found, mem["avoider"][k_ok] if len(mem["code"]) else 0, av_id)
        dec_side = np.where(found, mem["side"][k_ok] if len(mem["code"]) else 0.0, av_side)
        dec_vs = np.where(found, mem["vs"][k_ok] if len(mem["code"]) else 0.0, av_vs)
        use = found | new
        i_av = np.where(use, dec_id == a_id, i_avoids)
        side = np.where(use & i_av, dec_side, side_i)
        vs = np.where(use & i_av, dec_vs, vs_i)
        # keep: live decisions, plus old ones about vehicles we were not asked about
        asked = _isin(mem["code"] // _CODE, ids[idx]) | _isin(mem["code"] % _CODE, ids[idx])
        keep_old = ~asked | _isin(mem["code"], code[live])
        if keep_old.all() and not new.any():
            return i_av, side, vs  # a held conflict: the memory stays as it is
        codes = np.concatenate([mem["code"][keep_old], code[new]])
        uniq, first = np.unique(codes, return_index=True)
        self._conflicts = {
            "code": uniq,
            "avoider": np.concatenate([mem["avoider"][keep_old], av_id[new]])[first],
            "side": np.concatenate([mem["side"][keep_old], av_side[new]])[first],
            "vs": np.concatenate([mem["vs"][keep_old], av_vs[new]])[first],
        }
        return i_av, side, vs


# reference speed the defaults are sized for (the paper's 170 m/s formation)
DEFAULT_SPEED = 170.0


def params_for_speed(cruise_speed: float, **overrides: Any) -> dict[str, Any]:
    """VGR parameters rescaled from the paper's 170 m/s to another cruise speed.

    Distances scale with speed and gains per metre inversely, so every time constant, intercept
    angle and turn rate stays what it is at 170 m/s (a 15 m/s plane gets a 44 m route distance,
    a 13 m protected zone, v 10.6..22 m/s). ``overrides`` win. For QGC-imported plans and small
    fixed-wing UAVs whose missions do not set the law's parameters.
    """
    if not (cruise_speed > 0 and math.isfinite(cruise_speed)):
        raise ValueError(f"params_for_speed: cruise_speed must be > 0 m/s, got {cruise_speed}")
    d = VGRParams()
    f = cruise_speed / DEFAULT_SPEED
    out: dict[str, Any] = {
        "delta": d.delta * f,
        "inner_ellipse": (d.inner_ellipse[0] * f, d.inner_ellipse[1] * f),
        "outer_ellipse": (d.outer_ellipse[0] * f, d.outer_ellipse[1] * f),
        "v_min": d.v_min * f,
        "v_max": d.v_max * f,
        "k_path": d.k_path / f,
        "cross_track_sat": d.cross_track_sat * f,
        "k_h": d.k_h / f,
        "k_d": d.k_d / f**2,
        "risk_range": d.risk_range * f,
        "parallel_miss": d.parallel_miss * f,
        "protect_radius": d.protect_radius * f,
        "avoid_speed": d.avoid_speed * f,
        "avoid_vsep": d.avoid_vsep * f,
        "morph_clearance": d.morph_clearance * f,
        "morph_min_separation": d.morph_min_separation * f,
        "morph_lookahead": d.morph_lookahead * f,
        "morph_behind": d.morph_behind * f,
        "morph_lateral_range": d.morph_lateral_range * f,
        "morph_lateral_step": d.morph_lateral_step * f,
        "morph_long_step": d.morph_long_step * f,
    }
    out.update(overrides)
    VGRParams(**out)  # validate now: a bad override fails here, naming the field
    return out
