"""Linear model-predictive control with the actuator's limits as hard constraints.

Prediction model: the environment's own sampled wing (no gust: the gust is an unmeasured
disturbance) with the deflection as a state, ξ = [X, δ], and the next deflection as the
decision, v_j = δ_{j+1}:

    ξ_{j+1} = A ξ_j + B v_j,   A = [[Φ, G₀], [0, 0]],  B = [[G₁], [1]],

G₀ = Γ - Γ_r, G₁ = Γ_r for the limited actuator (δ ramps over the step), G₀ = 0, G₁ = Γ for
the ideal one (δ held).  Constraints (hard): |v_j| ≤ δ_max and, for the limited actuator,
|v_j - v_{j-1}| ≤ δ̇_max dt with v_{-1} the measured δ.  No state constraint is needed:
holding δ is always feasible.  Horizon H = 10 steps (20 ms) by default.

Objectives:

* ``track`` (the default): J = Σ_{j<H} (v_j - K_p ξ_j)² dt with K_p the ``lqr-partial``
  gains (the paper's Table 3 law, zero on δ): unconstrained, v_j = K_p ξ_j, the partial-state
  law exactly; with a limit active, the plan that stays closest to that law over the
  horizon.  (The QP is strictly convex: its residuals are (I - K_v) v - K_x ξ0 with I - K_v
  unit lower triangular.)
* ``lqr``: J = Σ_{j<H} (ξ_jᵀ Q_ξ ξ_j + R v_j² + S ((v_j - δ_j)/dt)²) dt + ξ_Hᵀ P ξ_H with Q, R
  the ``lqr-weighted`` law's (a weight on the first torsion displacement, at the minimum of
  Figs. 11-12), S a rate weight (0 by default) and P the discrete Riccati solution of the
  same cost (``scipy.linalg.solve_discrete_are``), so that unconstrained the law is the
  infinite-horizon discrete LQR on this model.  Measured on ``newsom`` with the paper's
  limits it diverges in most 60-s episodes: its displacement gains answer the gust's
  quasi-static deflection and saturate the surface (the paper's own finding about
  full-state gains), which is why ``track`` is the default.

Each step the unconstrained plan v* = -H⁻¹ F ξ0 is checked against the constraints: where
it satisfies them it is the optimum; elsewhere the condensed QP (H variables, 2H
constraints, scaled to the limits) is solved by OSQP with warm start, one solver per
environment copy.  A solve that does not return 'solved' falls back to the unconstrained
command clipped to the limits, and is counted (``stats``), never raised.

``mpc`` reads the full state (q, q̇, q̈ from the ``full`` observation); ``mpc-sensors``
reads the ``sensors`` observation through the LQG law's Kalman filter
(:mod:`agents.controllers.observer`) and predicts from its estimate of X.  ``mpc-gust``
predicts the gust too: its model is on ξ = [z, δ] with z = [X, gust filter] (the filter's
states evolve freely over the horizon from their estimate), its filter and the law it tracks
are ``lqg-gust``'s (:mod:`agents.controllers.h2`: K_t = [K_z, k_δ]), so that unconstrained it
is that law exactly.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from agents.controllers.h2 import design_h2
from agents.controllers.interface import Controller, LinearizedController
from agents.controllers.linear import design_law
from agents.controllers.observer import design_lqg, sensors_design_condition
from flutter_env._validate import FlutterInputError
from flutter_env.envs.dynamics import sample_condition
from flutter_env.envs.view import law_view

DEFAULT_HORIZON = 10
OBJECTIVES = ("track", "lqr")


def _require_osqp():
    try:
        import osqp
    except ImportError:
        raise FlutterInputError("the MPC laws need the QP solver OSQP: pip install osqp") from None
    return osqp


@dataclass(frozen=True, eq=False)
class MPCLaw(Controller):
    """The law of the module docstring.  Unbound: weights, horizon and design condition;
    :meth:`for_env` builds the QP on an environment."""

    name: str
    Q: np.ndarray  # (3n, 3n) state weight
    R: float
    mach: float
    qbar: float
    horizon: int = DEFAULT_HORIZON
    rate_weight: float = 0.0  # S on δ̇² (module docstring)
    track: np.ndarray | None = None  # (3n,) gains of the law to follow (objective 'track'); None: LQR cost
    estimator: object | None = None  # an unbound KalmanLaw for mpc-sensors / mpc-gust
    #: predict the gust: the prediction model on z = [X, gust filter], following the H2 law
    #: ``estimator`` (mpc-gust)
    gust: bool = False
    reads: str = "full"
    # bound:
    A: np.ndarray | None = None
    B: np.ndarray | None = None
    H: np.ndarray | None = None  # QP Hessian (H × H)
    F: np.ndarray | None = None  # linear term = F ξ0
    K: np.ndarray | None = None  # unconstrained first move v0 = K ξ0
    V: np.ndarray | None = None  # unconstrained plan v* = V ξ0 = -H⁻¹ F ξ0
    P: np.ndarray | None = None
    position_limit: float = 0.0
    command_scale: float = 0.0  # rad per unit action
    rate_step: float = math.inf
    layout: tuple[int, ...] = ()
    n_plant: int = 0  # states of the prediction model before δ (X, or z for mpc-gust)
    obs_unit: np.ndarray | None = None
    stats: dict = field(default_factory=lambda: {"solves": 0, "fallbacks": 0, "solve_s": []})

    @property
    def observation(self) -> str:
        return self.reads

    @property
    def bound(self) -> bool:
        return self.H is not None

    def __post_init__(self) -> None:
        if isinstance(self.horizon, bool) or not isinstance(self.horizon, (int, np.integer)) or self.horizon < 1:
            raise FlutterInputError(f"horizon must be an integer >= 1 (steps), got {self.horizon!r}")

    # -- building the QP ---------------------------------------------------------------
    def for_env(self, env) -> "MPCLaw":
        import scipy.linalg

        _require_osqp()
        view = law_view(env)
        if view.obs_map.mode != self.reads:
            raise FlutterInputError(f"law {self.name!r} reads the {self.reads!r} observation, "
                                    f"the environment gives {view.obs_map.mode!r}")
        est = self.estimator.for_env(view) if self.estimator is not None else None
        track, track_delta = self.track, 0.0
        if self.gust:
            _, cond = sensors_design_condition(self.name, view, self.mach, self.qbar, self.reads)
            N = view.nz
            track, track_delta = est.K, est.delta_gain
        else:
            cfg = view.config.replace(gust="none", gust_intensity=0.0, qbar=float(self.qbar))
            cond = sample_condition(view.model(self.mach), cfg, self.mach, float(self.qbar))
            N = view.n_plant
        Phi, Gam, Gr = cond.Phi[:N, :N], cond.Gamma[:N], cond.Gamma_r[:N]
        limited = view.actuator.kind == "limited"
        G0, G1 = (Gam - Gr, Gr) if limited else (np.zeros(N), Gam)
        A = np.zeros((N + 1, N + 1))
        A[:N, :N] = Phi
        A[:N, N] = G0
        B = np.zeros((N + 1, 1))
        B[:N, 0] = G1
        B[N, 0] = 1.0
        dt = view.dt
        Hn = int(self.horizon)
        Sx, Sv = condensed_prediction(A, B, Hn)
        if track is not None:
            Hm, F, K, P = self._tracking_qp(A, B, Sx, Sv, np.concatenate([np.ravel(track), [track_delta]]), dt)
            return self._bound(view, A, B, Hm, F, K, P, limited, est, N)
        Qx = np.zeros((N + 1, N + 1))
        Qx[:N, :N] = self.Q * dt
        # the rate term S ((v - δ)/dt)² dt = (S/dt) (v² - 2 δ v + δ²)
        Sr = float(self.rate_weight) / dt
        Qx[N, N] += Sr
        Rv = np.array([[self.R * dt + Sr]])
        cross = np.zeros((N + 1, 1))
        cross[N, 0] = -Sr
        P = scipy.linalg.solve_discrete_are(A, B, Qx, Rv, s=cross)
        P = 0.5 * (P + P.T)
        K = -np.linalg.solve(Rv + B.T @ P @ B, B.T @ P @ A + cross.T)[0]
        Qs = Qx.copy()
        Qs[N, N] -= Sr  # the δ² part of the rate term is written below as (v_j - v_{j-1})²
        Qbar = scipy.linalg.block_diag(*([Qs] * (Hn - 1) + [P]))
        # J = const + Σ_j (R dt) v_j² + (S/dt) Σ_j (v_j - v_{j-1})² (v_{-1} = δ0) + Σ_j ξ_jᵀ Q ξ_j + ξ_Hᵀ P ξ_H
        D = np.eye(Hn) - np.eye(Hn, k=-1)
        e0 = np.zeros((Hn, N + 1))
        e0[0, N] = 1.0
        Hm = 2.0 * (Sv.T @ Qbar @ Sv + self.R * dt * np.eye(Hn) + Sr * D.T @ D)
        F = 2.0 * (Sv.T @ Qbar @ Sx - Sr * D.T @ e0)
        return self._bound(view, A, B, Hm, F, K, P, limited, est, N)

    def _tracking_qp(self, A, B, Sx, Sv, Kt: np.ndarray, dt: float):
        """Objective 'track': J = Σ_{j<H} (v_j - K_t ξ_j)² dt with K_t the followed law's gains
        on ξ (on δ: zero for ``lqr-partial``, the H2 law's k_δ for ``mpc-gust``); the
        residuals r = (I - K_v) v - K_x ξ0 (I - K_v unit lower triangular, so the QP is
        strictly convex); unconstrained, v_j = K_t ξ_j: the followed law exactly."""
        Hn, n = int(self.horizon), Kt.size
        Kv = np.zeros((Hn, Hn))
        Kx = np.zeros((Hn, n))
        Kx[0] = Kt
        for j in range(1, Hn):
            Kv[j] = Kt @ Sv[(j - 1) * n:j * n]
            Kx[j] = Kt @ Sx[(j - 1) * n:j * n]
        IK = np.eye(Hn) - Kv
        Hm = 2.0 * dt * IK.T @ IK
        F = -2.0 * dt * IK.T @ Kx
        return Hm, F, Kt, np.zeros((n, n))

    def _bound(self, view, A, B, Hm, F, K, P, limited: bool, est, N: int) -> "MPCLaw":
        dt = view.dt
        Hm = 0.5 * (Hm + Hm.T)
        layout = tuple(int(v) for v in view.layout[:N]) if self.reads == "full" else ()
        return replace(self, A=A, B=B, H=Hm, F=F, K=K, V=-np.linalg.solve(Hm, F), P=P,
                       position_limit=view.position_limit, command_scale=view.command_scale,
                       rate_step=view.rate_limit * dt if limited else math.inf, layout=layout, n_plant=N,
                       obs_unit=view.obs_map.unit.copy(),
                       estimator=est, stats={"solves": 0, "fallbacks": 0, "solve_s": []})

    def _solver(self):
        """An OSQP instance of the QP in the scaled variables w = v / δ_max (objective divided
        by its mean curvature, so that OSQP's tolerances are relative to the limits)."""
        import scipy.sparse as sp

        osqp = _require_osqp()
        Hn = int(self.horizon)
        I = sp.identity(Hn, format="csc")
        D = sp.diags([np.ones(Hn), -np.ones(Hn - 1)], [0, -1], format="csc")
        Ac = sp.vstack([I, D], format="csc") if math.isfinite(self.rate_step) else I
        m = Ac.shape[0]
        lo, hi = -np.ones(m), np.ones(m)
        if math.isfinite(self.rate_step):
            r = self.rate_step / self.position_limit
            lo[Hn:], hi[Hn:] = -r, r
        Pw = self.H * self.position_limit**2 / self._scale
        s = osqp.OSQP()
        s.setup(P=sp.triu(sp.csc_matrix(Pw), format="csc"), q=np.zeros(Hn), A=Ac, l=lo, u=hi,
                warm_starting=True, verbose=False, eps_abs=1e-6, eps_rel=1e-6, polishing=False, max_iter=4000)
        return s, lo, hi

    @property
    def _scale(self) -> float:
        return float(np.mean(np.diag(self.H))) * self.position_limit**2

    def _feasible(self, v: np.ndarray, d0: float) -> bool:
        tol = 1e-12 * self.position_limit
        if np.any(np.abs(v) > self.position_limit + tol):
            return False
        if math.isfinite(self.rate_step):
            steps = np.diff(np.concatenate([[d0], v]))
            return bool(np.all(np.abs(steps) <= self.rate_step + tol))
        return True

    # -- acting ------------------------------------------------------------------------
    def solve(self, xi0: np.ndarray, solver=None) -> tuple[np.ndarray | None, bool]:
        """(the planned v_0 … v_{H-1}, solved) from ξ0 = [X, δ]; a fresh solver unless given.

        The unconstrained minimiser v* = -H⁻¹ F ξ0 is taken where it satisfies every
        constraint (then it is the QP's optimum, exactly); otherwise OSQP solves the QP,
        warm-started from the previous step's solution."""
        v = self.V @ xi0
        if self._feasible(v, float(xi0[-1])):
            self.stats["solves"] += 1
            self.stats["solve_s"].append(0.0)
            self.stats["unconstrained"] = self.stats.get("unconstrained", 0) + 1
            return v, True
        s, lo, hi = solver if solver is not None else self._solver()
        q = (self.F @ xi0) * self.position_limit / self._scale
        t = time.perf_counter()
        if math.isfinite(self.rate_step):
            lo, hi = lo.copy(), hi.copy()
            Hn = int(self.horizon)
            lo[Hn] += xi0[-1] / self.position_limit
            hi[Hn] += xi0[-1] / self.position_limit
            s.update(q=q, l=lo, u=hi)
        else:
            s.update(q=q)
        res = s.solve(raise_error=False)
        self.stats["solve_s"].append(time.perf_counter() - t)
        self.stats["solves"] += 1
        ok = res.info.status == "solved" and res.x is not None and np.all(np.isfinite(res.x))
        if not ok:
            return None, False
        return np.clip(np.asarray(res.x, dtype=float), -1.0, 1.0) * self.position_limit, True

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """stable-baselines3-style ``(action, state)``; ``state`` is a list holding, per row,
        the row's solver (and the filter state for ``mpc-sensors``)."""
        if not self.bound:
            raise FlutterInputError(f"law {self.name!r} must be bound to an environment first (for_env)")
        o = np.asarray(observation, dtype=float)
        single = o.ndim == 1
        o = np.atleast_2d(o)
        raw = o * self.obs_unit if self.obs_unit is not None else o
        n = o.shape[0]
        if state is None:
            state = {"solvers": [self._solver() for _ in range(n)],
                     "filter": None if self.estimator is None else self.estimator.initial_state(n)}
        starts = np.zeros(n, dtype=bool) if episode_start is None else np.asarray(episode_start, bool).reshape(n)
        N = self.n_plant
        if self.estimator is not None:
            filt = state["filter"]
            filt[starts] = 0.0
            _, filt = self.estimator.predict(o, filt, None)
            state["filter"] = filt
            X = filt[:, :N]
            d = raw[:, self.estimator.n_sensors]
        else:
            X = raw[:, list(self.layout)]
            d = raw[:, -2]
        acts = np.empty((n, 1), dtype=np.float32)
        for i in range(n):
            if starts[i]:
                state["solvers"][i] = self._solver()
            xi0 = np.concatenate([X[i], [d[i]]])
            plan, ok = self.solve(xi0, state["solvers"][i])
            if ok:
                v0 = plan[0]
            else:
                self.stats["fallbacks"] += 1
                v0 = float(np.clip(self.K @ xi0, -self.position_limit, self.position_limit))
            acts[i, 0] = np.clip(v0 / self.command_scale, -1.0, 1.0)
        return (acts[0] if single else acts), state

    def linearize(self, obs_dim: int) -> LinearizedController:
        """Small-signal law (no constraint active): v0 = K ξ0, through the filter for
        ``mpc-sensors`` (exact: the unconstrained QP's first move is the discrete LQR's)."""
        if not self.bound:
            raise FlutterInputError(f"law {self.name!r} must be bound to an environment first (for_env)")
        k = self.K / self.command_scale
        N = self.n_plant
        u = np.ones(obs_dim) if self.obs_unit is None else self.obs_unit
        if self.estimator is None:
            D = np.zeros(obs_dim)
            for i, j in enumerate(self.layout):
                D[j] += k[i] * u[j]
            D[obs_dim - 2] += k[N] * u[obs_dim - 2]
            return LinearizedController.static(D)
        est = self.estimator.linearize(obs_dim)
        # a = k_X X̂_k + k_δ δ_k with X̂_k the first N entries of ẑ_k = A_e x + B_e o
        C = k[:N] @ est.A[:N, :]
        D = k[:N] @ est.B[:N, :]
        D[self.estimator.n_sensors] += k[N] * u[self.estimator.n_sensors]
        return LinearizedController(A=est.A, B=est.B, C=C[None, :], D=D[None, :])

    def summary(self) -> dict:
        """Solves, fallbacks and the per-step solve time (median, 95th percentile, ms)."""
        t = np.asarray(self.stats["solve_s"]) * 1e3
        t = t[t > 0]  # the QP solves (the unconstrained plan costs a matrix-vector product)
        return {"horizon": int(self.horizon), "solves": int(self.stats["solves"]),
                "qp_solves": int(self.stats["solves"] - self.stats.get("unconstrained", 0)),
                "fallbacks": int(self.stats["fallbacks"]),
                "solve_ms_median": float(np.median(t)) if t.size else None,
                "solve_ms_p95": float(np.percentile(t, 95)) if t.size else None}


def condensed_prediction(A: np.ndarray, B: np.ndarray, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """(S_x, S_v) with ξ_j = A^j ξ0 + Σ_{i<j} A^{j-1-i} B v_i stacked for j = 1 … H:
    [ξ_1; …; ξ_H] = S_x ξ0 + S_v v."""
    n = A.shape[0]
    Sx = np.zeros((horizon * n, n))
    Sv = np.zeros((horizon * n, horizon))
    Ap = np.eye(n)
    for j in range(horizon):
        Ap = A @ Ap
        Sx[j * n:(j + 1) * n] = Ap
        for i in range(j + 1):
            Sv[j * n:(j + 1) * n, i] = (np.linalg.matrix_power(A, j - i) @ B)[:, 0]
    return Sx, Sv


def design_mpc(model, qbar_ratio: float, sensors: bool = False, horizon: int = DEFAULT_HORIZON,
               objective: str = "track", gust: bool = False) -> MPCLaw:
    """The unbound MPC law at ``qbar_ratio`` × q̄_F: ``objective`` 'track' follows the
    ``lqr-partial`` law within the limits (the default), 'lqr' minimises the ``lqr-weighted``
    law's cost; ``gust`` (accelerometers): ``mpc-gust``, following ``lqg-gust`` with the gust
    in the prediction (module docstring)."""

    if objective not in OBJECTIVES:
        raise FlutterInputError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    if gust:
        if objective != "track":
            raise FlutterInputError("mpc-gust tracks the lqg-gust law: objective must be 'track'")
        est = design_h2(model, qbar_ratio, "sensors")
        n = model.state_space(est.qbar).n_states
        return MPCLaw(name="mpc-gust", Q=np.zeros((n, n)), R=0.0, mach=model.mach, qbar=est.qbar, horizon=horizon,
                      estimator=est, reads="sensors", gust=True)
    est = design_lqg(model, qbar_ratio) if sensors else None
    name = "mpc-sensors" if sensors else "mpc"
    reads = "sensors" if sensors else "full"
    if objective == "track":
        p = design_law("lqr-partial", model, qbar_ratio)
        n = p.gains.shape[1]
        return MPCLaw(name=name, Q=np.zeros((n, n)), R=0.0, mach=model.mach, qbar=p.qbar, horizon=horizon,
                      estimator=est, reads=reads, track=p.gains[0].copy())
    w = design_law("lqr-weighted", model, qbar_ratio)
    return MPCLaw(name=name, Q=w.Q, R=w.R, mach=model.mach, qbar=w.qbar, horizon=horizon, estimator=est,
                  reads=reads)
