"""What a core reports of its per-copy record (:class:`Readout`): observations, the gust, tip
deflections, infos and limit flags."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flutter_env.envs.copy_state import CopyState
from flutter_env.envs.observation import ObservationMap


@dataclass(frozen=True, eq=False)
class Readout:
    """The readings of a core's copies, each a function of a :class:`CopyState`: the
    observation map, the tip-deflection row over the modes, the plant's ``n_plant``
    and the sampled ``nz`` states, whether the gust is held white noise, the divergence
    threshold (m), the accelerometers that carry noise ``ns``, whether each copy has its own
    actuator draws (``randomised``) and whether the actuator is rate-limited."""

    obs_map: ObservationMap
    tip_row: np.ndarray
    n_plant: int
    nz: int
    white: bool
    divergence_tip: float
    ns: int
    randomised: bool
    limited: bool

    def observe(self, s: CopyState) -> np.ndarray:
        """Observations of every copy; with sensor noise the accelerometers read q̈-derived
        accelerations plus the step's white noise."""
        if self.ns:
            return self.obs_map.observe(s.v[:, :self.nz], s.delta, s.delta_rate, s.meas_noise)
        return self.obs_map.observe(s.v[:, :self.nz], s.delta, s.delta_rate)

    def observe1(self, s: CopyState) -> np.ndarray:
        """Observation of copy 0 as float32 (the single environment's path)."""
        if self.ns:
            return self.obs_map.observe_one(s.v[0], s.delta[0], s.delta_rate[0], s.meas_noise[0])
        return self.obs_map.observe_one(s.v[0], s.delta[0], s.delta_rate[0])

    def gust_at(self, s: CopyState, i: int) -> float:
        """w_g (m/s) of copy ``i``."""
        return float(s.w_white[i]) if self.white else float(s.C_w[i].dot(s.v[i, :self.nz]))

    def gusts(self, s: CopyState) -> np.ndarray:
        """w_g (m/s) of every copy."""
        return s.w_white.copy() if self.white else np.einsum("ij,ij->i", s.C_w, s.v[:, :self.nz])

    def tip_deflections(self, s: CopyState) -> np.ndarray:
        """Tip deflection (m) of every copy."""
        return s.v[:, :self.tip_row.size] @ self.tip_row

    def tip_deflection(self, s: CopyState, i: int) -> float:
        """Tip deflection (m) of copy ``i``."""
        return float(s.v[i, :self.tip_row.size] @ self.tip_row)

    def info(self, s: CopyState, i: int, flags: tuple | None = None, tip: float | None = None) -> dict:
        """The info dict of copy ``i``; ``flags`` = (action clipped, position saturated, rate
        saturated, terminated) of the step just taken, ``tip`` its tip deflection (m) as the step
        computed it (the one its termination read; else from the state).  (Built with few calls:
        the single environment asks for it every step.)"""
        c = s.cond[i]
        tip = self.tip_deflection(s, i) if tip is None else tip
        d = {"delta": float(s.delta[i]), "delta_rate": float(s.delta_rate[i]), "w_g": self.gust_at(s, i),
             "state": s.v[i, :self.n_plant].copy(), "tip_deflection": tip, "mach": c.mach, "qbar": c.qbar,
             "qbar_ratio": c.qbar_ratio}
        if self.randomised:
            d.update(zip(("authority", "actuator_lag", "sensor_noise"), map(float, s.draws[i])))
        if flags is not None:
            clipped, pos_sat, rate_sat, terminated = flags
            d["action_clipped"], d["position_saturated"], d["rate_saturated"] = (bool(clipped), bool(pos_sat),
                                                                                 bool(rate_sat))
            if terminated:
                d["divergence"] = ("state not finite" if not math.isfinite(tip) else
                                   f"|tip deflection| {abs(tip):.4g} m > {self.divergence_tip:g} m")
        return d

    def at_limits(self, s: CopyState, tol: float = 1e-9) -> np.ndarray:
        """Whether each copy's deflection sits at its position limit or (limited actuator) its
        rate at its rate limit, to relative ``tol`` (each copy's own actuator)."""
        lim = np.abs(s.delta) >= s.position_limit * (1 - tol)
        if self.limited:
            lim |= np.abs(s.delta_rate) >= s.rate_limit * (1 - tol)
        return lim


def step_flags(out: dict, i: int) -> tuple:
    """:meth:`Readout.info`'s ``flags`` of copy ``i`` from a core's step result."""
    return (out["clipped"][i], out["position_saturated"][i], out["rate_saturated"][i], out["terminated"][i])


__all__ = ["Readout", "step_flags"]
