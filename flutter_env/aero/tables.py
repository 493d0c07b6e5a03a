"""The generalised aerodynamic force tables, the common currency of the pipeline."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flutter_env._validate import check_array_finite, check_k_table, check_mach, check_positive


@dataclass(frozen=True, eq=False)
class AeroTables:
    """Generalised aerodynamic forces at tabulated reduced frequencies k = ω b_ref / U.

    The generalised force on the n modal equations M q̈ + K q = f is

        f = q̄ [Q_hh(ik) q + Q_hd(ik) δ + Q_hg(ik) w_g / U]

    with q̄ = ½ ρ U² (Pa), δ the control-surface rotation (rad, trailing edge down
    positive), w_g the vertical gust velocity (m/s, upward positive) referred to the
    gust reference point x_ref (the root leading edge), time convention e^{+iωt}.

    Shapes: ``k_reduced`` (nk,), ``Q_hh`` (nk, n, n), ``Q_hd`` (nk, n, 1), ``Q_hg`` (nk, n, 1).
    """

    mach: float
    k_reduced: np.ndarray
    b_ref: float
    Q_hh: np.ndarray
    Q_hd: np.ndarray
    Q_hg: np.ndarray
    method: str = "dlm"

    def __post_init__(self) -> None:
        check_mach(self.mach)
        check_k_table(self.k_reduced)
        check_positive("b_ref", self.b_ref, "m")
        nk = np.asarray(self.k_reduced).size
        for name in ("Q_hh", "Q_hd", "Q_hg"):
            arr = getattr(self, name)
            if arr.shape[0] != nk:
                raise ValueError(f"{name} has {arr.shape[0]} k entries, k_reduced has {nk}")
            check_array_finite(name, arr)

    @property
    def n_modes(self) -> int:
        return int(self.Q_hh.shape[1])

    def full(self) -> np.ndarray:
        """All columns side by side: [Q_hh | Q_hd | Q_hg], (nk, n, n + 2)."""
        return np.concatenate([self.Q_hh, self.Q_hd, self.Q_hg], axis=2)

    def interpolate(self, k: float) -> np.ndarray:
        """[Q_hh | Q_hd | Q_hg] at any k in the table's range by cubic splines on the real and
        imaginary parts (used by the p-k method, which needs no rational fit)."""
        from scipy.interpolate import CubicSpline

        kt = np.asarray(self.k_reduced)
        if k < 0 or k > kt[-1] * (1 + 1e-9):
            raise ValueError(f"k = {k:.4g} lies outside the tabulated range [0, {kt[-1]:g}]")
        cache = _SPLINES.get(id(self))
        if cache is None or cache[0] is not self:
            data = self.full()
            cache = (self, CubicSpline(kt, data.real, axis=0), CubicSpline(kt, data.imag, axis=0))
            _SPLINES[id(self)] = cache
        return cache[1](k) + 1j * cache[2](k)


_SPLINES: dict[int, tuple] = {}
