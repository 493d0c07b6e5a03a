"""Output feedback from the accelerometers: a steady-state Kalman filter with LQR gains (LQG).

The law reads the ``sensors`` observation o = [y, δ, δ̇] (y: the vertical accelerations at
the sensor points, m/s², each with white noise of rms σ_n; δ, δ̇ the surface's measured
deflection and rate) and designs, at the environment's own step dt, on the environment's
own sampled model of the wing and its von Kármán gust filter (σ_w = 1 m/s) at the design
point (:func:`flutter_env.envs.dynamics.sample_condition`):

    z_{k+1} = Φ z_k + Γ s_k + Γ_r r_k + v_k,   v_k ~ N(0, Q_d),   y_k = C z_k + n_k,  n_k ~ N(0, R)

with z = [X, gust filter], s_k the deflection at the start of the step and r_k its ramp
over it (ideal actuator: s_k = δ_{k+1}, r_k = 0; limited: s_k = δ_k, r_k = δ_{k+1} - δ_k,
both read from the measured δ), Q_d the exact sampled gust covariance (Van Loan) and
R = max(σ_n, σ_floor)² I.  The a-priori covariance P solves the discrete Riccati equation
P = Φ P Φᵀ - Φ P Cᵀ (C P Cᵀ + R)⁻¹ C P Φᵀ + Q_d (``scipy.linalg.solve_discrete_are``);
the filter in its current-estimate form is

    ẑ⁻_k = Φ ẑ_{k-1} + Γ s_{k-1} + Γ_r r_{k-1},   ẑ_k = ẑ⁻_k + M (y_k - C ẑ⁻_k),   M = P Cᵀ (C P Cᵀ + R)⁻¹,

and the command δ_cmd = K ẑ_k with K the ``lqr-partial`` gains (the paper's Table 3 law) on X and
zero on the gust states.  By the separation principle the loop's eigenvalues (ideal
actuator) are those of Φ + Γ K and of the estimator error (I - M C) Φ.

``sigma_floor`` (0.01 m/s², about 1 milli-g) keeps R positive where the environment has no
sensor noise: the filter then trusts the sensors almost fully without becoming singular.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from agents.controllers.h2_gains import h2_gains
from agents.controllers.interface import Controller, LinearizedController, fresh_rows
from agents.controllers.linear import design_law
from flutter_env._validate import FlutterInputError, check_positive
from flutter_env.envs.dynamics import sample_condition
from flutter_env.envs.observation import observation_scale
from flutter_env.envs.view import law_view

SIGMA_FLOOR = 0.01  # m/s²
#: of each entry's reference rms: the partial state's (exact) q̇, q̈ in R.  Measured on newsom at
#: Mach 0.9 (h2-gust, the loop's max |μ| with the design fixed, 1.0-2.0 × q̄_F): 10⁻³ leaves an
#: estimator mode at |μ| = 1 - 4e-7 and the loop unstable off the design point (1.003 at 1.0 ×,
#: 1.24 at 2.0 ×); 10⁻² to 1 keep it stable over the whole range
PARTIAL_NOISE = 0.05


class SensorsLaw(Controller):
    """Base of the linear time-invariant laws on the ``sensors`` observation that are designed
    on an environment (:meth:`for_env`) before they act; subclasses define ``bound``."""

    observation = "sensors"
    #: a linear time-invariant law: its closed-loop flutter q̄ is the sampled loop's (controller fixed)
    linear_time_invariant = True

    def _require_bound(self) -> None:
        if not self.bound:
            raise FlutterInputError(f"law {self.name!r} must be bound to an environment first (for_env)")


def sensors_design_condition(name: str, env, mach: float, qbar: float, observation: str = "sensors"):
    """(view, condition) for a law on the ``observation`` (default ``sensors``) designed on the
    environment ``env`` (a view or an environment with one): its own sampled wing + von Kármán
    gust filter (σ_w = 1 m/s) + actuator at (Mach, q̄ in Pa), padded to the environment's state
    size."""

    view = law_view(env)
    if view.obs_map.mode != observation:
        raise FlutterInputError(f"law {name!r} reads the {observation!r} observation, "
                                f"the environment gives {view.obs_map.mode!r}")
    cfg = view.config.replace(gust="von_karman", gust_intensity=1.0, qbar=float(qbar))
    return view, sample_condition(view.model(mach), cfg, mach, float(qbar), pad_to=view.nz)


@dataclass(frozen=True, eq=False)
class KalmanLaw(SensorsLaw):
    """LQG law of the module docstring.  Unbound it holds the state-feedback gains and the
    design condition; :meth:`for_env` designs the filter on an environment."""

    name: str
    gains: np.ndarray  # (1, 3n) on X, rad per unit state
    mach: float
    qbar: float
    sigma_floor: float = SIGMA_FLOOR
    observation: str = "sensors"
    #: None: the ``gains`` on X (zero on the gust); a number ρ (s²): the H2 gains on [z, δ]
    #: (:mod:`agents.controllers.h2`) designed on the environment's model
    rate_weight: float | None = None
    #: the accelerometer noise the filter assumes (m/s²); None: the environment's nominal
    design_noise: float | None = None
    # bound:
    Phi: np.ndarray | None = None
    Gamma: np.ndarray | None = None
    Gamma_r: np.ndarray | None = None
    C: np.ndarray | None = None
    M: np.ndarray | None = None
    K: np.ndarray | None = None  # (nz,) gains on z
    delta_gain: float = 0.0  # gain on the measured δ (H2 laws)
    ramp: bool = True
    action_scale: float = 1.0
    n_sensors: int = 0
    sensor_noise: float = 0.0
    obs_unit: np.ndarray | None = None  # raw value of one unit of each observation entry
    P: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    @property
    def bound(self) -> bool:
        return self.M is not None

    @property
    def n_states(self) -> int:
        """Controller states: ẑ and the previous measured δ."""
        return 0 if self.Phi is None else self.Phi.shape[0] + 1

    def for_env(self, env) -> "KalmanLaw":
        """Design the filter on the environment ``env`` (a view or an environment with one)."""
        import scipy.linalg

        view, cond = sensors_design_condition(self.name, env, self.mach, self.qbar, self.observation)
        nz = cond.Phi.shape[0]
        N = view.n_plant
        ns = view.obs_map.C.shape[0]
        C = np.zeros((ns, nz))
        C[:, :N] = view.obs_map.C
        Qd = cond.L @ cond.L.T
        R = self._measurement_covariance(view)
        try:
            P = scipy.linalg.solve_discrete_are(cond.Phi.T, C.T, Qd, R)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise FlutterInputError(f"{self.name}: the Kalman filter's Riccati equation has no stabilising "
                                    f"solution at Mach {self.mach:g}, q̄ = {self.qbar:.6g} Pa ({exc})") from None
        P = 0.5 * (P + P.T)
        M = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
        K, kd = np.zeros(nz), 0.0
        if self.rate_weight is None:
            K[:N] = self.gains[0]
        else:
            g = h2_gains(cond.Phi, cond.Gamma, cond.Gamma_r, view.actuator, self.rate_weight).K
            K, kd = g[:nz], float(g[nz])
        return replace(self, Phi=cond.Phi, Gamma=cond.Gamma, Gamma_r=cond.Gamma_r, C=C, M=M, K=K, delta_gain=kd,
                       ramp=view.actuator.kind == "limited", action_scale=view.command_scale, n_sensors=ns,
                       sensor_noise=float(np.sqrt(R[0, 0])) if self.observation == "sensors" else 0.0, P=P,
                       obs_unit=view.obs_map.unit.copy())

    def _measurement_covariance(self, view) -> np.ndarray:
        """R: accelerometers σ² I with σ = max(design noise or the environment's, σ_floor); the
        partial state's exact q̇, q̈ as PARTIAL_NOISE × their reference rms (a regular R)."""
        floor = check_positive("sigma_floor", self.sigma_floor, "m/s²")
        k = view.obs_map.C.shape[0]
        if self.observation == "sensors":
            noise = view.config.nominal_sensor_noise if self.design_noise is None else self.design_noise
            return max(noise, floor) ** 2 * np.eye(k)

        model = view.model(self.mach)
        ref = observation_scale(view.obs_map, view.wing, model, self.qbar / model.flutter().qbar)[:k]
        return np.diag((PARTIAL_NOISE * ref) ** 2)

    # -- the filter -------------------------------------------------------------------
    def initial_state(self, n: int) -> np.ndarray:
        """(n, nz + 1): ẑ = 0 (the prior mean) and δ_prev = 0 (the environment's reset)."""
        return np.zeros((n, self.n_states))

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """stable-baselines3-style ``(action, state)``; ``state`` holds [ẑ, δ_prev] per row and
        is reset where ``episode_start`` is set."""
        self._require_bound()
        o = np.asarray(observation, dtype=float)
        single = o.ndim == 1
        o = np.atleast_2d(o)
        if self.obs_unit is not None:
            o = o * self.obs_unit
        n = o.shape[0]
        st = fresh_rows(state, episode_start, n, self.n_states)
        nz = self.Phi.shape[0]
        zhat, dprev = st[:, :nz], st[:, nz]
        y, d = o[:, :self.n_sensors], o[:, self.n_sensors]
        s = dprev if self.ramp else d
        r = d - dprev if self.ramp else np.zeros(n)
        zpri = zhat @ self.Phi.T + np.outer(s, self.Gamma) + np.outer(r, self.Gamma_r)
        zpost = zpri + (y - zpri @ self.C.T) @ self.M.T
        u = zpost @ self.K + self.delta_gain * d
        a = np.clip(u / self.action_scale, -1.0, 1.0)[:, None].astype(np.float32)
        new = np.concatenate([zpost, d[:, None]], axis=1)
        return (a[0] if single else a), (new[0] if single else new)

    def linearize(self, obs_dim: int) -> LinearizedController:
        """Exact (A_c, B_c, C_c, D_c) on the action, state [ẑ, δ_prev] (module docstring)."""
        self._require_bound()
        nz = self.Phi.shape[0]
        ns = self.n_sensors
        Ey = np.zeros((ns, obs_dim))
        Ey[:, :ns] = np.eye(ns)
        ed = np.zeros((1, obs_dim))
        ed[0, ns] = 1.0
        IMC = np.eye(nz) - self.M @ self.C
        if self.ramp:
            g_d, g_o = self.Gamma - self.Gamma_r, self.Gamma_r
        else:
            g_d, g_o = np.zeros(nz), self.Gamma
        A = np.zeros((nz + 1, nz + 1))
        A[:nz, :nz] = IMC @ self.Phi
        A[:nz, nz] = IMC @ g_d
        B = np.zeros((nz + 1, obs_dim))
        B[:nz] = IMC @ np.outer(g_o, ed[0]) + self.M @ Ey
        B[nz] = ed[0]
        if self.obs_unit is not None:
            B = B * self.obs_unit[None, :]
        k = self.K / self.action_scale
        D = k @ B[:nz]
        D[ns] += self.delta_gain / self.action_scale * (1.0 if self.obs_unit is None else self.obs_unit[ns])
        return LinearizedController(A=A, B=B, C=(k @ A[:nz])[None, :], D=D[None, :])

    def estimator_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of the estimator error dynamics (I - M C) Φ (discrete)."""
        self._require_bound()
        return np.linalg.eigvals((np.eye(self.Phi.shape[0]) - self.M @ self.C) @ self.Phi)

    def as_dict(self) -> dict:
        out = {"name": self.name, "observation": self.observation, "mach": self.mach, "qbar_pa": self.qbar,
               "sigma_floor_m_s2": self.sigma_floor}
        if self.rate_weight is None:
            out["gains"] = self.gains[0].tolist()
        else:
            out["rate_weight_s2"] = self.rate_weight
        if self.bound and self.rate_weight is not None:
            out.update({"gains_z": self.K.tolist(), "gain_delta": self.delta_gain})
        if self.bound:
            out.update({"sensor_noise_m_s2": self.sensor_noise, "filter_gain_norm": float(np.linalg.norm(self.M))})
        return out


def design_lqg(model, qbar_ratio: float, name: str = "lqg-sensors") -> KalmanLaw:
    """The unbound LQG law: ``lqr-partial`` gains at ``qbar_ratio`` × the open-loop flutter q̄."""

    law = design_law("lqr-partial", model, qbar_ratio)
    return KalmanLaw(name=name, gains=law.gains, mach=model.mach, qbar=law.qbar)
