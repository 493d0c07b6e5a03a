"""Local stability certificate of a (learned or linear) policy on the sampled wing.

Linearise the policy at the trim point (zero observation): a ≈ a(0) + J o with
J = ∂a/∂o by autograd through the frozen normalisation (finite differences for policies
without a torch path).  With the position limit δ_max, the command is u = δ_max a.  The
observation is o = [C_o X, δ_k, (δ_k - δ_{k-1})/dt], so that

    u_k = g_x X_k + g_d δ_k + g_p δ_{k-1},
    g_x = δ_max J_x C_o,  g_d = δ_max (J_δ + J_δ̇/dt),  g_p = -δ_max J_δ̇/dt.

The small-signal loop (no limit active) on s = [X, δ, δ_prev] is, for the ideal actuator
(δ_{k+1} = u_k held over the step) X_{k+1} = Φ X_k + Γ u_k, and for the limited actuator
(δ_{k+1} = δ_k + α (u_k - δ_k), α = 1 - e^{-dt/τ} or 1 without lag; δ ramps over the step)
X_{k+1} = Φ X_k + Γ δ_k + Γ_r (δ_{k+1} - δ_k).  Its eigenvalues μ give
``closed_loop_max_abs_eig`` (discrete) and ``closed_loop_max_real`` = ln max|μ| / dt
(the equivalent continuous one); the flutter mode is found among s = ln μ / dt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flutter_env.lqr import damping_ratio, flutter_mode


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


def finite_difference_jacobian(f, o: np.ndarray, step: np.ndarray | None = None) -> np.ndarray:
    """Central differences of a scalar function of the observation."""
    h = np.maximum(np.abs(o), 1.0) * 1e-4 if step is None else np.asarray(step, dtype=np.float64)
    J = np.zeros(o.size)
    for i in range(o.size):
        e = np.zeros(o.size)
        e[i] = h[i]
        J[i] = (f((o + e).astype(np.float32)) - f((o - e).astype(np.float32))) / (2 * h[i])
    return J


def observation_matrix(core) -> np.ndarray:
    """C_o with o[:k] = C_o X (the observation's plant part)."""
    n = core.n_plant // 3
    N = core.n_plant
    if core.observation == "full":
        return np.eye(N)
    if core.observation == "partial":
        return np.eye(N)[n:]
    C = np.zeros((core.sensor_rows.shape[0], N))
    C[:, 2 * n:] = core.sensor_rows
    return C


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
    k = J.size - 2
    dm = core.position_limit
    Jx, Jd, Jr = J[:k], J[k], J[k + 1]
    gx = dm * (Jx @ observation_matrix(core))
    return gx, dm * (Jd + Jr / core.dt), -dm * Jr / core.dt


def loop_matrix(core, cond, gx: np.ndarray, gd: float, gp: float, with_gust: bool = False) -> np.ndarray:
    """The small-signal sampled loop on [X, δ, δ_prev] (module docstring); ``with_gust``: on
    [X, x_f, δ, δ_prev], the gust filter's states included."""
    N = core.nz if with_gust else core.n_plant
    gx = np.concatenate([gx, np.zeros(N - gx.size)])
    Phi = cond.Phi[:N, :N]
    G = cond.Gamma[:N, None]
    Gr = cond.Gamma_r[:N, None]
    M = np.zeros((N + 2, N + 2))
    g = np.concatenate([gx, [gd, gp]])[None, :]
    if core.actuator == "ideal":
        M[:N, :N] = Phi
        M[:N] += G @ g
        M[N] = g[0]
    else:
        alpha = 1.0 if core.lag <= 0 else 1.0 - math.exp(-core.dt / core.lag)
        M[:N, :N] = Phi + alpha * Gr @ gx[None, :]
        M[:N, N] = (G + alpha * Gr * (gd - 1.0))[:, 0]
        M[:N, N + 1] = (alpha * Gr * gp)[:, 0]
        M[N] = alpha * g[0]
        M[N, N] += 1.0 - alpha
    M[N + 1, N] = 1.0
    return M


def certify(policy, core, cond=None, J: np.ndarray | None = None) -> Certificate:
    """Linearise ``policy`` on ``core`` at its condition ``cond`` (default copy 0's)."""
    cond = core.cond[0] if cond is None else cond
    if J is None:
        J = observation_jacobian(policy, np.zeros(core.obs_dim))
    gx, gd, gp = gains_from_jacobian(core, J)
    mu = np.linalg.eigvals(loop_matrix(core, cond, gx, gd, gp))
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
                       flutter_mode_damping=damping_ratio(fm), flutter_mode_eigenvalue=fm)


def linearized_rms(core, cond, cert: Certificate) -> dict:
    """Stationary rms δ and δ̇ (deg, deg/s per m/s of gust) of the linearised sampled loop in
    the environment's gust (filter states and exact noise included): P = M P Mᵀ + Q_d,
    δ̇ = (δ_k - δ_{k-1})/dt as the environment reports it."""
    import scipy.linalg

    if not cert.stable:
        return {"lin_rms_delta_deg_per_mps": None, "lin_rms_delta_rate_deg_s_per_mps": None}
    M = loop_matrix(core, cond, cert.gains_plant, cert.gain_delta, cert.gain_delta_prev, with_gust=True)
    nz = core.nz
    Q = np.zeros_like(M)
    Q[:nz, :nz] = cond.L @ cond.L.T
    if core.gust == "white":
        Q[:nz, :nz] += core.sigma**2 * np.outer(cond.Gamma_w, cond.Gamma_w)
    P = scipy.linalg.solve_discrete_lyapunov(M, Q)
    sig = core.sigma if core.sigma > 0 else 1.0
    vd = P[nz, nz]
    vr = (P[nz, nz] - 2 * P[nz, nz + 1] + P[nz + 1, nz + 1]) / core.dt**2
    return {"lin_rms_delta_deg_per_mps": math.degrees(math.sqrt(max(vd, 0.0))) / sig,
            "lin_rms_delta_rate_deg_s_per_mps": math.degrees(math.sqrt(max(vr, 0.0))) / sig}


def bisect_boundary(ok, lo: float, hi: float, tol: float, what: str) -> dict:
    """Largest q̄ ratio in [lo, hi] at which ``ok(ratio)`` holds (it holds below, fails above),
    by bisection to ``tol``; ``found`` False where it fails at ``lo`` or holds at ``hi``."""
    if not ok(lo):
        return {"qbar_ratio": None, "found": False, "note": f"{what} fails at the lower end {lo:g}"}
    if ok(hi):
        return {"qbar_ratio": hi, "found": False, "note": f"{what} holds up to the search ceiling {hi:g}"}
    a, b = lo, hi
    while b - a > tol:
        m = 0.5 * (a + b)
        a, b = (m, b) if ok(m) else (a, m)
    return {"qbar_ratio": 0.5 * (a + b), "found": True}


def linearized_boundary(policy, core, mach: float, lo: float = 1.0, hi: float = 5.0, tol: float = 0.01) -> dict:
    """Largest q̄ ratio (bisection) at which the linearised loop is stable, gains fixed."""
    J = observation_jacobian(policy, np.zeros(core.obs_dim))
    return bisect_boundary(lambda r: certify(policy, core, core.condition(mach, r), J).stable, lo, hi, tol,
                           "linearised stability")


def empirical_boundary(policy_for, env_kwargs: dict, episodes: int = 8, duration: float = 10.0, seed: int = 20_000,
                       lo: float = 1.0, hi: float = 3.0, tol: float = 0.02) -> dict:
    """Largest q̄ ratio with 100 % survival over the evaluation seeds, by bisection."""
    from benchmarks.metrics import run_episodes

    def survives(r: float) -> bool:
        res = run_episodes(policy_for, {**env_kwargs, "qbar_ratio": r}, episodes, duration, seed)
        return res["survival_rate"] == 1.0

    return {**bisect_boundary(survives, lo, hi, tol, "100 % survival"), "episodes": episodes, "duration_s": duration}
