"""Vertical-gust spectra and their time-domain forming filters.

von Kármán (MIL-F-8785C form, one-sided, ∫₀^∞ Φ dω = σ_w²):

    Φ_vK(ω) = σ_w² (L/(πU)) [1 + (8/3)(a ω)²] / [1 + (a ω)²]^(11/6),   a = 1.339 L / U

Dryden:  Φ_D(ω) = σ_w² (L/(πU)) [1 + 3 (Lω/U)²] / [1 + (Lω/U)²]²,
forming filter σ_w √(L/(πU)) (1 + √3 (L/U) s) / (1 + (L/U) s)².

A forming filter H(s) with |H(iω)|² = Φ(ω) turns white noise of two-sided intensity π
(R(τ) = π δ(τ)) into the gust.  The published third- and fourth-order von Kármán filters
fall 50 % short near 70 rad/s at U ≈ 300 m/s, so the von Kármán filter here is fitted:
alternating real zeros and poles, log-spaced to follow the ω^(-5/3) slope, refined by
least squares on log |H|² over the whole band, with one pole more than zeros (strictly
proper, so rates have finite variance).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from flutter_env._validate import check_choice, check_nonnegative, check_positive
from flutter_env.analysis.discrete import discretize, psd_factor, stationary_covariance

VON_KARMAN_SCALE = 762.0  # m, the paper's characteristic gust length
_A = 1.339


def von_karman_psd(omega: np.ndarray, velocity: float, gust_intensity: float = 1.0,
                   scale: float = VON_KARMAN_SCALE) -> np.ndarray:
    """One-sided von Kármán vertical-gust PSD Φ(ω), (m/s)² per rad/s."""
    U = check_positive("velocity", velocity, "m/s")
    L = check_positive("scale", scale, "m")
    x = (_A * L / U * np.asarray(omega, dtype=float)) ** 2
    return gust_intensity**2 * L / (math.pi * U) * (1 + 8.0 / 3.0 * x) / (1 + x) ** (11.0 / 6.0)


def dryden_psd(omega: np.ndarray, velocity: float, gust_intensity: float = 1.0,
               scale: float = VON_KARMAN_SCALE) -> np.ndarray:
    """One-sided Dryden vertical-gust PSD Φ(ω)."""
    U = check_positive("velocity", velocity, "m/s")
    L = check_positive("scale", scale, "m")
    x = (L / U * np.asarray(omega, dtype=float)) ** 2
    return gust_intensity**2 * L / (math.pi * U) * (1 + 3 * x) / (1 + x) ** 2


@dataclass(frozen=True)
class RationalFilter:
    """H(s) = gain Π(1 + s/z_i) / Π(1 + s/p_j) with real positive zeros z and poles p (rad/s)."""

    gain: float
    zeros: tuple[float, ...]
    poles: tuple[float, ...]

    @property
    def order(self) -> int:
        return len(self.poles)

    def response(self, omega: np.ndarray) -> np.ndarray:
        s = 1j * np.asarray(omega, dtype=float)
        h = np.full(s.shape, self.gain, dtype=complex)
        for z in self.zeros:
            h = h * (1 + s / z)
        for p in self.poles:
            h = h / (1 + s / p)
        return h

    def psd(self, omega: np.ndarray) -> np.ndarray:
        """|H(iω)|², the one-sided PSD of the output for unit-π white noise."""
        return np.abs(self.response(omega)) ** 2

    def tf(self) -> tuple[np.ndarray, np.ndarray]:
        """Numerator and denominator coefficients in s, highest power first."""
        num = np.array([self.gain])
        for z in self.zeros:
            num = np.polymul(num, [1.0 / z, 1.0])
        den = np.array([1.0])
        for p in self.poles:
            den = np.polymul(den, [1.0 / p, 1.0])
        return num, den

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C, D) of a cascade of first-order sections (well conditioned for high order)."""
        n = self.order
        A = np.zeros((n, n))
        B = np.zeros((n, 1))
        C = np.zeros((1, n))
        # section j: y_j = (1 + s/z_j)/(1 + s/p_j) y_{j-1} (the last section a pure pole)
        zs = list(self.zeros) + [None] * (n - len(self.zeros))
        # x_j' = -p_j x_j + p_j u_j ; y_j = (1 - p_j/z_j) x_j + (p_j/z_j) u_j
        Cin = np.zeros((1, n))  # how the input of section j depends on states
        Din = 1.0
        for j, (p, z) in enumerate(zip(self.poles, zs)):
            A[j, :] += p * Cin[0]
            A[j, j] += -p
            B[j, 0] = p * Din
            r = 0.0 if z is None else p / z
            Cout = (1 - r) * np.eye(1, n, j) + r * Cin
            Dout = r * Din
            Cin, Din = Cout, Dout
        C = self.gain * Cin
        D = np.array([[self.gain * Din]])
        return A, B, C, D


def fit_von_karman_filter(omega_max_nd: float = 4000.0, per_decade: float = 2.0) -> RationalFilter:
    """Fit G(Ω) with |G|² ≈ (1 + 8/3 Ω²)/(1 + Ω²)^(11/6) over 0 < Ω ≤ ``omega_max_nd``
    (Ω = 1.339 L ω / U, non-dimensional), ``per_decade`` zero–pole pairs a decade.

    The top of the band is rounded up to a quarter decade so that nearby conditions share
    one fit, which is memoised (the fit takes about half a second)."""
    top = check_positive("omega_max_nd", omega_max_nd)
    top = float(10 ** (math.ceil(4 * math.log10(top) - 1e-9) / 4))
    return fit_von_karman_normalised(top, float(per_decade))


@functools.lru_cache(maxsize=32)
def fit_von_karman_normalised(top: float, per_decade: float) -> RationalFilter:
    decades = math.log10(top) + 1.0
    npair = max(2, int(math.ceil(decades * per_decade)))
    period = decades / npair
    poles = [0.6]
    zeros = []
    for _ in range(npair):
        zeros.append(poles[-1] * 10 ** (5 / 6 * period))
        poles.append(zeros[-1] * 10 ** (period / 6))
    poles[-1] = max(poles[-1], 20 * top)  # roll-off pole beyond the band
    om = np.logspace(-3, math.log10(top), 400)
    target = np.log((1 + 8 / 3 * om**2) / (1 + om**2) ** (11 / 6))

    def resid(x):
        z = np.exp(x[:npair])
        p = np.exp(x[npair:])
        f = RationalFilter(1.0, tuple(z), tuple(p))
        return np.log(f.psd(om)) - target

    x0 = np.log(np.array(zeros + poles))
    lo, hi = math.log(1e-4), math.log(1e3 * top)
    sol = least_squares(resid, np.clip(x0, lo + 1e-9, hi - 1e-9), bounds=(lo, hi), max_nfev=4000)
    z = np.sort(np.exp(sol.x[:npair]))
    p = np.sort(np.exp(sol.x[npair:]))
    return RationalFilter(1.0, tuple(float(v) for v in z), tuple(float(v) for v in p))


def von_karman_filter(velocity: float, gust_intensity: float = 1.0, scale: float = VON_KARMAN_SCALE,
                      omega_band: float = 600.0) -> RationalFilter:
    """Dimensional von Kármán forming filter for airspeed U, accurate for ω ≤ ``omega_band``."""
    U = check_positive("velocity", velocity, "m/s")
    L = check_positive("scale", scale, "m")
    a = _A * L / U
    g = fit_von_karman_filter(max(10.0, 1.2 * a * check_positive("omega_band", omega_band, "rad/s")))
    return RationalFilter(gust_intensity * math.sqrt(L / (math.pi * U)), tuple(z / a for z in g.zeros),
                          tuple(p / a for p in g.poles))


def dryden_filter(velocity: float, gust_intensity: float = 1.0, scale: float = VON_KARMAN_SCALE) -> RationalFilter:
    """Dryden forming filter σ √(L/(πU)) (1 + √3 (L/U) s)/(1 + (L/U) s)²."""
    U = check_positive("velocity", velocity, "m/s")
    T = scale / U
    return RationalFilter(gust_intensity * math.sqrt(scale / (math.pi * U)), (1 / (math.sqrt(3) * T),), (1 / T, 1 / T))


def filter_variance(f: RationalFilter) -> float:
    """Output variance for unit-π white noise by a Lyapunov solve: A P + P Aᵀ + π B Bᵀ = 0."""
    import scipy.linalg

    A, B, C, D = f.state_space()
    if abs(D[0, 0]) > 0:
        return math.inf
    P = scipy.linalg.solve_continuous_lyapunov(A, -math.pi * B @ B.T)
    return float((C @ P @ C.T)[0, 0])


GUST_KINDS = ("von_karman", "dryden", "white", "none")


@dataclass(frozen=True)
class GustSpec:
    """A vertical-gust field: spectrum ``kind``, airspeed U (m/s), rms intensity σ_w (m/s),
    scale length L (m) and ``band`` (rad/s): the band the von Kármán filter is fitted over,
    and the band of the white-noise spectrum.

    White noise is band-limited with Φ = σ_w²/band on 0 < ω ≤ band, so that ∫Φ = σ_w²."""

    kind: str
    velocity: float
    gust_intensity: float = 1.0
    scale: float = VON_KARMAN_SCALE
    band: float = 600.0

    def __post_init__(self) -> None:
        check_choice("gust kind", self.kind, GUST_KINDS)
        check_positive("velocity", self.velocity, "m/s")
        check_positive("scale", self.scale, "m")
        check_positive("band", self.band, "rad/s")
        check_nonnegative("gust_intensity", self.gust_intensity, "m/s")

    def psd(self, omega: np.ndarray) -> np.ndarray:
        """One-sided Φ(ω), (m/s)² per rad/s."""
        om = np.asarray(omega, dtype=float)
        if self.kind == "von_karman":
            return von_karman_psd(om, self.velocity, self.gust_intensity, self.scale)
        if self.kind == "dryden":
            return dryden_psd(om, self.velocity, self.gust_intensity, self.scale)
        if self.kind == "white":
            return np.where(om <= self.band, self.gust_intensity**2 / self.band, 0.0)
        return np.zeros_like(om)

    def filter(self) -> RationalFilter | None:
        """The forming filter (None for white noise and no gust)."""
        if self.kind == "von_karman":
            return von_karman_filter(self.velocity, self.gust_intensity, self.scale, self.band)
        if self.kind == "dryden":
            return dryden_filter(self.velocity, self.gust_intensity, self.scale)
        return None


def max_band_error(f: RationalFilter, spec: GustSpec, n: int = 4000) -> float:
    """Worst |Φ_filter/Φ_exact - 1| on a log grid over 0 < ω ≤ band (from 1e-4 rad/s)."""
    om = np.logspace(-4, math.log10(spec.band), n)
    return float(np.max(np.abs(f.psd(om) / spec.psd(om) - 1.0)))


@dataclass(frozen=True, eq=False)
class GustProcess:
    """A forming filter sampled exactly at step dt (:mod:`flutter_env.analysis.discrete`):

        x_{k+1} = Φ x_k + L ξ_k,  ξ_k ~ N(0, I),   w_g,k = C x_k

    started stationary: x_0 ~ N(0, P) with A P + P Aᵀ + π B Bᵀ = 0, so even the first
    sample has the field's intensity.  All randomness comes from the Generator passed in."""

    filter: RationalFilter
    dt: float
    Phi: np.ndarray
    noise_factor: np.ndarray
    C: np.ndarray
    stationary_factor: np.ndarray

    @classmethod
    def build(cls, f: RationalFilter, dt: float) -> "GustProcess":
        A, B, C, _ = f.state_space()
        d = discretize(A, np.zeros((A.shape[0], 0)), B, dt)
        P = stationary_covariance(A, B)
        return cls(filter=f, dt=d.dt, Phi=d.Phi, noise_factor=d.noise_factor, C=C, stationary_factor=psd_factor(P))

    @property
    def n_states(self) -> int:
        return int(self.Phi.shape[0])

    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        return self.stationary_factor @ rng.standard_normal(self.n_states)

    def step(self, x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return self.Phi @ x + self.noise_factor @ rng.standard_normal(self.n_states)

    def sample(self, n_steps: int, rng: np.random.Generator, n_records: int | None = None) -> np.ndarray:
        """A gust record w_g (m/s) of ``n_steps`` samples started stationary, or
        ``n_records`` independent records as an (n_records, n_steps) array."""
        m = 1 if n_records is None else int(n_records)
        x = self.stationary_factor @ rng.standard_normal((self.n_states, m))
        out = np.empty((m, int(n_steps)))
        c = self.C[0]
        for k in range(int(n_steps)):
            out[:, k] = c @ x
            x = self.Phi @ x + self.noise_factor @ rng.standard_normal((self.n_states, m))
        return out[0] if n_records is None else out
