"""H∞ output feedback from the accelerometers (``hinf-sensors``).

The law reads the ``sensors`` observation o = [y, δ, δ̇] and is designed in discrete time at
the environment's step on the environment's own sampled model at the design point
(:func:`flutter_env.envs.dynamics.sample_condition`: the wing, its von Kármán gust filter at
σ_w = 1 m/s, and the actuator's small-signal form), on the state ξ = [z, δ, δ_prev]
(z = [X, gust filter]):

    ξ_{k+1} = A ξ_k + B_w w_k + B_u u_k,       u_k: the commanded deflection (rad)
    e_k     = C_e ξ_k + D_eu u_k,              the performance outputs
    o_k     = C_o ξ_k + D_ow w_k,              the measurements

with the exogenous input w = [gust white noise, measurement noise] and

    e = [ y_i / y_ref,i  (each accelerometer over its reference rms),
          ρ u / δ_ref,
          ρ_r (u - δ_k) / (dt δ̇_ref) ]         (the commanded rate, limited actuator)

(references: each entry's stationary rms per m/s of gust under ``lqr-partial``,
:func:`flutter_env.envs.dynamics.observation_scale`), measurement noise σ_n = max(sensor
noise, 0.05 m/s²) on the accelerometers and 10⁻³ of the reference on δ and δ̇ (the
measurement matrix D_ow must have full row rank).  The controller

    x_{k+1} = A_k x_k + B_k o_k,    u_k = C_k x_k + D_k o_k

is the central suboptimal H∞ controller of SLICOT's SB10DD (through ``slycot``) for
γ = ``gamma_factor`` × γ_min, where γ_min, the smallest γ whose controller exists and
stabilises the sampled loop, is found by bisection; the design is done on a diagonally
balanced state (``scipy.linalg.matrix_balance``) because the raw states span 10⁻⁴ (q) to
10³ (q̈).  Weights (ρ, ρ_r, γ factor) per Mach number (:data:`WEIGHTS`): chosen on validation records
by ``flutter-bench design-choice`` over {4, 8, 16} × {1, 2, 3} × {1.5, 3, 5} (the
record and the earlier choice in ``docs/decisions.md``).

The law is linear and time invariant: its closed-loop flutter q̄ is the sampled loop's with
the controller fixed, as for the LQG law.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from agents.controllers.interface import LinearizedController, lti_linearization, lti_predict
from agents.controllers.observer import SensorsLaw, sensors_design_condition
from flutter_env._validate import FlutterInputError, check_positive
from flutter_env.envs.observation import observation_on_loop, observation_scale
from flutter_env.envs.view import law_view

#: (ρ, ρ_r, γ factor) per Mach number, chosen on the validation records
#: (``flutter-bench design-choice``, ``results/design_choice.json``)
WEIGHTS = {0.7: {"rho": 8.0, "rho_rate": 3.0, "gamma_factor": 5.0},
           0.9: {"rho": 4.0, "rho_rate": 1.0, "gamma_factor": 5.0}}
RHO, RHO_RATE, GAMMA_FACTOR = (WEIGHTS[0.9][k] for k in ("rho", "rho_rate", "gamma_factor"))


def weights_of(mach: float) -> dict:
    """The chosen weights at the nearest tabulated Mach number."""
    return dict(WEIGHTS[min(WEIGHTS, key=lambda m: abs(m - mach))])
#: the accelerometer noise the design assumes at least (m/s²): the evaluation's realistic 0.05
#: (flutter_env.config.REALISTIC_SENSOR_NOISE); designing for less makes the law lean on the
#: accelerometers' high frequencies and saturate the actuator (measured: designed for
#: 0.01 m/s², 0 of 20 episodes survive at Mach 0.9 without noise)
DESIGN_NOISE = 0.05
DELTA_NOISE = 1e-3  # of the reference rms, on the measured δ and δ̇


def _require_slycot():
    try:
        import slycot
    except ImportError:
        raise FlutterInputError("hinf-sensors needs slycot (SLICOT's SB10DD): pip install slycot") from None
    return slycot


def generalized_plant(view, cond, reference: np.ndarray, sensor_noise: float, rho: float, rho_rate: float) -> dict:
    """The matrices of the module docstring on ξ = [z, δ, δ_prev] for the environment view
    ``view`` at the sampled condition ``cond``."""

    N = cond.Phi.shape[0]
    S_d, S_u, R_d, R_u, A_d, A_u = view.actuator.small_signal()
    G, Gr = cond.Gamma[:N], cond.Gamma_r[:N]
    n = N + 2
    A = np.zeros((n, n))
    A[:N, :N] = cond.Phi
    A[:N, N] = G * S_d + Gr * R_d
    A[N, N] = A_d
    A[N + 1, N] = 1.0
    Bu = np.zeros((n, 1))
    Bu[:N, 0] = G * S_u + Gr * R_u
    Bu[N, 0] = A_u
    Co = observation_on_loop(view.obs_map, view.dt, N) * view.obs_map.unit[:, None]  # raw units
    ny = Co.shape[0]
    ns = ny - 2
    nw = cond.L.shape[1]
    Bw = np.zeros((n, nw + ny))
    Bw[:N, :nw] = cond.L
    sig = np.r_[np.full(ns, sensor_noise), DELTA_NOISE * reference[ns:ns + 2]]
    Dow = np.zeros((ny, nw + ny))
    Dow[:, nw:] = np.diag(sig)
    rate = np.zeros((1, n))
    rate[0, N] = -rho_rate / (view.dt * reference[ns + 1])
    Ce = np.vstack([Co[:ns] / reference[:ns, None], np.zeros((1, n)), rate])
    Deu = np.zeros((ns + 2, 1))
    Deu[ns, 0] = rho / reference[ns]
    Deu[ns + 1, 0] = rho_rate / (view.dt * reference[ns + 1])
    return {"A": A, "Bw": Bw, "Bu": Bu, "Ce": Ce, "Deu": Deu, "Co": Co, "Dow": Dow}


def synthesize(P: dict, gamma_factor: float = GAMMA_FACTOR, iterations: int = 25) -> dict:
    """γ_min by bisection and the SB10DD controller at ``gamma_factor`` × γ_min (module
    docstring), in the plant's own (unbalanced) coordinates of o and u."""
    import scipy.linalg

    slycot = _require_slycot()
    A, Bw, Bu, Ce, Deu, Co, Dow = (P[k] for k in ("A", "Bw", "Bu", "Ce", "Deu", "Co", "Dow"))
    n, nw, ny, ne = A.shape[0], Bw.shape[1], Co.shape[0], Ce.shape[0]
    B = np.hstack([Bw, Bu])
    C = np.vstack([Ce, Co])
    D = np.block([[np.zeros((ne, nw)), Deu], [Dow, np.zeros((ny, 1))]])
    k = n + max(B.shape[1], C.shape[0])
    M = np.zeros((k, k))
    M[:n, :n], M[:n, n:n + B.shape[1]], M[n:n + C.shape[0], :n] = A, B, C
    _, (s, _) = scipy.linalg.matrix_balance(M, permute=False, separate=True)
    T = s[:n] / s[n:].mean()
    Ab, Bb, Cb = A / T[:, None] * T[None, :], B / T[:, None], C * T[None, :]
    Cob = Cb[ne:]

    def attempt(g: float):
        try:
            Ak, Bk, Ck, Dk = slycot.sb10dd(n, nw + 1, ne + ny, 1, ny, g, Ab, Bb, Cb, D)[1:5]
        except Exception:  # noqa: BLE001 - SLICOT's "not admissible" and numerical failures alike
            return None
        loop = np.block([[Ab + Bb[:, -1:] @ Dk @ Cob, Bb[:, -1:] @ Ck], [Bk @ Cob, Ak]])
        return (Ak, Bk, Ck, Dk) if np.abs(np.linalg.eigvals(loop)).max() < 1.0 else None

    lo, hi = 0.0, 1.0
    while attempt(hi) is None:
        lo, hi = hi, 2.0 * hi
        if hi > 1e8:
            raise FlutterInputError("hinf-sensors: no stabilising H∞ controller up to γ = 1e8 for these weights")
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if attempt(mid) is None:
            lo = mid
        else:
            hi = mid
    gamma = check_positive("gamma_factor", gamma_factor) * hi
    K = attempt(gamma)
    if K is None:
        raise FlutterInputError(f"hinf-sensors: the controller at gamma_factor = {gamma_factor:g} x γ_min "
                                f"({gamma:.4g}) does not stabilise the sampled loop; use a factor >= 1")
    Ak, Bk, Ck, Dk = K
    return {"A": Ak, "B": Bk, "C": Ck, "D": Dk, "gamma_min": hi, "gamma": gamma}


@dataclass(frozen=True, eq=False)
class HinfLaw(SensorsLaw):
    """H∞ law of the module docstring.  Unbound it holds the design condition and weights;
    :meth:`for_env` designs the controller on an environment."""

    name: str
    mach: float
    qbar: float
    qbar_ratio: float
    rho: float = RHO
    rho_rate: float = RHO_RATE
    gamma_factor: float = GAMMA_FACTOR
    # bound:
    Ak: np.ndarray | None = None
    Bk: np.ndarray | None = None
    Ck: np.ndarray | None = None
    Dk: np.ndarray | None = None
    gamma_min: float = float("nan")
    gamma: float = float("nan")
    action_scale: float = 1.0
    obs_unit: np.ndarray | None = None
    sensor_noise: float = 0.0

    @property
    def bound(self) -> bool:
        return self.Ak is not None

    @property
    def n_states(self) -> int:
        return 0 if self.Ak is None else self.Ak.shape[0]

    def plant(self, env) -> dict:
        """The generalized plant of the module docstring on the environment ``env`` (a view or
        an environment with one) at the design point."""

        view, cond = sensors_design_condition(self.name, env, self.mach, self.qbar)
        if isinstance(self.gamma_factor, bool) or not float(self.gamma_factor) >= 1.0:
            raise FlutterInputError(f"gamma_factor must be >= 1 (a multiple of γ_min), got {self.gamma_factor!r}")
        ref = observation_scale(view.obs_map, view.wing, view.model(self.mach), self.qbar_ratio)
        noise = max(view.config.nominal_sensor_noise, DESIGN_NOISE)
        return generalized_plant(view, cond, ref, noise, check_positive("rho", self.rho),
                                 check_positive("rho_rate", self.rho_rate))

    def for_env(self, env) -> "HinfLaw":
        """Design the controller on the environment ``env`` (a view or an environment with one)."""
        _require_slycot()
        view = law_view(env)
        K = synthesize(self.plant(view), self.gamma_factor)
        return replace(self, Ak=K["A"], Bk=K["B"], Ck=K["C"], Dk=K["D"], gamma_min=K["gamma_min"],
                       gamma=K["gamma"], action_scale=view.command_scale, obs_unit=view.obs_map.unit.copy(),
                       sensor_noise=view.config.nominal_sensor_noise)

    def initial_state(self, n: int) -> np.ndarray:
        return np.zeros((n, self.n_states))

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """stable-baselines3-style ``(action, state)``; ``state`` holds the controller's x per
        row and is reset where ``episode_start`` is set."""
        self._require_bound()
        return lti_predict(self.Ak, self.Bk, self.Ck, self.Dk, self.obs_unit, self.action_scale, observation, state,
                           episode_start)

    def linearize(self, obs_dim: int) -> LinearizedController:
        """Exact (A_c, B_c, C_c, D_c) on the action and the observation as the environment gives it."""
        self._require_bound()
        if obs_dim != self.Bk.shape[1]:
            raise FlutterInputError(f"{self.name}: obs_dim must be {self.Bk.shape[1]}, got {obs_dim}")
        return lti_linearization(self.Ak, self.Bk, self.Ck, self.Dk, self.obs_unit, self.action_scale)

    def as_dict(self) -> dict:
        out = {"name": self.name, "mach": self.mach, "qbar_pa": self.qbar, "rho": self.rho,
               "rho_rate": self.rho_rate, "gamma_factor": self.gamma_factor}
        if self.bound:
            out.update({"gamma_min": self.gamma_min, "gamma": self.gamma, "controller_states": self.n_states,
                        "sensor_noise_m_s2": self.sensor_noise})
        return out


def design_hinf(model, qbar_ratio: float, name: str = "hinf-sensors", **weights) -> HinfLaw:
    """The unbound H∞ law at ``qbar_ratio`` × the open-loop flutter q̄ (``weights``: rho,
    rho_rate, gamma_factor)."""
    r = check_positive("qbar_ratio", qbar_ratio)
    return HinfLaw(name=name, mach=model.mach, qbar=r * model.flutter().qbar, qbar_ratio=r,
                   **{**weights_of(model.mach), **weights})
