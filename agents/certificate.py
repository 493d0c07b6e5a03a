"""Local stability certificate of any policy on the sampled wing.

The policy's own linearisation at the trim point (o = 0,
:meth:`agents.controllers.interface.Controller.linearize`) is
x_c' = A_c x_c + B_c o, a = C_c x_c + D_c o, with D_c = J = ∂a/∂o (autograd through the
frozen normalisation for learned policies; exact for linear laws).  With the position limit
δ_max the command is u = δ_max a, and the observation is o = [C_o X, δ_k, (δ_k - δ_{k-1})/dt],
so that the static part reads

    u_k = g_x X_k + g_d δ_k + g_p δ_{k-1} (+ δ_max C_c x_c),
    g_x = δ_max J_x C_o,  g_d = δ_max (J_δ + J_δ̇/dt),  g_p = -δ_max J_δ̇/dt.

The small-signal loop (no limit active) on [X, δ, δ_prev, x_c] is closed with the
environment's own actuator (:func:`flutter_env.envs.dynamics.loop_matrix`): for the ideal
actuator X_{k+1} = Φ X_k + Γ u_k, for the limited one (δ_{k+1} = δ_k + α (u_k - δ_k),
α = 1 - e^{-dt/τ} or 1 without lag; δ ramps over the step) X_{k+1} = Φ X_k + Γ δ_k +
Γ_r (δ_{k+1} - δ_k).  Its eigenvalues μ give ``closed_loop_max_abs_eig`` (discrete) and
``closed_loop_max_real`` = ln max|μ| / dt (the equivalent continuous one); the flutter mode
is found among s = ln μ / dt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.controllers.interface import LinearizedController, finite_difference_jacobian
from flutter_env.analysis.regulator import damping_ratio, flutter_mode
from flutter_env.envs.dynamics import loop_matrix
from flutter_env.envs.observation import observation_on_loop
from flutter_env.evaluation.runs import bisect_boundary

__all__ = ["Certificate", "certify", "finite_difference_jacobian", "linearize", "linearized_boundary",
           "linearized_rms", "observation_jacobian"]


def observation_jacobian(policy, obs0: np.ndarray, fd_step: np.ndarray | None = None) -> np.ndarray:
    """∂a/∂o at ``obs0`` (length n): autograd through ``policy.mean_action`` when it has one,
    else central differences of ``policy.predict`` with steps ``fd_step``."""
    o = np.asarray(obs0, dtype=np.float64)
    if hasattr(policy, "mean_action"):
        import torch

        x = torch.as_tensor(o[None, :], dtype=torch.float32).requires_grad_(True)
        a = policy.mean_action(x)[0, 0]
        (g,) = torch.autograd.grad(a, x)
        return g[0].detach().numpy().astype(np.float64)
    return finite_difference_jacobian(lambda ob: float(np.asarray(policy.predict(ob)[0]).ravel()[0]), o, fd_step)


def linearize(policy, obs_dim: int) -> LinearizedController:
    """The policy's own :meth:`~agents.controllers.interface.Controller.linearize`, or, for a bare
    object with ``mean_action`` or ``predict``, its static Jacobian at o = 0."""
    if hasattr(policy, "linearize"):
        return policy.linearize(obs_dim)
    return LinearizedController.static(observation_jacobian(policy, np.zeros(obs_dim)))


@dataclass(frozen=True)
class Certificate:
    """The linearised loop of a policy at one condition (module docstring)."""

    gains_plant: np.ndarray  # g_x, rad per unit of each plant state [q, q̇, q̈]
    gain_delta: float  # g_d
    gain_delta_prev: float  # g_p
    eigenvalues: np.ndarray  # discrete μ
    max_abs_eig: float
    max_real: float  # ln max|μ| / dt
    flutter_mode_damping: float
    flutter_mode_eigenvalue: complex
    controller: LinearizedController | None = None

    @property
    def stable(self) -> bool:
        return self.max_abs_eig < 1.0

    def as_dict(self) -> dict:
        return {"closed_loop_max_abs_eig": self.max_abs_eig, "closed_loop_max_real": self.max_real,
                "flutter_mode_damping": self.flutter_mode_damping,
                "flutter_mode_eigenvalue": [self.flutter_mode_eigenvalue.real, self.flutter_mode_eigenvalue.imag],
                "effective_gains_plant": self.gains_plant.tolist(),
                "effective_gain_delta": self.gain_delta, "effective_gain_delta_prev": self.gain_delta_prev,
                "closed_loop_eigenvalues_discrete": [[float(m.real), float(m.imag)] for m in self.eigenvalues]}


def gains_from_jacobian(core, J: np.ndarray) -> tuple[np.ndarray, float, float]:
    """(g_x, g_d, g_p) from ∂a/∂o (module docstring)."""
    J = np.asarray(J, dtype=float) / core.obs_map.unit  # ∂a/∂(raw observation)
    k = J.size - 2
    dm = core.command_scale
    Jx, Jd, Jr = J[:k], J[k], J[k + 1]
    gx = dm * (Jx @ core.obs_map.C)
    return gx, dm * (Jd + Jr / core.dt), -dm * Jr / core.dt


def _dynamic_part(core, lin: LinearizedController, N: int):
    """(A_c, B_c O, δ_max C_c) of a controller with states, or None for a static one."""
    if lin.n_states == 0:
        return None
    O = observation_on_loop(core.obs_map, core.dt, N)
    return lin.A, lin.B @ O, core.command_scale * lin.C


def closed_loop(core, cond, lin: LinearizedController, with_gust: bool = False) -> np.ndarray:
    """The small-signal sampled loop of the environment's actuator and a linearised controller,
    on [X, δ, δ_prev, x_c] (``with_gust``: X followed by the gust filter's states)."""
    N = core.nz if with_gust else core.n_plant
    gx, gd, gp = gains_from_jacobian(core, lin.D[0])
    return loop_matrix(cond, core.actuator, gx, gd, gp, N, _dynamic_part(core, lin, N))


def certify(policy, core, cond=None, J: np.ndarray | None = None,
            lin: LinearizedController | None = None) -> Certificate:
    """Linearise ``policy`` on ``core`` at its condition ``cond`` (default copy 0's); ``J`` or
    ``lin`` reuse a linearisation already taken."""
    cond = core.cond[0] if cond is None else cond
    if lin is None:
        lin = LinearizedController.static(J) if J is not None else linearize(policy, core.obs_dim)
    gx, gd, gp = gains_from_jacobian(core, lin.D[0])
    mu = np.linalg.eigvals(closed_loop(core, cond, lin))
    mx = float(np.abs(mu).max())
    nonzero = mu[np.abs(mu) > 1e-300]  # the δ_prev state can add μ = 0 (s = -inf)
    s = np.log(nonzero.astype(complex)) / core.dt
    ol = cond.open_loop_eigenvalues
    try:
        _, fm = flutter_mode(ol, s)
    except ValueError:
        fm = complex(s[np.argmax(s.real)])
    return Certificate(gains_plant=gx, gain_delta=float(gd), gain_delta_prev=float(gp), eigenvalues=mu,
                       max_abs_eig=mx, max_real=math.log(mx) / core.dt if mx > 0 else -math.inf,
                       flutter_mode_damping=damping_ratio(fm), flutter_mode_eigenvalue=fm, controller=lin)


def linearized_rms(core, cond, cert: Certificate) -> dict:
    """Stationary rms δ and δ̇ (deg, deg/s per m/s of gust) of the linearised sampled loop in
    the environment's gust (filter states and exact noise included): P = M P Mᵀ + Q_d,
    δ̇ = (δ_k - δ_{k-1})/dt as the environment reports it."""
    import scipy.linalg

    if not cert.stable:
        return {"lin_rms_delta_deg_per_mps": None, "lin_rms_delta_rate_deg_s_per_mps": None}
    M = closed_loop(core, cond, cert.controller, with_gust=True)
    nz = core.nz
    Q = np.zeros_like(M)
    Q[:nz, :nz] = cond.L @ cond.L.T
    sigma = cond.gust_intensity
    if core.gust == "white":
        Q[:nz, :nz] += sigma**2 * np.outer(cond.Gamma_w, cond.Gamma_w)
    P = scipy.linalg.solve_discrete_lyapunov(M, Q)
    sig = sigma if sigma > 0 else 1.0
    vd = P[nz, nz]
    vr = (P[nz, nz] - 2 * P[nz, nz + 1] + P[nz + 1, nz + 1]) / core.dt**2
    return {"lin_rms_delta_deg_per_mps": math.degrees(math.sqrt(max(vd, 0.0))) / sig,
            "lin_rms_delta_rate_deg_s_per_mps": math.degrees(math.sqrt(max(vr, 0.0))) / sig}


def linearized_boundary(policy, core, mach: float, lo: float = 1.0, hi: float = 5.0, tol: float = 0.01) -> dict:
    """Largest q̄ ratio (bisection) at which the linearised loop is stable, gains fixed."""
    lin = linearize(policy, core.obs_dim)
    return bisect_boundary(lambda r: certify(policy, core, core.condition(mach, r), lin=lin).stable, lo, hi, tol,
                           "linearised stability")
