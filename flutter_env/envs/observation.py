"""What a law sees: the observation o = [C_o X, δ_k, δ̇_k] of a mode (full, partial, the
accelerometers), its reference scales (``obs_scale="unit"``) and its map on the loop's state."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flutter_env._validate import FlutterInputError, check_finite
from flutter_env.analysis.regulator import q0_design
from flutter_env.analysis.spectral import rms_lyapunov

OBS_BOUND = 1e9


@dataclass(frozen=True, eq=False)
class ObservationMap:
    """o = [C_o X, δ, δ̇] (module docstring) on X = [q, q̇, q̈(, the lag states of a fit with
    ``n_lags`` > 1)].  ``mode`` full: C_o = I (the whole plant state); partial: q̇, q̈; sensors:
    the vertical accelerations at the sensor points, rows ``sensor_rows`` (n_sensors × n_modes)
    applied to q̈."""

    mode: str
    n_modes: int
    sensor_rows: np.ndarray
    #: reference scale of each entry (``obs_scale="unit"``: o = raw / scale); None: SI units
    scale: np.ndarray | None = None
    #: lag roots of the plant's Roger fit (1: the paper's [q, q̇, q̈])
    n_lags: int = 1

    @property
    def n_plant(self) -> int:
        return (2 + self.n_lags) * self.n_modes

    @property
    def unit(self) -> np.ndarray:
        """The scale of each entry (ones in SI units): raw value = o × unit."""
        return np.ones(self.dim) if self.scale is None else self.scale

    @property
    def dim(self) -> int:
        n = self.n_modes
        return {"full": self.n_plant, "partial": 2 * n, "sensors": self.sensor_rows.shape[0]}[self.mode] + 2

    @property
    def C(self) -> np.ndarray:
        """C_o: the observation's plant part as a matrix on X."""
        n, N = self.n_modes, self.n_plant
        if self.mode == "full":
            return np.eye(N)
        if self.mode == "partial":
            return np.eye(N)[n:3 * n]
        C = np.zeros((self.sensor_rows.shape[0], N))
        C[:, 2 * n:3 * n] = self.sensor_rows
        return C

    def layout(self) -> list[int | None]:
        """Position of each plant state in the observation (None where absent)."""
        n, N = self.n_modes, self.n_plant
        if self.mode == "full":
            return list(range(N))
        if self.mode == "partial":
            return [None] * n + list(range(2 * n)) + [None] * (N - 3 * n)
        return [None] * N

    def observe(self, z: np.ndarray, delta: np.ndarray, rate: np.ndarray,
                noise: np.ndarray | None = None) -> np.ndarray:
        """Observations (n × dim, float32) of states ``z`` (n × ≥ N), plus measurement
        ``noise`` (n × dim) where given, clamped to ±OBS_BOUND."""
        n_modes = self.n_modes
        if self.mode == "sensors":
            core = z[:, 2 * n_modes:3 * n_modes] @ self.sensor_rows.T
        else:
            core = z[:, :self.n_plant] if self.mode == "full" else z[:, n_modes:3 * n_modes]
        k = core.shape[1]
        obs = np.empty((z.shape[0], k + 2), dtype=np.float32)
        obs[:, :k] = core
        obs[:, k] = delta
        obs[:, k + 1] = rate
        if noise is not None:
            obs += noise
        if self.scale is not None:
            obs /= self.scale
        np.minimum(obs, OBS_BOUND, out=obs)
        np.maximum(obs, -OBS_BOUND, out=obs)
        if np.isnan(obs.sum()):
            np.nan_to_num(obs, copy=False, nan=OBS_BOUND)
        return obs

    def observe_one(self, z: np.ndarray, delta: float, rate: float, noise: np.ndarray | None = None) -> np.ndarray:
        """:meth:`observe` of one state vector (the single environment's path: the same float32
        roundings, its bound check on Python floats, where a NaN makes the sum fail ``s == s``)."""
        n_modes = self.n_modes
        if self.mode == "sensors":
            vals = (self.sensor_rows @ z[2 * n_modes:3 * n_modes]).tolist()
        else:
            vals = (z[:self.n_plant] if self.mode == "full" else z[n_modes:3 * n_modes]).tolist()
        vals.append(float(delta))
        vals.append(float(rate))
        obs = np.array(vals, dtype=np.float32)
        if noise is not None:
            obs += noise
        if self.scale is not None:
            obs /= self.scale
        vals = obs.tolist()
        total = sum(vals)
        if not (total == total and -OBS_BOUND <= min(vals) and max(vals) <= OBS_BOUND):
            np.nan_to_num(obs, copy=False, nan=OBS_BOUND, posinf=OBS_BOUND, neginf=-OBS_BOUND)
            np.clip(obs, -OBS_BOUND, OBS_BOUND, out=obs)
        return obs


def observation_map(config, wing, n_modes: int, n_lags: int = 1) -> ObservationMap:
    """The :class:`ObservationMap` of a configuration on a wing (sensor points on its planform)
    whose plant's fit has ``n_lags`` lag roots."""
    if config.observation != "sensors":
        return ObservationMap(config.observation, n_modes, np.zeros((0, n_modes)), n_lags=n_lags)
    if not hasattr(wing, "planform"):
        raise FlutterInputError(f"wing {wing.name!r} has no planform to place accelerometers on; the 'sensors' "
                                "observation needs one (valid here: full, partial)")
    pf = wing.planform
    pts = []
    for cf, sf in config.sensor_points:
        y = check_finite("sensor span fraction", sf) * pf.semispan
        pts.append((float(pf.x_at(np.array([y]), cf)[0]), y))
    z, _ = wing.modes.evaluate(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))
    return ObservationMap("sensors", n_modes, np.asarray(z).T, n_lags=n_lags)


def observation_on_loop(obs_map: ObservationMap, dt: float, N: int) -> np.ndarray:
    """O with o_k = O [X_k, δ_k, δ_{k-1}] (X padded to N states with zeros on the extra ones;
    rows divided by the observation's scale)."""
    C = obs_map.C
    k = C.shape[0]
    O = np.zeros((k + 2, N + 2))
    O[:k, :C.shape[1]] = C
    O[k, N] = 1.0
    O[k + 1, N] = 1.0 / dt
    O[k + 1, N + 1] = -1.0 / dt
    return O / obs_map.unit[:, None]


def observation_scale(obs_map: ObservationMap, wing, model, qbar_ratio: float) -> np.ndarray:
    """Reference scale of each observation entry: its stationary rms per m/s of von Kármán gust
    (L = 762 m) with the ``lqr-partial`` law (Q = 0 LQR, displacement gains zeroed) at
    ``qbar_ratio`` × q̄_F, by the Lyapunov solve of the filter-augmented loop over the rms band
    (:func:`flutter_env.analysis.spectral.rms_lyapunov`); for q_i, q̇_i, q̈_i, each sensor's
    acceleration, δ and δ̇ as the observation holds them."""

    d = q0_design(model, qbar_ratio)
    n = obs_map.n_modes
    modal = None
    if obs_map.mode == "sensors":
        modal = {f"sensor{j + 1}": obs_map.sensor_rows[j] for j in range(obs_map.sensor_rows.shape[0])}
        names = [f"{m}_ddot" for m in modal]
    else:
        qs = [f"q{i + 1}" for i in range(n)]
        names = ([] if obs_map.mode == "partial" else qs) + [f"{q}_dot" for q in qs] + [f"{q}_ddot" for q in qs]
        if obs_map.mode == "full":
            names += [f"state{i}" for i in range(3 * n, obs_map.n_plant)]  # the lag states
    r = rms_lyapunov(d.ss, d.partial, names + ["delta", "delta_rate"], d.gust, d.band, modal)
    scale = np.asarray(r.rms, dtype=float)
    if np.any(~np.isfinite(scale)) or np.any(scale <= 0):
        raise FlutterInputError(f"obs_scale='unit': a reference rms is not positive ({scale.tolist()})")
    return scale
