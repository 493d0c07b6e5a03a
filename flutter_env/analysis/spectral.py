"""Closed-loop response to gusts: frequency responses, rms by the paper's Eq. 17, and the
same rms by a Lyapunov solve of the filter-augmented loop.

With the plant Ẋ = A X + B δ + H w_g (:mod:`flutter_env.aeroelastic.statespace`) and a linear law
δ = K X (K a 1 × N row; a partial-state law has zeros where it does not read), the closed
loop is Ẋ = (A + B K) X + H w_g.  An output R = C X + D w_g has

    H_R(iω) = C (iω I - A - B K)⁻¹ H + D

and, per unit rms gust (σ_w = 1), the paper's Eq. 17

    σ_R² = ∫₀^Ω |H_R(iω)|² Φ_w(ω) dω,     Ω = 1.5 × the highest natural frequency,

evaluated by Gauss–Legendre quadrature (composite: panels over the band, refined around
every lightly damped closed-loop root so that resonance peaks are resolved).  Reported
beside it: the fraction ∫₀^Ω Φ_w dω / σ_w² of the gust variance inside the band.

Second method, no quadrature: cascade the forming filter (ẋ_f = A_f x_f + B_f w, w_g =
C_f x_f, white noise of intensity π) with the loop and solve the Lyapunov equation
A_a P + P A_aᵀ + π G Gᵀ = 0; σ_R² = C_a P C_aᵀ over the whole axis, or over the band with
the frequency-limited Gramian (Gawronski): P_Ω = S P + P Sᴴ, S = (1/2π)∫_{-Ω}^{Ω}(iνI - A_a)⁻¹dν
= V diag[(log(iΩ - λ) - log(-iΩ - λ))/(2πi)] V⁻¹.

Outputs, by name: ``delta`` (rad), ``delta_rate`` (rad/s), ``q3``, ``q3_dot``, ``q3_ddot``
(modal), and any modal output the wing defines (``Wing.modal_outputs``: e.g.
``tip_deflection`` (m), ``root_bending_moment`` (N·m)) with ``_dot``/``_ddot`` suffixes;
``tip_acceleration`` is ``tip_deflection_ddot`` (m/s²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import scipy.linalg

from flutter_env._validate import FlutterInputError, check_positive
from flutter_env.aeroelastic.statespace import StateSpace
from flutter_env.analysis.discrete import discretize
from flutter_env.analysis.gust import GustSpec, RationalFilter

ALIASES = {"tip_acceleration": "tip_deflection_ddot"}


def default_band(natural_frequencies: np.ndarray, factor: float = 1.5) -> float:
    """Upper limit of the rms integral: ``factor`` × the highest natural frequency (rad/s)
    (the paper's 1.5)."""
    return check_positive("band factor", factor) * float(np.max(natural_frequencies))


def gain_row(ss: StateSpace, K: np.ndarray | None) -> np.ndarray:
    """The law's gains as a (1, N) row over the plant's states (None: open loop)."""
    N = ss.n_states
    if K is None:
        return np.zeros((1, N))
    k = np.asarray(K, dtype=float).reshape(1, -1)
    if k.shape[1] != N:
        raise FlutterInputError(f"gain K must have {N} entries (one per state), got {k.shape[1]}")
    if not np.all(np.isfinite(k)):
        raise FlutterInputError("gain K contains non-finite values")
    return k


def closed_loop(ss: StateSpace, K: np.ndarray | None) -> np.ndarray:
    """A + B K."""
    return ss.A + ss.B @ gain_row(ss, K)


def output_map(ss: StateSpace, K: np.ndarray | None, outputs: Sequence[str],
               modal_outputs: Mapping[str, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(C, D) with R = C X + D w_g for the named outputs under δ = K X."""
    n = ss.n
    k = gain_row(ss, K)
    Acl = closed_loop(ss, k)
    N = ss.n_states
    modal = {name: np.asarray(v, dtype=float).ravel() for name, v in (modal_outputs or {}).items()}
    qdd_C, qdd_D = Acl[n:2 * n], ss.H[n:2 * n, 0]
    C = np.zeros((len(outputs), N))
    D = np.zeros(len(outputs))
    for r, raw in enumerate(outputs):
        name = ALIASES.get(raw, raw)
        base, order = name, 0
        for suffix, o in (("_ddot", 2), ("_dot", 1)):
            if name.endswith(suffix):
                base, order = name[: -len(suffix)], o
                break
        if name == "delta":
            C[r] = k[0]
            continue
        if name == "delta_rate":
            C[r] = k[0] @ Acl
            D[r] = float(k[0] @ ss.H[:, 0])
            continue
        if name.startswith("state") and name[5:].isdigit() and int(name[5:]) < N:  # one state of X
            C[r, int(name[5:])] = 1.0
            continue
        if base.startswith("q") and base[1:].isdigit() and 1 <= int(base[1:]) <= n:
            row = np.eye(n)[int(base[1:]) - 1]
        elif base in modal:
            row = modal[base]
            if row.size != n:
                raise FlutterInputError(f"modal output {base!r} has {row.size} entries, the model {n} modes")
        else:
            valid = ["delta", "delta_rate", f"q1..q{n} (+_dot, _ddot)", f"state0..state{N - 1}"]
            valid += [f"{m} (+_dot, _ddot)" for m in modal]
            valid += list(ALIASES)
            raise FlutterInputError(f"unknown output {raw!r}; valid: {', '.join(valid)}")
        if order == 0:
            C[r, :n] = row
        elif order == 1:
            C[r, n:2 * n] = row
        else:
            C[r] = row @ qdd_C
            D[r] = float(row @ qdd_D)
    return C, D


def _modal_solver(Acl: np.ndarray, H: np.ndarray, C: np.ndarray):
    """C (iωI - A)⁻¹ H evaluated through the eigen-decomposition A = V Λ V⁻¹ (fast for many
    ω); falls back to direct solves when V is ill-conditioned."""
    lam, V = np.linalg.eig(Acl)
    if np.linalg.cond(V) < 1e8:
        left = C @ V
        right = np.linalg.solve(V, H.astype(complex))[:, 0]

        def solve(omega: np.ndarray) -> np.ndarray:
            return (left * right[None, :]) @ (1.0 / (1j * omega[None, :] - lam[:, None]))
    else:
        def solve(omega: np.ndarray) -> np.ndarray:
            I = np.eye(Acl.shape[0])
            return np.stack([C @ np.linalg.solve(1j * w * I - Acl, H)[:, 0] for w in omega], axis=1)
    return lam, solve


def frequency_response(ss: StateSpace, K: np.ndarray | None, outputs: Sequence[str], omega: np.ndarray,
                       modal_outputs: Mapping[str, np.ndarray] | None = None) -> np.ndarray:
    """H_R(iω) of each output to w_g, shape (n_outputs, n_omega)."""
    C, D = output_map(ss, K, outputs, modal_outputs)
    om = np.atleast_1d(np.asarray(omega, dtype=float))
    _, solve = _modal_solver(closed_loop(ss, K), ss.H, C)
    return solve(om) + D[:, None]


def quadrature_nodes(band: float, roots: np.ndarray, n_panels: int = 120, order: int = 8,
                     low: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Composite Gauss–Legendre nodes and weights on [low, band]: ``n_panels`` equal panels,
    geometric panels from band·10⁻⁶ up to the first one (the gust spectrum's corner lies
    near U/(1.339 L) ≈ 0.3 rad/s), plus breakpoints at ω_r ± (½, 1, 2, 4, 8) |σ_r| around every root λ_r = σ_r + iω_r
    in band (so each resonance peak spans several panels)."""
    band = check_positive("band", band, "rad/s")
    pts = [np.linspace(low, band, int(n_panels) + 1), np.geomspace(band * 1e-6, band / int(n_panels), 16)]
    for lam in np.asarray(roots):
        w, s = abs(lam.imag), abs(lam.real)
        if 0 < w <= band and s > 0:
            pts.append(w + s * np.array([-8, -4, -2, -1, -0.5, 0.0, 0.5, 1, 2, 4, 8]))
    edges = np.unique(np.clip(np.concatenate(pts), low, band))
    x, wts = np.polynomial.legendre.leggauss(int(order))
    a, b = edges[:-1, None], edges[1:, None]
    nodes = 0.5 * (b - a) * x[None, :] + 0.5 * (b + a)
    weights = 0.5 * (b - a) * wts[None, :]
    return nodes.ravel(), weights.ravel()


@dataclass(frozen=True)
class RmsResult:
    """rms of each output; ``psd_fraction`` = ∫₀^band Φ_w dω / σ_w² (Eq. 17 only)."""

    outputs: tuple[str, ...]
    rms: tuple[float, ...]
    method: str
    band: float | None
    psd_fraction: float | None
    gust_intensity: float

    def __getitem__(self, name: str) -> float:
        return self.rms[self.outputs.index(name)]

    def per_unit_gust(self, name: str) -> float:
        return self[name] / self.gust_intensity if self.gust_intensity > 0 else math.nan

    def as_dict(self) -> dict:
        return {"method": self.method, "band_rad_s": self.band, "psd_fraction": self.psd_fraction,
                "gust_intensity_m_s": self.gust_intensity, "rms": dict(zip(self.outputs, self.rms))}


def _check_stable(Acl: np.ndarray, what: str) -> np.ndarray:
    lam = np.linalg.eigvals(Acl)
    if np.any(lam.real >= 0):
        raise FlutterInputError(
            f"{what}: the closed loop is unstable (max real part {lam.real.max():.4g} 1/s); "
            "an rms response exists only for a stable loop")
    return lam


def rms_eq17(ss: StateSpace, K: np.ndarray | None, outputs: Sequence[str], gust: GustSpec, band: float,
             modal_outputs: Mapping[str, np.ndarray] | None = None, n_panels: int = 120,
             order: int = 8, spectrum: str = "exact") -> RmsResult:
    """σ_R = [∫₀^band |H_R|² Φ_w dω]^½ by composite Gauss–Legendre (the paper's Eq. 17).

    ``spectrum``: ``"exact"`` uses the gust spectrum's formula, ``"filter"`` the fitted
    forming filter's |H_f|² (to compare with the Lyapunov method on equal terms)."""
    C, D = output_map(ss, K, outputs, modal_outputs)
    Acl = closed_loop(ss, K)
    lam, solve = _modal_solver(Acl, ss.H, C)
    _check_stable(Acl, "rms_eq17")
    om, wts = quadrature_nodes(band, lam, n_panels, order)
    if spectrum == "exact":
        phi = gust.psd(om)
    elif spectrum == "filter":
        f = gust.filter()
        if f is None:
            raise FlutterInputError(f"spectrum='filter' needs a filtered gust kind, got {gust.kind!r}")
        phi = f.psd(om)
    else:
        raise FlutterInputError(f"spectrum must be 'exact' or 'filter', got {spectrum!r}")
    Hr = solve(om) + D[:, None]
    var = (np.abs(Hr) ** 2 * phi[None, :]) @ wts
    frac = float(phi @ wts) / gust.gust_intensity**2 if gust.gust_intensity > 0 else None
    return RmsResult(outputs=tuple(outputs), rms=tuple(float(v) for v in np.sqrt(var)), method="eq17",
                     band=float(band), psd_fraction=frac, gust_intensity=gust.gust_intensity)


def augment_with_filter(A: np.ndarray, H: np.ndarray, f: RationalFilter
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cascade a forming filter into Ẋ = A X + H w_g: states [X, x_f],

        A_a = [[A, H C_f], [0, A_f]],  G_a = [[H D_f], [B_f]],  w_g = [0, C_f] z + D_f w

    returns (A_a, G_a, C_w) with C_w the row giving w_g (D_f = 0 for the strictly proper
    filters used here)."""
    Af, Bf, Cf, Df = f.state_space()
    if abs(Df[0, 0]) > 0:
        raise FlutterInputError("the forming filter must be strictly proper (no white-noise feedthrough)")
    N, m = A.shape[0], Af.shape[0]
    Aa = np.zeros((N + m, N + m))
    Aa[:N, :N] = A
    Aa[:N, N:] = H @ Cf
    Aa[N:, N:] = Af
    Ga = np.vstack([np.zeros((N, 1)), Bf])
    Cw = np.hstack([np.zeros((1, N)), Cf])
    return Aa, Ga, Cw


def band_limited_gramian(A: np.ndarray, P: np.ndarray, band: float) -> np.ndarray:
    """Frequency-limited Gramian P_Ω = S P + P Sᴴ (module docstring), A stable."""
    lam, V = np.linalg.eig(A)
    s = (np.log(1j * band - lam) - np.log(-1j * band - lam)) / (2j * math.pi)
    S = (V * s[None, :]) @ np.linalg.inv(V)
    PO = S @ P + P @ S.conj().T
    return PO.real


def rms_lyapunov(ss: StateSpace, K: np.ndarray | None, outputs: Sequence[str], gust: GustSpec,
                 band: float | None = None, modal_outputs: Mapping[str, np.ndarray] | None = None) -> RmsResult:
    """σ_R from the filter-augmented closed loop by a Lyapunov solve (module docstring);
    ``band`` None for the whole axis, else 0 < ω ≤ band (frequency-limited Gramian)."""
    f = gust.filter()
    if f is None:
        raise FlutterInputError(f"rms_lyapunov needs a forming filter; gust kind {gust.kind!r} has none")
    C, D = output_map(ss, K, outputs, modal_outputs)
    Acl = closed_loop(ss, K)
    _check_stable(Acl, "rms_lyapunov")
    Aa, Ga, Cw = augment_with_filter(Acl, ss.H, f)
    Ca = np.hstack([C, np.zeros((C.shape[0], Aa.shape[0] - C.shape[1]))]) + D[:, None] * Cw
    P = scipy.linalg.solve_continuous_lyapunov(Aa, -math.pi * Ga @ Ga.T)
    if band is not None:
        P = band_limited_gramian(Aa, P, check_positive("band", band, "rad/s"))
    var = np.einsum("ij,jk,ik->i", Ca, P, Ca)
    return RmsResult(outputs=tuple(outputs), rms=tuple(float(v) for v in np.sqrt(np.maximum(var, 0.0))),
                     method="lyapunov" if band is None else "lyapunov-band", band=band, psd_fraction=None,
                     gust_intensity=gust.gust_intensity)


def output_psd(ss: StateSpace, K: np.ndarray | None, outputs: Sequence[str], gust: GustSpec,
               omega: np.ndarray, modal_outputs: Mapping[str, np.ndarray] | None = None) -> np.ndarray:
    """One-sided PSD of each output, |H_R(iω)|² Φ_w(ω) (the paper's Figs. 7 and 10)."""
    Hr = frequency_response(ss, K, outputs, omega, modal_outputs)
    return np.abs(Hr) ** 2 * gust.psd(np.asarray(omega, dtype=float))[None, :]


def rms_sampled(ss: StateSpace, K: np.ndarray, gust: GustSpec, dt: float) -> float:
    """rms of δ at the sample instants for the continuous gains applied through a
    zero-order hold at step ``dt`` (δ_k = K X_k held over the step), in the filtered gust:
    the plant and filter are sampled exactly (:func:`flutter_env.analysis.discrete.discretize`) and
    the stationary covariance solves P = A_d P A_dᵀ + Q_d."""

    f = gust.filter()
    if f is None:
        raise FlutterInputError(f"rms_sampled needs a forming filter; gust kind {gust.kind!r} has none")
    k = gain_row(ss, K)
    Aa, Ga, _ = augment_with_filter(ss.A, ss.H, f)
    Ba = np.vstack([ss.B, np.zeros((Aa.shape[0] - ss.n_states, 1))])
    d = discretize(Aa, Ba, Ga, dt)
    Ka = np.hstack([k, np.zeros((1, Aa.shape[0] - ss.n_states))])
    Acl = d.Phi + d.Gamma @ Ka
    rho = float(np.max(np.abs(np.linalg.eigvals(Acl))))
    if rho >= 1:
        raise FlutterInputError(f"the sampled loop is unstable at dt = {dt:g} s (spectral radius {rho:.6g})")
    P = scipy.linalg.solve_discrete_lyapunov(Acl, d.Qd)
    return float(np.sqrt(max(float((Ka @ P @ Ka.T)[0, 0]), 0.0)))


def rms_tabulated_inputs(model, K: np.ndarray, qbar: float, gust: GustSpec, band: float,
                         n_points: int = 4000, inputs: str = "tabulated") -> dict:
    """Sensitivity of Eq. 17 to the paper's input model: rms δ and δ̇ per unit gust with the
    control and gust forces taken from the tabulated columns Q_hδ(ik), Q_hg(ik) (cubic
    splines in k, the gust's penetration delay included) instead of the paper's form, which
    keeps only their k = 0 terms behind the lag (forces from the derivatives of δ and w_g
    neglected).  With δ = K [q, q̇, q̈] = (K_0 + s K_1 + s² K_2) q and the motion forces from the
    rational fit,

        [M s² + K_s - q̄ Q_hh(τs) - q̄ Q_hδ(ik) (K_0 + s K_1 + s² K_2)] q = (q̄/U) Q_hg(ik) w_g,

    s = iω, k = ωτ, on ω ∈ (0, band] (trapezoidal rule on a fine grid; ω is capped at the
    table's last k).  ``inputs="paper"`` uses the paper's own input model instead,
    q̄ β/(τs + β) [D0 δ + G0 w_g/U] (the fit's k = 0 columns behind the lag): it reproduces
    Eq. 17, which checks this function."""
    if inputs not in ("tabulated", "paper"):
        raise FlutterInputError(f"inputs must be 'tabulated' or 'paper', got {inputs!r}")
    tb = model.tables
    fit = model.fit
    st = model.structure
    U, rho = model.flow_at(qbar)
    qb = 0.5 * rho * U**2
    tau = tb.b_ref / U
    n = st.n
    Kr = np.asarray(K, dtype=float).reshape(-1)
    if fit.n_lags != 1 or Kr.size != 3 * n:
        raise FlutterInputError(f"the tabulated-input sensitivity is the paper's one-lag model's (gains on [q, q̇, "
                                f"q̈], 3 x {n}); this model has {fit.n_lags} lags and {Kr.size} gains")
    K0, K1, K2 = Kr[:n], Kr[n:2 * n], Kr[2 * n:3 * n]
    wmax = min(float(band), float(tb.k_reduced[-1]) / tau)
    om = np.linspace(wmax * 1e-6, wmax, int(n_points))
    hd, hr = np.zeros(om.size, dtype=complex), np.zeros(om.size, dtype=complex)
    for j, w in enumerate(om):
        s = 1j * w
        if inputs == "paper":
            beta = float(fit.betas[0])
            Q = fit.A[0] * (beta / (tau * s + beta))
        else:
            Q = tb.interpolate(w * tau)
        Qhh = fit.evaluate(s * tau)[0][:, :n]
        Kpoly = K0 + s * K1 + s**2 * K2
        F = st.M * s**2 + st.K - qb * Qhh - qb * np.outer(Q[:, n], Kpoly)
        q = np.linalg.solve(F, (qb / U) * Q[:, n + 1])
        hd[j] = Kpoly @ q
        hr[j] = s * hd[j]
    phi = gust.psd(om)
    var_d = np.trapezoid(np.abs(hd) ** 2 * phi, om)
    var_r = np.trapezoid(np.abs(hr) ** 2 * phi, om)
    sw = gust.gust_intensity
    return {"rms_delta": float(np.sqrt(var_d)) / sw, "rms_delta_rate": float(np.sqrt(var_r)) / sw,
            "band": wmax}
