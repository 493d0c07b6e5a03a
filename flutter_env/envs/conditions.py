"""The sampled conditions of a core: the aeroelastic model of each Mach number, shared by every
core of the process, and the sampled plant + gust filter of each (Mach, q) it meets, built
once and padded to the core's state size (:class:`ConditionCache`); a condition's rows of the
one-product transition (:func:`transition_rows`) and an episode's initial state at it
(:func:`release_state`)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from flutter_env.aeroelastic import published
from flutter_env.analysis.regulator import activity_scale
from flutter_env.config import EnvConfig
from flutter_env.envs.build import shared_model
from flutter_env.envs.dynamics import Condition, sample_condition


class ConditionCache:
    """The models by Mach number and the sampled conditions by key, of one wing padded to ``nz``
    states; ``models`` the ones already built, ``scale`` the activity scale where known."""

    def __init__(self, wing, nz: int, models: dict[float, Any], scale=None):
        self.wing, self.nz = wing, nz
        self.models: dict[float, Any] = dict(models)
        self.conditions: dict[tuple, Condition] = {}
        self.scale = scale

    def model(self, mach: float):
        if mach not in self.models:
            self.models[mach] = shared_model(self.wing, mach)
        return self.models[mach]

    def activity_scale(self, config: EnvConfig):
        """The wing's partial-state LQR activity relative to the paper's, at the nominal Mach
        number and the design margin (:func:`flutter_env.analysis.regulator.activity_scale`)."""
        if self.scale is None:
            self.scale = activity_scale(self.model(config.nominal_mach), published.DESIGN_MARGIN, config.gust_scale)
        return self.scale

    def condition(self, config: EnvConfig, mach: float, q: float, gust_intensity: float | None = None) -> Condition:
        """The sampled matrices at (Mach, q) (:func:`flutter_env.envs.dynamics.sample_condition`),
        cached; ``gust_intensity`` (m/s) other than the configuration's gives a condition of its
        own (its key then carries it: (Mach, q, σ_w))."""
        sigma = config.gust_intensity if gust_intensity is None else float(gust_intensity)
        key = (float(mach), float(q)) if sigma == config.gust_intensity else (float(mach), float(q), sigma)
        if key not in self.conditions:
            cfg = config if len(key) == 2 else config.replace(gust_intensity=sigma)
            c = sample_condition(self.model(mach), cfg, mach, q, self.nz)
            if len(key) == 3:
                c = dataclasses.replace(c, key=key)
            self.conditions[key] = c
        return self.conditions[key]


def transition_rows(c: Condition, nr: int, tip_row: np.ndarray) -> np.ndarray:
    """[Φ Γ Γ_r Γ_w L | tip row]ᵀ of condition ``c`` (``nr`` noise directions): the input row
    [z_k, s_k, r_k, w_k, ξ_k] times it is [z_{k+1}, tip_{k+1}]."""
    W = np.hstack([c.Phi, c.Gamma[:, None], c.Gamma_r[:, None], c.Gamma_w[:, None], c.L[:, :nr]])
    nz = c.Phi.shape[0]
    WT = np.empty((W.shape[1], nz + 1))
    WT[:, :nz] = W.T
    WT[:, nz] = tip_row @ W[:tip_row.size]
    return WT


def release_state(c: Condition, rng: np.random.Generator, tip_row: np.ndarray, n_plant: int,
                  release_tip: float) -> np.ndarray:
    """An episode's initial z = [X, x_f] at ``c``, drawn from ``rng`` in this order: the
    stationary gust state, then the release displacement q₀ (random, scaled so that the modes'
    tip contributions have root-sum-square ``release_tip`` m).  The wing starts in static
    equilibrium under the first gust sample (A X* + H w_g = 0), plus q₀ released at rest:
    q̇ = 0 and [q̈, lags] = −A₂₂⁻¹ A₂₀ q₀, so that their rates are 0."""
    n_modes = tip_row.size
    z = c.stationary @ rng.standard_normal(c.Phi.shape[0])
    q0 = rng.standard_normal(n_modes)
    rss = float(np.sqrt(np.sum((tip_row * q0) ** 2)))
    q0 = q0 * (release_tip / rss) if rss > 1e-12 and release_tip else np.zeros(n_modes)
    if c.C_w.any():
        z[:n_plant] = c.static_gust * float(c.C_w @ z)
    z[:n_modes] += q0
    z[2 * n_modes:n_plant] += c.release @ q0
    return z


__all__ = ["ConditionCache", "release_state", "transition_rows"]
