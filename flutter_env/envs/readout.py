"""What a core reports (part of :class:`flutter_env.envs.core.FlutterCore`): observations, the
gust, tip deflections, infos and limit flags of its copies."""

from __future__ import annotations

import math

import numpy as np


class Readout:
    """Observations and per-copy outputs of the core's arrays."""

    @property
    def obs_dim(self) -> int:
        return self.obs_map.dim

    def observation_layout(self) -> list[int | None]:
        """Position of each plant state in the observation (None where absent)."""
        return self.obs_map.layout()

    def observe(self) -> np.ndarray:
        """Observations of every copy; with ``sensor_noise`` the accelerometers read
        q̈-derived accelerations plus white noise of that rms, drawn once a step."""
        s = self.per_copy
        if self._ns:
            return self.obs_map.observe(self.z, s.delta, s.delta_rate, s.meas_noise)
        return self.obs_map.observe(self.z, s.delta, s.delta_rate)

    def observe1(self) -> np.ndarray:
        """Observation of copy 0 as float32 (the single environment's path)."""
        s = self.per_copy
        if self._ns:
            return self.obs_map.observe_one(s.v[0], s.delta[0], s.delta_rate[0], s.meas_noise[0])
        return self.obs_map.observe_one(s.v[0], s.delta[0], s.delta_rate[0])

    def gust_at(self, i: int) -> float:
        """w_g (m/s) of copy ``i``."""
        s = self.per_copy
        return float(s.w_white[i]) if self.gust == "white" else float(s.C_w[i].dot(s.v[i, :self.nz]))

    def gusts(self) -> np.ndarray:
        """w_g (m/s) of every copy."""
        s = self.per_copy
        if self.gust == "white":
            return s.w_white.copy()
        return np.einsum("ij,ij->i", s.C_w, s.v[:, :self.nz])

    def tip_deflections(self) -> np.ndarray:
        """Tip deflection (m) of every copy."""
        return self.per_copy.v[:, :self.n_modes] @ self.tip_row

    def tip_deflection(self, i: int) -> float:
        """Tip deflection (m) of copy ``i``."""
        return float(self.per_copy.v[i, :self.n_modes] @ self.tip_row)

    def info(self, i: int, flags: tuple | None = None, tip: float | None = None) -> dict:
        """The info dict of copy ``i``; ``flags`` = (action clipped, position saturated, rate
        saturated, terminated) of the step just taken, ``tip`` its tip deflection (m) as the step
        computed it (the one its termination read; else from the state).  (Built with few calls:
        the single environment asks for it every step.)"""
        s = self.per_copy
        c = s.cond[i]
        tip = self.tip_deflection(i) if tip is None else tip
        d = {"delta": float(s.delta[i]), "delta_rate": float(s.delta_rate[i]), "w_g": self.gust_at(i),
             "state": s.v[i, :self.n_plant].copy(), "tip_deflection": tip, "mach": c.mach, "qbar": c.qbar,
             "qbar_ratio": c.qbar_ratio}
        if self._dr:
            d.update(zip(("authority", "actuator_lag", "sensor_noise"), map(float, s.draws[i])))
        if flags is not None:
            clipped, pos_sat, rate_sat, terminated = flags
            d["action_clipped"], d["position_saturated"], d["rate_saturated"] = (bool(clipped), bool(pos_sat),
                                                                                 bool(rate_sat))
            if terminated:
                d["divergence"] = ("state not finite" if not math.isfinite(tip) else
                                   f"|tip deflection| {abs(tip):.4g} m > {self.divergence_tip:g} m")
        return d

    def step_flags(self, out: dict, i: int) -> tuple:
        """:meth:`info`'s ``flags`` of copy ``i`` from a :meth:`step` result."""
        return (out["clipped"][i], out["position_saturated"][i], out["rate_saturated"][i], out["terminated"][i])

    def at_limits(self, tol: float = 1e-9) -> np.ndarray:
        """Whether each copy's deflection sits at its position limit or (limited actuator) its
        rate at its rate limit, to relative ``tol`` (each copy's own actuator)."""
        s = self.per_copy
        lim = np.abs(s.delta) >= s.position_limit * (1 - tol)
        if self.actuator.kind == "limited":
            lim |= np.abs(s.delta_rate) >= s.rate_limit * (1 - tol)
        return lim

    def bytes_per_copy(self) -> int:
        """Bytes one copy holds in the per-copy arrays."""
        return self.per_copy.bytes_per_copy()
