"""The typical section: a pitch–plunge aerofoil (optionally with a flap) with Theodorsen's
exact unsteady aerodynamics.

Coordinates q = [h, α]: plunge h (m, down positive) of the elastic axis and pitch α (rad,
nose up).  Per unit span, with m the mass, S_α = m x_α b, I_α = m r_α² b²,

    M = [[m, S_α], [S_α, I_α]],    K = diag(m ω_h², I_α ω_α²),    ω_h = σ ω_α
    f = [-L, M_α]   (generalised forces conjugate to h and α)

and the density from the mass ratio μ = m / (π ρ b²).  Defaults: Hodges & Pierce problem
5.5 (Hodges & Pierce, Introduction to Structural Dynamics and Aeroelasticity), b = 1 m,
ω_α = 1 rad/s, m = 1 kg/m, so that airspeeds read
directly as the flutter speed index U/(b ω_α).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flutter_env._validate import check_positive, check_range
from flutter_env.aero.tables import AeroTables
from flutter_env.aero.theodorsen import sears, section_coefficients
from flutter_env.aeroelastic.rfa import parse_rfa
from flutter_env.aeroelastic.statespace import StructuralModel
from flutter_env.wings.base import Wing, k_table


@dataclass(frozen=True)
class TypicalSection(Wing):
    a: float = -0.2
    x_alpha: float = 0.1
    mu: float = 20.0
    r2_alpha: float = 0.24
    sigma: float = 0.4
    semichord: float = 1.0
    omega_alpha: float = 1.0
    mass: float = 1.0
    flap_hinge: float = 0.6  # c, semichords aft of mid-chord
    k_values: tuple[float, ...] = (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.8, 1.0)
    rfa: str = ""  # '' the wing's own fit (n_lags below); 'roger-N' N lags (N > 1: optimised roots)

    name = "typical-section"
    machs = (0.0,)
    default_aero = "theodorsen"
    aero_methods = ("theodorsen",)
    # one lag misses Hodges & Pierce by -2.3 % in speed and -5.6 % in frequency (measured);
    # two lags spread over the table reach 0.3 %
    n_lags = 2

    def __post_init__(self) -> None:
        parse_rfa(self.rfa or None)
        check_range("a", self.a, -1.0, 1.0, low_open=True, high_open=True)
        check_positive("mu", self.mu)
        check_positive("r2_alpha", self.r2_alpha)
        check_positive("sigma", self.sigma)
        check_positive("semichord", self.semichord, "m")
        check_positive("omega_alpha", self.omega_alpha, "rad/s")
        check_positive("mass", self.mass, "kg/m")
        check_range("flap_hinge", self.flap_hinge, -1.0, 1.0, low_open=True, high_open=True)
        if self.r2_alpha <= self.x_alpha**2:
            raise ValueError(f"r2_alpha must exceed x_alpha^2 = {self.x_alpha**2:.4g}, got {self.r2_alpha}")

    @property
    def density(self) -> float:
        return self.mass / (math.pi * self.mu * self.semichord**2)

    def structure(self) -> StructuralModel:
        m, b = self.mass, self.semichord
        S = m * self.x_alpha * b
        Ia = m * self.r2_alpha * b * b
        M = np.array([[m, S], [S, Ia]])
        K = np.diag([m * (self.sigma * self.omega_alpha) ** 2, Ia * self.omega_alpha**2])
        return StructuralModel(M=M, K=K, labels=("plunge", "pitch"))

    def tables(self, mach: float = 0.0, aero: str | None = None) -> AeroTables:
        self.check_aero(aero)
        b = self.semichord
        k = k_table(self.k_values)
        c = section_coefficients(k, self.a, self.flap_hinge)  # per [h/b, α, β]
        # h is down-positive in Theodorsen's formulas as here; L up, generalised force -L
        Qhh = np.empty((k.size, 2, 2), dtype=complex)
        Qhh[:, 0, 0] = -c[:, 0, 0]
        Qhh[:, 0, 1] = -b * c[:, 0, 1]
        Qhh[:, 1, 0] = b * c[:, 1, 0]
        Qhh[:, 1, 1] = b * b * c[:, 1, 1]
        Qhd = np.stack([-b * c[:, 0, 2], b * b * c[:, 1, 2]], axis=1)[:, :, None]
        S = sears(k)  # gust referred to mid-chord, lift at the quarter chord
        Qhg = np.stack([-4 * np.pi * b * S, 4 * np.pi * b * b * (self.a + 0.5) * S], axis=1)[:, :, None]
        return AeroTables(mach=float(mach), k_reduced=k, b_ref=b, Q_hh=Qhh, Q_hd=Qhd, Q_hg=Qhg,
                          method="theodorsen")

    def sweep_at(self, mach: float) -> dict:
        return {"density": self.density}

    def flutter_indices(self, point) -> dict:
        """Speed index U/(b ω_α) and frequency ratio ω/ω_α (Hodges & Pierce's figures)."""
        return {"speed_index": point.velocity / (self.semichord * self.omega_alpha),
                "frequency_ratio": point.omega / self.omega_alpha}

    def modal_outputs(self) -> dict[str, np.ndarray]:
        """The plunge h of the elastic axis (m, down positive) as the section's "tip" deflection."""
        return {"tip_deflection": np.array([1.0, 0.0])}


@dataclass(frozen=True)
class FlappedSection(TypicalSection):
    """The typical section of the easy task: Hodges & Pierce's section (a = -0.2, x_α = 0.1,
    μ = 20, r_α² = 0.24, σ = 0.4, flap hinge at 80 % chord) at a dimensional scale, b = 0.5 m,
    ω_α = 60 rad/s and m such that ρ = 1.225 kg/m³ (m = π μ ρ b²), flutter near 60 m/s and
    6 Hz; one Roger lag, as the paper's [q, q̇, q̈] state space of the environment needs."""

    semichord: float = 0.5
    omega_alpha: float = 60.0
    mass: float = math.pi * 20.0 * 1.225 * 0.25

    name = "typical-section-flap"
    n_lags = 1
