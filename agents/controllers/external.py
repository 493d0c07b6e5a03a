"""Bring your own law: any linear time-invariant system on the observation, from a file.

The file (``.npz`` or MATLAB ``.mat``, data only: nothing in it runs) holds

    A (n × n), B (n × m), C (1 × n), D (1 × m),  observation  ('full' | 'partial' | 'sensors'),
    dt (s; optional: absent or 0 for a continuous law)

on the observation o (its m entries in SI units, :class:`flutter_env.envs.dynamics.ObservationMap`)
giving the commanded deflection δ_cmd (rad):

    x_{k+1} = A x_k + B o_k,    δ_cmd,k = C x_k + D o_k,    a_k = clip(δ_cmd,k / δ_c, -1, 1)

with δ_c the environment's command scale.  A continuous law (ẋ = A x + B o, δ_cmd = C x + D o)
is discretised by Tustin's rule at the environment's step; a sampled one must have its step.
Designed once, it is checked once: its small-signal loop with the wing at the protocol's design
point (:func:`agents.certificate.certify`) must be stable, else the file is refused.
``flutter_env.plant`` gives the plant such a law is designed on.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import scipy.io
from scipy.io.matlab import MatReadError

from agents.certificate import certify
from agents.controllers.interface import Controller, LinearizedController, lti_linearization, lti_predict
from flutter_env._validate import FlutterInputError
from flutter_env.config import OBSERVATIONS
from flutter_env.envs.core import FlutterCore
from flutter_env.envs.view import law_view

#: the largest controller order a file may carry (the wing's sampled plant has about 30 states)
MAX_ORDER = 400
FILE_KINDS = (".npz", ".mat")


#: the members a law file holds, and nothing else
MEMBERS = ("A", "B", "C", "D", "observation", "dt")
#: the largest law file, and the most entries a member may declare (A at MAX_ORDER states)
MAX_FILE_BYTES = 64 * 2**20
MAX_ENTRIES = MAX_ORDER * MAX_ORDER
#: the longest observation name a file may carry
MAX_NAME = 16


def _check_declared(p: Path, name: str, shape: tuple, kind: str, text_length: int = 0) -> None:
    """Refuse a member from what its header declares, before its data are read: unknown,
    complex, not numbers (or, for ``observation``, not text), or too large."""
    if name not in MEMBERS:
        raise FlutterInputError(f"statespace file {p}: unknown member {name!r}; a law file holds only "
                                f"{', '.join(MEMBERS)}")
    entries = int(np.prod(shape, dtype=np.float64)) if len(shape) else 1
    if name == "observation":
        if kind not in "US" or entries > 1 or text_length > MAX_NAME:
            raise FlutterInputError(f"statespace file {p}: observation must be one text, one of "
                                    f"{', '.join(OBSERVATIONS)}")
        return
    if kind == "c":
        raise FlutterInputError(f"statespace file {p}: {name} is complex; a law's matrices and dt are real")
    if kind not in "fiu":
        raise FlutterInputError(f"statespace file {p}: {name} is not a real number array (dtype kind {kind!r})")
    if len(shape) > 2 or entries > (1 if name == "dt" else MAX_ENTRIES):
        raise FlutterInputError(f"statespace file {p}: {name} declares shape {tuple(shape)}; at most 2-D and "
                                f"{1 if name == 'dt' else MAX_ENTRIES} entries ({MAX_ORDER} states at most)")


def _read_npz(p: Path) -> dict:
    """An ``.npz`` law file's members, each refused from its ``.npy`` header (shape, dtype)
    before its data are decompressed; no pickle is ever read."""
    out = {}
    with zipfile.ZipFile(p) as z:
        for info in z.infolist():
            name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
            if name in out:
                raise FlutterInputError(f"statespace file {p}: member {name!r} twice")
            with z.open(info) as f:
                version = np.lib.format.read_magic(f)
                if version not in ((1, 0), (2, 0)):
                    raise ValueError(f"member {name!r}: .npy format version {version}")
                read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
                shape, _, dtype = read(f)
                _check_declared(p, name, shape, dtype.kind, dtype.itemsize // (4 if dtype.kind == "U" else 1))
                out[name] = np.lib.format.read_array(z.open(info), allow_pickle=False)
    return out


def _read_mat(p: Path) -> dict:
    """A MATLAB ``.mat`` law file's members, each refused from the file's directory
    (``scipy.io.whosmat``: name, shape, class) before its data are read."""
    try:
        listing = scipy.io.whosmat(p)
    except NotImplementedError:
        raise FlutterInputError(f"statespace file {p}: a MATLAB v7.3 (HDF5) file; save it with -v7") from None
    kinds = {"double": "f", "single": "f", "char": "U",
             **{f"{s}int{b}": "i" for s in ("", "u") for b in (8, 16, 32, 64)}}
    for name, shape, cls in listing:
        text = cls == "char"
        _check_declared(p, name, (1,) if text else tuple(shape), kinds.get(cls, "O"),
                        int(np.prod(shape)) if text else 0)
    raw = scipy.io.loadmat(p, variable_names=[n for n, _, _ in listing])
    raw = {k: v for k, v in raw.items() if not k.startswith("__")}
    for k, v in raw.items():
        if np.iscomplexobj(v):
            raise FlutterInputError(f"statespace file {p}: {k} is complex; a law's matrices and dt are real")
    return raw


def read_statespace(path: str | Path) -> dict:
    """The arrays and observation of a law file (module docstring), checked: a one-line error
    names the file and what is wrong; sizes and types are checked from the file's headers
    before any member is decompressed."""
    p = Path(path).expanduser()
    if p.suffix not in FILE_KINDS:
        raise FlutterInputError(f"statespace file {p}: must end in {' or '.join(FILE_KINDS)}")
    if not p.is_file():
        raise FlutterInputError(f"statespace file not found: {p}")
    if p.stat().st_size > MAX_FILE_BYTES:
        raise FlutterInputError(f"statespace file {p}: {p.stat().st_size} bytes, more than the "
                                f"{MAX_FILE_BYTES} allowed")
    try:
        raw = _read_npz(p) if p.suffix == ".npz" else _read_mat(p)
    except FlutterInputError:
        raise
    except (OSError, ValueError, EOFError, RuntimeError, NotImplementedError, TypeError, KeyError, IndexError,
            zipfile.BadZipFile, MatReadError) as exc:  # damaged, truncated, encrypted, another format
        raise FlutterInputError(f"statespace file {p}: not a readable {p.suffix} file ({exc})") from None
    missing = [k for k in ("A", "B", "C", "D", "observation") if k not in raw]
    if missing:
        raise FlutterInputError(f"statespace file {p}: missing {', '.join(missing)} (needs A, B, C, D, observation)")
    obs = np.asarray(raw["observation"]).ravel()
    obs = str(obs[0]).strip() if obs.size == 1 else ""
    if obs not in OBSERVATIONS:
        raise FlutterInputError(f"statespace file {p}: observation must be one of {', '.join(OBSERVATIONS)}, "
                                f"got {raw['observation']!r}")
    mats = {}
    for k in "ABCD":
        try:
            M = np.atleast_2d(np.asarray(raw[k], dtype=np.float64))
        except (TypeError, ValueError):
            raise FlutterInputError(f"statespace file {p}: {k} is not a real matrix") from None
        if M.ndim != 2 or not np.all(np.isfinite(M)):
            raise FlutterInputError(f"statespace file {p}: {k} must be a finite 2-D matrix, got shape {M.shape}")
        mats[k] = M
    n, m = mats["A"].shape[0], mats["D"].shape[1]
    if mats["A"].size == 0:  # a static law: MATLAB stores [] as 0 × 0
        mats["A"], mats["B"], mats["C"] = np.zeros((0, 0)), np.zeros((0, m)), np.zeros((1, 0))
        n = 0
    want = {"A": (n, n), "B": (n, m), "C": (1, n), "D": (1, m)}
    bad = [f"{k} {mats[k].shape} (want {want[k]})" for k in "ABCD" if mats[k].shape != want[k]]
    if bad:
        raise FlutterInputError(f"statespace file {p}: inconsistent shapes: {', '.join(bad)}; one output, "
                                f"{n} states from A, {m} observation entries from D")
    if n > MAX_ORDER:
        raise FlutterInputError(f"statespace file {p}: {n} states, more than the {MAX_ORDER} allowed")
    dt = float(np.asarray(raw.get("dt", 0.0)).ravel()[0]) if np.asarray(raw.get("dt", 0.0)).size else 0.0
    if not np.isfinite(dt) or dt < 0:
        raise FlutterInputError(f"statespace file {p}: dt must be 0 (continuous) or a step > 0 s, got {dt!r}")
    return {**mats, "observation": obs, "dt": dt, "path": str(p)}


def tustin(A, B, C, D, dt):
    """Tustin's discretisation of ẋ = A x + B o, y = C x + D o at step ``dt``."""
    n = A.shape[0]
    if n == 0:
        return A, B, C, D
    M = np.linalg.solve(np.eye(n) - 0.5 * dt * A, np.eye(n))
    Ad = M @ (np.eye(n) + 0.5 * dt * A)
    Bd = M @ B * dt
    Cd = C @ M
    Dd = D + 0.5 * dt * (C @ M @ B)
    return Ad, Bd, Cd, Dd


@dataclass(frozen=True, eq=False)
class StateSpaceLaw(Controller):
    """The law of the module docstring; :meth:`for_env` discretises it at the environment's
    step and reads its command scale and observation units."""

    name: str
    observation: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float = 0.0  # 0: continuous
    source: str = ""
    action_scale: float | None = None  # δ_c (bound)
    obs_unit: np.ndarray | None = None  # raw value of one unit of each observation entry (bound)
    #: a linear time-invariant law: its closed-loop flutter q̄ is the sampled loop's (controller fixed)
    linear_time_invariant = True

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def bound(self) -> bool:
        return self.action_scale is not None

    def for_env(self, env) -> "StateSpaceLaw":
        view = law_view(env)
        if view.obs_map.mode != self.observation:
            raise FlutterInputError(f"law {self.name!r} reads the {self.observation!r} observation, "
                                    f"the environment gives {view.obs_map.mode!r}")
        if self.D.shape[1] != view.obs_dim:
            raise FlutterInputError(f"law {self.name!r} ({self.source}): D has {self.D.shape[1]} columns, the "
                                    f"{self.observation!r} observation of {view.wing.name!r} has {view.obs_dim} "
                                    "entries")
        mats = (self.A, self.B, self.C, self.D)
        if self.dt == 0.0:
            mats = tustin(*mats, view.dt)
        elif abs(self.dt - view.dt) > 1e-12 * view.dt:
            raise FlutterInputError(f"law {self.name!r} ({self.source}): sampled at dt = {self.dt:g} s, the "
                                    f"environment steps {view.dt:g} s")
        A, B, C, D = mats
        return replace(self, A=A, B=B, C=C, D=D, dt=view.dt, action_scale=float(view.command_scale),
                       obs_unit=view.obs_map.unit.copy())

    def initial_state(self, n: int) -> np.ndarray:
        return np.zeros((n, self.n_states))

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """stable-baselines3-style ``(action, state)``; ``state`` the law's x per row, reset to
        0 where ``episode_start`` is set."""
        if not self.bound:
            raise FlutterInputError(f"law {self.name!r} must be bound to an environment first (for_env)")
        return lti_predict(self.A, self.B, self.C, self.D, self.obs_unit, self.action_scale, observation, state,
                           episode_start)

    def linearize(self, obs_dim: int) -> LinearizedController:
        """Exact (A_c, B_c, C_c, D_c) on the action and the environment's observation units."""
        if not self.bound:
            raise FlutterInputError(f"law {self.name!r} must be bound to an environment first (for_env)")
        return lti_linearization(self.A, self.B, self.C, self.D, self.obs_unit, self.action_scale)

    def as_dict(self) -> dict:
        return {"name": self.name, "observation": self.observation, "states": self.n_states, "dt_s": self.dt,
                "source": self.source}


def load_statespace(path: str | Path, name: str | None = None) -> StateSpaceLaw:
    """The unbound law of a file (module docstring)."""
    f = read_statespace(path)
    return StateSpaceLaw(name=name or f"statespace:{path}", observation=f["observation"], A=f["A"], B=f["B"],
                         C=f["C"], D=f["D"], dt=f["dt"], source=f["path"])


def check_stabilising(law: StateSpaceLaw, wing, mach: float, qbar_ratio: float, env_kwargs: dict) -> float:
    """max |μ| of the law's small-signal loop with the wing at (Mach, q̄ ratio); a loop that is not
    stable (≥ 1) refuses the file in one line."""
    core = FlutterCore(1, wing=wing, mach=mach, qbar_ratio=qbar_ratio, observation=law.observation, **env_kwargs)
    bound = law.for_env(core)
    cert = certify(bound, core, core.condition(mach, qbar_ratio))
    if not cert.max_abs_eig < 1.0:
        raise FlutterInputError(f"law {law.name!r} ({law.source}): its loop with {core.wing.name!r} at Mach "
                                f"{mach:g}, {qbar_ratio:g} × q̄_F is unstable (max |μ| = {cert.max_abs_eig:.6g} "
                                "≥ 1): not a stabilising design")
    return cert.max_abs_eig
