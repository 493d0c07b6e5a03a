"""The LQR baseline laws as small frozen policy objects.

Each law is a gain row K over the paper's state X = [q, q̇, q̈] (δ = K X, rad), the set
of states it reads, its design condition and its weights.  ``predict`` has
stable-baselines3's signature, so every evaluator calls a law like a learned policy:
unbound, the observation is the plant state and the action δ in rad; bound to an
environment's observation layout and action scale (:meth:`LinearLaw.bind`), the
observation is the environment's and the action lies in [-1, 1].

Named laws (``design_law``):

- ``open-loop``: K = 0.
- ``lqr-full``: Q = 0, R = 1 (the paper's first design, Table 2).
- ``lqr-partial``: ``lqr-full`` with the displacement gains zeroed (Table 3).
- ``lqr-weighted``: full-state LQR with a weight on the first torsion mode's displacement
  only, chosen the way the paper chose it: sweep R with Q fixed and take the minimum of
  rms δ in von Kármán turbulence (Fig. 11), then sweep Q at that R and take its minimum
  (Fig. 12).  The gains depend on Q/R only, so both sweeps run along one ratio; they are
  kept as two sweeps to mirror the figures.
- ``lqr``: any user Q (N × N or scalar) and R.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from agents.controllers.interface import Controller, LinearizedController
from flutter_env._validate import FlutterInputError, check_positive
from flutter_env.aeroelastic import published
from flutter_env.analysis.discrete import zoh
from flutter_env.analysis.gust import VON_KARMAN_SCALE, GustSpec
from flutter_env.analysis.regulator import dlqr_gain, lqr_gain, mode_weight, partial_state
from flutter_env.analysis.spectral import default_band, rms_eq17
from flutter_env.envs.view import law_view
from flutter_env.evaluation.batch import as_slice

LAW_NAMES = ("open-loop", "lqr-full", "lqr-partial", "lqr-weighted", "lqr")


@dataclass(frozen=True, eq=False)
class LinearLaw(Controller):
    """δ = K X.  ``discrete``: 'continuous', 'zoh' (continuous gains held over ``dt``) or
    'dlqr' (designed on the sampled plant); ``eigenvalues`` are the closed loop's at the
    design condition (continuous, or discrete z-plane for a sampled law)."""

    linear_time_invariant = True
    state_feedback = True

    name: str
    gains: np.ndarray
    reads: tuple[int, ...]
    wing: str
    mach: float
    qbar: float
    qbar_ratio: float
    velocity: float
    density: float
    Q: np.ndarray
    R: float
    discrete: str = "continuous"
    dt: float | None = None
    eigenvalues: np.ndarray = field(default_factory=lambda: np.zeros(0))
    layout: tuple[int, ...] | None = None  # observation index of each plant state read (bound laws)
    action_scale: float = 1.0  # rad per unit action (bound laws)
    obs_unit: np.ndarray | None = None  # raw value of one unit of each observation entry (bound laws)
    n_modes: int = 0  # modes of the design model (0: n_states / 3, the paper's one-lag layout)

    @property
    def n_states(self) -> int:
        return int(self.gains.shape[1])

    @property
    def observation(self) -> str:
        """The observation mode that holds every state the law reads: ``full`` where it reads
        a displacement q or a lag state, else ``partial`` (q̇, q̈)."""
        n = self.n_modes or self.n_states // 3
        return "full" if any(i < n or i >= 3 * n for i in self.reads) else "partial"

    def linearize(self, obs_dim: int) -> LinearizedController:
        """Exact: D_c[layout[i]] = K_i / action_scale for every state read (unbound: D_c = K on
        the plant state).  The action's clip is inactive at trim."""
        if self.layout is None:
            return LinearizedController.static(self.gains[0])
        D = np.zeros(obs_dim)
        u = self._unit(obs_dim)
        for i in self.reads:
            D[self.layout[i]] += self.gains[0, i] / self.action_scale * u[self.layout[i]]
        return LinearizedController.static(D)

    @functools.cached_property
    def _gather(self) -> tuple:
        """(the states read, their observation entries) as slices where both are contiguous
        runs (views: no copy), else index arrays; for a bound law."""
        return as_slice(self.reads), as_slice([self.layout[i] for i in self.reads])

    def _unit(self, dim: int) -> np.ndarray:
        return np.ones(dim) if self.obs_unit is None else self.obs_unit

    def for_env(self, env) -> "LinearLaw":
        """Bound to an environment's observation layout and position limit (:meth:`bind`)."""
        view = law_view(env)
        return self.bind(list(view.layout), view.command_scale, view.obs_map.unit)

    def command(self, x: np.ndarray) -> np.ndarray:
        """δ (rad) for plant state(s) x of shape (N,) or (B, N)."""
        return np.asarray(x, dtype=float) @ self.gains[0]

    def bind(self, layout: Sequence[int | None], action_scale: float,
             obs_unit: np.ndarray | None = None) -> "LinearLaw":
        """A copy that reads an environment's observations: ``layout[i]`` is the position of
        plant state i in the observation (None where absent), ``action_scale`` the
        deflection (rad) of action 1."""
        need = [i for i in self.reads]
        missing = [i for i in need if layout[i] is None]
        if missing:
            raise FlutterInputError(
                f"law {self.name!r} reads plant states {missing} that the observation does not contain")
        return replace(self, layout=tuple(-1 if v is None else int(v) for v in layout),
                       action_scale=check_positive("action_scale", action_scale, "rad"),
                       obs_unit=None if obs_unit is None else np.asarray(obs_unit, dtype=float))

    def predict(self, observation: np.ndarray, state=None, episode_start=None, deterministic: bool = True):
        """stable-baselines3-style ``(action, state)``."""
        obs = np.asarray(observation, dtype=float)
        if self.layout is None:
            return self.command(obs), state
        single = obs.ndim == 1
        o = obs[None] if single else obs
        x = np.zeros((o.shape[0], self.n_states))
        reads, at = self._gather
        x[:, reads] = o[:, at] if self.obs_unit is None else o[:, at] * self.obs_unit[at]
        a = self.command(x) / self.action_scale
        a = np.minimum(np.maximum(a, -1.0, out=a), 1.0, out=a)[:, None].astype(np.float32)  # np.clip's values
        return (a[0] if single else a), state

    def as_dict(self) -> dict:
        return {"name": self.name, "gains": self.gains[0].tolist(), "reads": list(self.reads), "wing": self.wing,
                "mach": self.mach, "qbar_pa": self.qbar, "qbar_ratio": self.qbar_ratio,
                "velocity_m_s": self.velocity, "density_kg_m3": self.density, "R": self.R,
                "Q_diagonal": np.diag(self.Q).tolist(), "discrete": self.discrete, "dt_s": self.dt,
                "eigenvalues": [[float(e.real), float(e.imag)] for e in self.eigenvalues]}


def torsion_mode(model) -> int:
    """Index of the first torsion mode (by the structure's labels; the second mode if unlabelled)."""
    for i, lab in enumerate(model.structure.labels):
        if "torsion" in lab:
            return i
    return min(1, model.n_modes - 1)


def _gust(ss, model) -> tuple[GustSpec, float]:
    band = default_band(model.structure.natural_frequencies)
    return GustSpec("von_karman", ss.velocity, 1.0, VON_KARMAN_SCALE, band), band


def rms_of_weight(model, ss, Q_t: float, R: float, spectrum: str = "von_karman",
                  outputs: Sequence[str] = ("delta",)) -> tuple[float, ...]:
    """rms of ``outputs`` per unit gust for the full-state law with weight Q_t on the torsion
    displacement and control weight R (NaN where the law does not stabilise)."""
    gust, band = _gust(ss, model)
    if spectrum == "white":
        gust = GustSpec("white", ss.velocity, 1.0, band=band)
    K = lqr_gain(ss.A, ss.B, mode_weight(ss, torsion_mode(model), Q_t), R)
    if np.linalg.eigvals(ss.A + ss.B @ K).real.max() >= 0:
        return tuple(math.nan for _ in outputs)
    return rms_eq17(ss, K, list(outputs), gust, band).rms


def weight_sweeps(model, ss, Q_fixed: float = 1.0, R_grid: np.ndarray | None = None,
                  Q_grid: np.ndarray | None = None) -> dict:
    """Figs. 11 and 12: rms δ (rad per m/s) against R at Q = ``Q_fixed``, then against Q at
    the R of the von Kármán minimum (or R = 1 where there is none), for von Kármán and white
    noise.  Returns the grids, curves and minima (``None`` where the minimum sits at an end
    of the grid: no interior minimum)."""
    R_grid = np.geomspace(1e-4, 1e4, 33) if R_grid is None else np.asarray(R_grid, dtype=float)
    out: dict = {"Q_fixed": Q_fixed, "R_grid": R_grid.tolist()}
    for spec in ("von_karman", "white"):
        out[f"R_sweep_{spec}"] = [rms_of_weight(model, ss, Q_fixed, r, spec)[0] for r in R_grid]
    vk = np.array(out["R_sweep_von_karman"])
    i = int(np.nanargmin(vk))
    R_star = _refine(lambda lr: rms_of_weight(model, ss, Q_fixed, 10**lr)[0], np.log10(R_grid), i)
    out["R_min"] = R_star
    R_fixed = R_star if R_star is not None else 1.0
    Q_grid = np.geomspace(Q_fixed * 1e-4, Q_fixed * 1e6, 41) if Q_grid is None else np.asarray(Q_grid, dtype=float)
    out["R_fixed"] = R_fixed
    out["Q_grid"] = Q_grid.tolist()
    for spec in ("von_karman", "white"):
        out[f"Q_sweep_{spec}"] = [rms_of_weight(model, ss, q, R_fixed, spec)[0] for q in Q_grid]
    vq = np.array(out["Q_sweep_von_karman"])
    j = int(np.nanargmin(vq))
    Q_star = _refine(lambda lq: rms_of_weight(model, ss, 10**lq, R_fixed)[0], np.log10(Q_grid), j)
    out["Q_min"] = Q_star
    out["rms_delta_min"] = rms_of_weight(model, ss, Q_star, R_fixed)[0] if Q_star is not None else None
    w = np.array(out["R_sweep_white"])
    # monotone to 1e-4 relative: at large R the law tends to Q = 0 and the curve is flat
    out["white_R_monotone_decreasing"] = bool(np.all(np.diff(w) <= 1e-4 * w[1:]) and w[-1] < w[0])
    out["von_karman_R_minimum_interior"] = R_star is not None
    return out


def _refine(f, grid: np.ndarray, i: int) -> float | None:
    """Golden-section refinement of an interior grid minimum (None at the grid's ends)."""
    if i <= 0 or i >= grid.size - 1:
        return None
    from scipy.optimize import minimize_scalar

    res = minimize_scalar(f, bounds=(grid[i - 1], grid[i + 1]), method="bounded", options={"xatol": 1e-3})
    return float(10 ** res.x)


def design_law(name: str, model, qbar_ratio: float = published.DESIGN_MARGIN, *, qbar: float | None = None,
               Q: np.ndarray | float | None = None, R: float = 1.0, dt: float | None = None,
               discrete: str = "zoh") -> LinearLaw:
    """A named law designed on ``model`` at q̄ = ``qbar`` or ``qbar_ratio`` × open-loop flutter
    q̄.  With ``dt`` the law is sampled: ``discrete='zoh'`` (continuous gains, closed-loop
    eigenvalues of Φ + Γ K) or ``'dlqr'`` (discrete Riccati on the sampled plant)."""
    if name not in LAW_NAMES:
        raise FlutterInputError(f"unknown law {name!r}; valid: {', '.join(LAW_NAMES)}")
    qf = model.flutter().qbar
    q = check_positive("qbar", qbar, "Pa") if qbar is not None else check_positive("qbar_ratio", qbar_ratio) * qf
    ss = model.state_space(q)
    N = ss.n_states
    Qm = np.zeros((N, N))
    Rv = float(R)
    if name == "open-loop":
        K = np.zeros((1, N))
    elif name in ("lqr-full", "lqr-partial"):
        if Q is not None:
            raise FlutterInputError(f"{name} has Q = 0 by definition; use name='lqr' for a user Q")
    elif name == "lqr-weighted":
        sw = weight_sweeps(model, ss)
        Rv = sw["R_fixed"]
        Qt = sw["Q_min"] if sw["Q_min"] is not None else 1.0
        Qm = mode_weight(ss, torsion_mode(model), Qt)
    else:
        Qm = np.zeros((N, N)) if Q is None else np.asarray(Q, dtype=float) * (np.eye(N) if np.ndim(Q) == 0 else 1)
    kind = "continuous"
    if name != "open-loop":
        if dt is not None and discrete == "dlqr":
            Phi, Gam = zoh(ss.A, ss.B, dt)
            K = dlqr_gain(Phi, Gam, Qm, Rv, dt)
        else:
            K = lqr_gain(ss.A, ss.B, Qm, Rv)
        if name == "lqr-partial":
            K = partial_state(K, ss)
    if dt is not None:
        if discrete not in ("zoh", "dlqr"):
            raise FlutterInputError(f"discrete must be 'zoh' or 'dlqr', got {discrete!r}")
        Phi, Gam = zoh(ss.A, ss.B, dt)
        eig = np.linalg.eigvals(Phi + Gam @ K)
        kind = discrete
    else:
        eig = np.linalg.eigvals(ss.A + ss.B @ K)
    reads = tuple(int(i) for i in np.flatnonzero(np.abs(K[0]) > 0))
    return LinearLaw(name=name, gains=K, reads=reads, wing=model.wing, mach=model.mach, qbar=q, n_modes=ss.n,
                     qbar_ratio=q / qf, velocity=ss.velocity, density=ss.density, Q=Qm, R=Rv, discrete=kind,
                     dt=None if dt is None else float(dt), eigenvalues=eig)
