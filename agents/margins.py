"""Stability margins of the sampled loop of any law, and the robust flutter boundary.

The small-signal loop of a law around the sampled wing (:func:`agents.certificate.closed_loop`,
no limit active) is x' = A_cl x on x = [X, δ, δ_prev, x_c].  Broken at a signal s that enters
the dynamics linearly, A_cl = A_0 + b c with s = c x the signal's value and b its use; the loop
transfer function (negative-feedback convention, the closed loop 1/(1 + L)) is

    L(z) = -c (z I - A_0)⁻¹ b,   z = e^{iω dt}.

At the actuator command s = u (rad): c = [g_x, g_d, g_p, δ_max C_c] (the law's command) and
b = [Γ S_u + Γ_r R_u; A_u; 0; 0] (the actuator's small-signal input); at an accelerometer y_i:
c = its row of C_o on X, and b = its use by the law (through D_c into the command, through B_c
into the law's state).

Margins (single loop), with L evaluated through the Schur decomposition of A_0 (once, then
O(n²) a frequency) on a grid of 800 log-spaced frequencies from 0.01 rad/s to the Nyquist π/dt
plus 41 points across ω ± 4σ of every lightly damped pole of A_0 (:func:`frequency_grid`: a
resonance of damping ζ puts both its crossings inside that band, which a log grid alone
resolves only with ~10⁴ points at ζ = 0.01), every crossing refined by bisection to 10⁻¹² of
a grid step:

* gain margins: the closed loop is stable for gains k ∈ (k_down, k_up) around 1; k at the
  phase crossovers (Im L = 0, Re L < 0) is -1/L; GM_up = 20 log₁₀ k_up, GM_down = 20 log₁₀
  k_down (≤ 0 dB), each checked against the eigenvalues of A_0 + k b c;
* phase margin: at the gain crossovers (|L| = 1), PM = the smallest |∠L + 180°| (a phase
  change of either sign); delay margin τ = min over crossovers of φ_i / ω_i with φ_i ∈ [0, 2π)
  the clockwise rotation (a delay only lags) that takes L(ω_i) to -1;
* the symmetric disk margin (Seiler, Packard and Gahinet 2020): α = 1 / max_ω |S - ½| with
  S = 1 / (1 + L); its gain range [(1 - α/2)/(1 + α/2), (1 + α/2)/(1 - α/2)] and phase
  ±2 atan(α/2).

Margins exist only where the closed loop is stable; where it is not, the result says so and
reports the number of unstable open-loop poles (|z| > 1) of A_0, which the Nyquist plot of a
stable closed loop encircles -1 that many times anticlockwise.

The robust flutter boundary: the highest q̄ ratio up to which, from the design point upward and
with the design fixed, the loop at the command meets MIL-F-9490D's margins as this project
applies them (GM ≥ 6 dB both ways and PM ≥ 45° at every speed; the standard's reduced
requirement at the limit speed is not modelled); where they fail at the design point already
there is no boundary and the result says what the loop misses there.  Its disk version: the
symmetric disk gain margin ≥ 6 dB (α ≥ 2/3, hence a disk phase margin ≥ 36.9°).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import cached_property

import numpy as np

from agents.certificate import closed_loop, gains_from_jacobian, linearize
from agents.controllers.interface import LinearizedController

GM_REQUIRED_DB = 6.0
PM_REQUIRED_DEG = 45.0
DISK_ALPHA_REQUIRED = 2.0 / 3.0  # symmetric disk gain margin of 6 dB
N_GRID = 800


@dataclass(frozen=True)
class Margins:
    """Loop-at-a-time margins at one break point (module docstring); None where none exists."""

    stable: bool
    unstable_open_loop_poles: int
    gain_margin_up_db: float | None
    gain_margin_down_db: float | None
    phase_margin_deg: float | None
    delay_margin_ms: float | None
    disk_alpha: float | None
    disk_gain_margin_db: float | None
    disk_phase_margin_deg: float | None
    phase_crossover_rad_s: tuple[float, ...] = ()
    gain_crossover_rad_s: tuple[float, ...] = ()
    note: str = ""

    @property
    def meets_mil_spec(self) -> bool:
        """GM ≥ 6 dB both ways and PM ≥ 45° (MIL-F-9490D); a margin that does not exist in a
        stable loop (no crossover) is infinite."""
        return not shortfall(self)

    @property
    def meets_disk(self) -> bool:
        return bool(self.stable and _ge(self.disk_alpha, DISK_ALPHA_REQUIRED))

    def to_json(self) -> dict:
        d = asdict(self)
        d["phase_crossover_rad_s"] = list(self.phase_crossover_rad_s)
        d["gain_crossover_rad_s"] = list(self.gain_crossover_rad_s)
        d["meets_mil_spec"] = self.meets_mil_spec
        d["meets_disk_6db"] = self.meets_disk
        return d


def _ge(x, req) -> bool:
    """x ≥ req, None (no crossover: an infinite margin) included."""
    return x is None or x >= req


@dataclass(frozen=True, eq=False)
class BrokenLoop:
    """A_0, b, c of a loop broken at one signal, and the sampling step."""

    A0: np.ndarray
    b: np.ndarray  # (n,)
    c: np.ndarray  # (n,)
    dt: float

    @cached_property
    def _schur(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A_0 = U T Uᴴ (complex Schur form: backward stable where A_0 is defective, as the
        padded and bookkeeping states make it), with Uᴴ b and c U."""
        import scipy.linalg

        T, U = scipy.linalg.schur(self.A0.astype(complex), output="complex")
        return T, U.conj().T @ self.b, self.c @ U

    def response(self, omega: np.ndarray) -> np.ndarray:
        """L(e^{iω dt}) at the frequencies ``omega`` (rad/s): one back substitution in the
        Schur form, all frequencies at once."""
        T, bt, ct = self._schur
        z = np.exp(1j * np.atleast_1d(np.asarray(omega, dtype=float)) * self.dt)
        n = T.shape[0]
        x = np.empty((z.size, n), dtype=complex)
        for i in range(n - 1, -1, -1):
            x[:, i] = (bt[i] + x[:, i + 1:] @ T[i, i + 1:]) / (z - T[i, i])
        return -(x @ ct)

    def closed_loop_stable(self, k: float = 1.0, phase: float = 0.0) -> bool:
        """Whether A_0 + k e^{iφ} b c is stable (|μ| < 1)."""
        A = self.A0 + k * np.exp(1j * phase) * np.outer(self.b, self.c)
        return bool(np.abs(np.linalg.eigvals(A)).max() < 1.0)

    def to_control(self):
        """The loop as a python-control discrete state space (L = -c (zI - A_0)⁻¹ b)."""
        import control

        n = self.A0.shape[0]
        return control.ss(self.A0, self.b.reshape(n, 1), -self.c.reshape(1, n), 0.0, self.dt)


def command_loop(core, cond, lin: LinearizedController) -> BrokenLoop:
    """The loop broken at the actuator command (module docstring)."""
    N = core.n_plant
    Acl = closed_loop(core, cond, lin)
    gx, gd, gp = gains_from_jacobian(core, lin.D[0])
    n = Acl.shape[0]
    c = np.zeros(n)
    c[:N] = gx
    c[N], c[N + 1] = gd, gp
    if lin.n_states:
        c[N + 2:] = core.command_scale * lin.C[0]
    S_d, S_u, R_d, R_u, A_d, A_u = core.actuator.small_signal()
    b = np.zeros(n)
    b[:N] = (cond.Gamma * S_u + cond.Gamma_r * R_u)[:N]
    b[N] = A_u
    return BrokenLoop(Acl - np.outer(b, c), b, c, core.dt)


def sensor_loop(core, cond, lin: LinearizedController, i: int, Acl: np.ndarray | None = None) -> BrokenLoop:
    """The loop broken at accelerometer (observation entry) ``i`` (module docstring); ``Acl``: the
    closed loop already formed."""
    N = core.n_plant
    Acl = closed_loop(core, cond, lin) if Acl is None else Acl
    n = Acl.shape[0]
    unit = core.obs_map.unit[i]
    c = np.zeros(n)
    c[:N] = core.obs_map.C[i]
    S_d, S_u, R_d, R_u, A_d, A_u = core.actuator.small_signal()
    du = core.command_scale * lin.D[0, i] / unit
    b = np.zeros(n)
    b[:N] = (cond.Gamma * S_u + cond.Gamma_r * R_u)[:N] * du
    b[N] = A_u * du
    if lin.n_states:
        b[N + 2:] = lin.B[:, i] / unit
    return BrokenLoop(Acl - np.outer(b, c), b, c, core.dt)


def _crossings(f, omega: np.ndarray, values: np.ndarray, iterations: int = 40) -> np.ndarray:
    """Roots of f (vectorised over frequencies) in the grid's sign changes, by bisection of
    every bracket at once (``iterations`` halvings: 10⁻¹² of a grid step)."""
    s = np.sign(values)
    j = np.flatnonzero(s[:-1] * s[1:] < 0)
    lo, hi = omega[j].copy(), omega[j + 1].copy()
    flo = values[j]
    for _ in range(iterations if j.size else 0):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        left = np.sign(fm) == np.sign(flo)
        lo, flo = np.where(left, mid, lo), np.where(left, fm, flo)
        hi = np.where(left, hi, mid)
    return 0.5 * (lo + hi)


def _peak(f, omega: np.ndarray, values: np.ndarray, top: int = 3, points: int = 101) -> float:
    """max f, refined on a fine grid between the neighbours of the ``top`` grid maxima."""
    best = float(values.max())
    for j in np.argsort(values)[-top:]:
        fine = np.linspace(omega[max(j - 1, 0)], omega[min(j + 1, omega.size - 1)], points)
        best = max(best, float(f(fine).max()))
    return best


def frequency_grid(loop: BrokenLoop, n_grid: int = N_GRID) -> np.ndarray:
    """``n_grid`` log-spaced frequencies from 0.01 rad/s to π/dt, and around every lightly
    damped pole of A_0 (|ln μ| dt⁻¹ = σ, ω = |arg μ| / dt, σ < 0.3 ω) 41 more across ω ± 4 σ,
    so that both crossings of a resonance peak are bracketed."""
    nyq = math.pi / loop.dt * (1 - 1e-9)
    base = np.geomspace(1e-2, nyq, n_grid)
    s = np.log(np.linalg.eigvals(loop.A0).astype(complex)[np.abs(np.linalg.eigvals(loop.A0)) > 1e-12]) / loop.dt
    extra = [w + 4 * abs(sg) * np.linspace(-1, 1, 41) for sg, w in zip(s.real, np.abs(s.imag))
             if 1e-2 < w < nyq and abs(sg) < 0.3 * w]
    grid = np.concatenate([base] + extra) if extra else base
    return np.unique(grid[(grid >= 1e-2) & (grid <= nyq)])


def margins(loop: BrokenLoop, n_grid: int = N_GRID) -> Margins:
    """The margins of the module docstring for one broken loop."""
    ol = int(np.sum(np.abs(np.linalg.eigvals(loop.A0)) > 1.0))
    if not loop.closed_loop_stable():
        return Margins(False, ol, None, None, None, None, None, None, None,
                       note=f"closed loop unstable: no margins ({ol} unstable open-loop poles)")
    omega = frequency_grid(loop, n_grid)
    L = loop.response(omega)
    wp = _crossings(lambda w: loop.response(w).imag, omega, L.imag)
    Lp = loop.response(wp)
    ks = list(1.0 / -Lp.real[Lp.real < 0])
    # the ends of the frequency axis are phase crossovers too where L is real and negative there
    for v in loop.response(np.array([0.0, math.pi / loop.dt])):
        if v.real < 0 and abs(v.imag) < 1e-12 * max(abs(v), 1.0):
            ks.append(1.0 / -v.real)
    up = min((k for k in ks if k > 1.0), default=None)
    down = max((k for k in ks if 0.0 < k < 1.0), default=None)
    wc = _crossings(lambda w: np.abs(loop.response(w)) - 1.0, omega, np.abs(L) - 1.0)
    Lc = loop.response(wc)
    lag = np.remainder(np.angle(Lc) + math.pi, 2 * math.pi)  # the clockwise rotation that takes L to -1
    pms = np.degrees(np.minimum(lag, 2 * math.pi - lag))
    delays = lag / wc
    alpha = 1.0 / _peak(lambda w: np.abs(1.0 / (1.0 + loop.response(w)) - 0.5), omega,
                        np.abs(1.0 / (1.0 + L) - 0.5))
    dgm = (1 + alpha / 2) / (1 - alpha / 2) if alpha < 2 else math.inf
    return Margins(True, ol, None if up is None else 20 * math.log10(up), None if down is None else
                   20 * math.log10(down), float(pms.min()) if pms.size else None,
                   1e3 * float(delays.min()) if delays.size else None,
                   alpha, 20 * math.log10(dgm) if math.isfinite(dgm) else None, math.degrees(2 * math.atan(alpha / 2)),
                   tuple(float(w) for w in wp), tuple(float(w) for w in wc),
                   note="" if pms.size else "no gain crossover: phase and delay margins infinite")


def output_disk_margin(core, cond, lin: LinearizedController, n_grid: int = N_GRID,
                       loops: list[BrokenLoop] | None = None) -> float | None:
    """The multi-loop output disk margin of a law on the accelerometers: every accelerometer's
    loop broken at once, L_o(z) = -C_y (zI - A_0)⁻¹ B_y (ns × ns), α = 1 / max_ω σ̄(S_o - I/2)
    with S_o = (I + L_o)⁻¹ (simultaneous independent perturbations, unstructured: a lower bound
    on the loop-at-a-time margins); None where the closed loop is unstable.  ``loops``: the
    accelerometer loops already broken (:func:`sensor_loop`)."""
    import scipy.linalg

    if loops is None:
        Acl = closed_loop(core, cond, lin)
        loops = [sensor_loop(core, cond, lin, i, Acl) for i in range(core.obs_map.C.shape[0])]
    else:
        Acl = loops[0].A0 + np.outer(loops[0].b, loops[0].c)
    B = np.stack([lp.b for lp in loops], axis=1)
    Cy = np.stack([lp.c for lp in loops], axis=0)
    A0 = Acl - B @ Cy
    if np.abs(np.linalg.eigvals(Acl)).max() >= 1.0:
        return None
    T, U = scipy.linalg.schur(A0.astype(complex), output="complex")
    bt, ct = U.conj().T @ B, Cy @ U
    omega = frequency_grid(BrokenLoop(A0, B[:, 0], Cy[0], core.dt), n_grid)
    z = np.exp(1j * omega * core.dt)
    n, m = T.shape[0], B.shape[1]
    x = np.empty((z.size, n, m), dtype=complex)
    for i in range(n - 1, -1, -1):
        x[:, i, :] = (bt[i][None, :] + np.einsum("j,fjk->fk", T[i, i + 1:], x[:, i + 1:, :])) / (z - T[i, i])[:, None]
    Lo = -np.einsum("ij,fjk->fik", ct, x)
    S = np.linalg.inv(np.eye(m)[None] + Lo) - 0.5 * np.eye(m)[None]
    return 1.0 / float(np.linalg.svd(S, compute_uv=False)[:, 0].max())


def law_margins(policy, core, cond=None, sensors: bool = True) -> dict:
    """Margins of a law on ``core`` at ``cond`` (default copy 0's): at the command, and for a law
    on the ``sensors`` observation at each accelerometer; "not linearisable" where the law has
    no linearisation."""
    cond = core.cond[0] if cond is None else cond
    try:
        lin = linearize(policy, core.obs_dim)
    except (NotImplementedError, TypeError, ValueError) as exc:
        return {"note": f"no margins: not linearisable ({exc})"}
    out = {"command": margins(command_loop(core, cond, lin)).to_json()}
    if sensors and core.obs_map.mode == "sensors":
        Acl = closed_loop(core, cond, lin)
        loops = [sensor_loop(core, cond, lin, i, Acl) for i in range(core.obs_map.C.shape[0])]
        out["sensors"] = [margins(lp).to_json() for lp in loops]
        out["output_disk_alpha"] = output_disk_margin(core, cond, lin, loops=loops)
    return out


def shortfall(m: Margins, disk: bool = False) -> str:
    """What a loop misses of the requirement, e.g. "gain margin up 0.6 dB, phase margin 13 deg"
    ('' where it meets it; "unstable" where the loop is)."""
    if not m.stable:
        return "unstable"
    if disk:
        return "" if m.meets_disk else f"disk α {m.disk_alpha:.3f} (needs {DISK_ALPHA_REQUIRED:.3f})"
    miss = []  # the requirement of Margins.meets_mil_spec, item by item
    if not _ge(m.gain_margin_up_db, GM_REQUIRED_DB):
        miss.append(f"gain margin up {m.gain_margin_up_db:.1f} dB")
    if not _ge(None if m.gain_margin_down_db is None else -m.gain_margin_down_db, GM_REQUIRED_DB):
        miss.append(f"gain margin down {-m.gain_margin_down_db:.1f} dB")
    if not _ge(m.phase_margin_deg, PM_REQUIRED_DEG):
        miss.append(f"phase margin {m.phase_margin_deg:.0f} deg")
    return ", ".join(miss)


def margin_curve(policy, core, mach: float, ratios, tol: float = 0.005, design_ratio: float | None = None) -> dict:
    """The loop margins at the command over the q̄ ratios ``ratios`` (the law linearised once,
    its design fixed), and the robust boundaries read from them (module docstring): from
    ``design_ratio`` (default the lowest ratio) upward, the last ratio that meets the
    requirement before the first that does not, refined by bisection to ``tol``; the last ratio
    where none fails.  Where the requirement fails at ``design_ratio`` already the boundary is
    None and ``robust_mil_status`` / ``robust_disk_status`` say what it misses there ("not met at
    the design point: …"); otherwise they read "met up to R"."""
    lin = linearize(policy, core.obs_dim)

    def at(r: float) -> Margins:
        return margins(command_loop(core, core.condition(mach, float(r)), lin))

    rs = [float(r) for r in sorted(ratios)]
    ms = [at(r) for r in rs]
    out = {"qbar_ratio": rs, **{k: [getattr(m, k) for m in ms] for k in (
        "stable", "gain_margin_up_db", "gain_margin_down_db", "phase_margin_deg", "delay_margin_ms", "disk_alpha")}}
    if design_ratio is not None:  # the boundary is read from the design point upward
        d = float(design_ratio)
        up = [(r, m) for r, m in zip(rs, ms) if r > d + 1e-12]
        rs, ms = [d] + [r for r, _ in up], [at(d)] + [m for _, m in up]
    for kind, ok in (("mil", lambda m: m.meets_mil_spec), ("disk", lambda m: m.meets_disk)):
        key, status = f"robust_{kind}_boundary_ratio", f"robust_{kind}_status"
        passed = [ok(m) for m in ms]
        if not passed[0]:
            out[key] = None
            where = "the design point" if design_ratio is not None else f"q̄/q̄_F = {rs[0]:g}"
            out[status] = f"not met at {where}: {shortfall(ms[0], disk=kind == 'disk')}"
            continue
        j = passed.index(False) if False in passed else len(rs)
        if j == len(rs):
            out[key] = rs[-1]
            out[status] = f"met up to {rs[-1]:.3g} (the end of the range)"
            continue
        a, b = rs[j - 1], rs[j]
        while b - a > tol:
            mid = 0.5 * (a + b)
            a, b = (mid, b) if ok(at(mid)) else (a, mid)
        out[key] = a
        out[status] = f"met up to {a:.3g}"
    out["requirement"] = (f"MIL-F-9490D: gain margin >= {GM_REQUIRED_DB:g} dB both ways and phase margin >= "
                          f"{PM_REQUIRED_DEG:g} deg; disk: symmetric disk gain margin >= {GM_REQUIRED_DB:g} dB")
    return out


def robust_boundary(policy, core, mach: float, lo: float = 1.0, hi: float = 5.0, step: float = 0.05,
                    tol: float = 0.005) -> dict:
    """:func:`margin_curve`'s robust boundaries over the ratios lo, lo + step, … hi."""
    c = margin_curve(policy, core, mach, np.round(np.arange(lo, hi + step / 2, step), 6), tol)
    keys = ("robust_mil_boundary_ratio", "robust_disk_boundary_ratio")
    return {**{k: c[k] for k in keys}, "range": [lo, hi]}
