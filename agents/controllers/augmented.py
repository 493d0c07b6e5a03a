"""Learned laws that read more than the present observation: a history of observations and
actions (memory), and a residual on a classical law (a hybrid).

History of length k ≥ 2 on an observation o of m entries: the policy π reads

    f_t = [o_t, z_t],   z_t = [o_{t-1}, …, o_{t-k+1}, a_{t-1}, …, a_{t-k+1}]   (zero at an episode's start)

and the law's state is z ((k − 1)(m + 1) entries a copy).  Residual on a base law b with
authority ε (a fraction of the command scale):

    f_t = [o_t, a_b,t],   a_t = clip(a_b,t + ε π(f_t), −1, 1),

the base law's own memory (its Kalman filter) being the law's state.  Linearised at the trim
point with J = ∂π/∂f (the policy's own linearisation): for the history,
a_t = J_0 o_t + J_z z_t and z_{t+1} is the shift of z_t with o_t and a_t put in front; for the
residual on the base's (A_b, B_b, C_b, D_b), with J = [J_o, J_a],
A_c = A_b, B_c = B_b, C_c = (1 + ε J_a) C_b, D_c = (1 + ε J_a) D_b + ε J_o.

The same feature map serves training (:class:`agents.learners.augment_env.AugmentedVecEnv`)
and evaluation (:class:`HistoryLaw`, :class:`ResidualLaw`), so a policy sees at evaluation
what it saw while learning.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from agents.controllers.interface import Controller, LinearizedController, fresh_rows
from flutter_env._validate import FlutterInputError, check_choice, check_count, check_range
from flutter_env.envs.view import law_view

#: the longest history a law may keep (observations)
HISTORY_MAX = 16
#: the classical laws a residual may be built on (registered names) and the observation each reads
RESIDUAL_BASES = {"lqg-gust": "sensors", "h2-gust": "partial", "lqg-sensors": "sensors", "lqr-partial": "partial",
                  "lqr-full": "full"}


@dataclass(frozen=True)
class Augmentation:
    """What a learned law reads besides its observation (module docstring): ``history`` k in
    [1, HISTORY_MAX] (1: the present observation only), or ``residual`` a base law of
    :data:`RESIDUAL_BASES` with ``authority`` ε in (0, 1]; not both."""

    history: int = 1
    residual: str | None = None
    authority: float = 0.25

    def __post_init__(self) -> None:
        check_count("history", self.history)
        if self.history > HISTORY_MAX:
            raise FlutterInputError(f"history must be an integer in [1, {HISTORY_MAX}], got {self.history!r}")
        if self.residual is not None:
            check_choice("residual", self.residual, tuple(RESIDUAL_BASES))
            if self.history > 1:
                raise FlutterInputError(f"history {self.history} and residual {self.residual!r} cannot be combined: "
                                        "choose one")
        object.__setattr__(self, "authority", check_range("authority", self.authority, 0.0, 1.0, low_open=True))

    @property
    def active(self) -> bool:
        return self.history > 1 or self.residual is not None

    def features_dim(self, obs_dim: int) -> int:
        """The policy's input size on an observation of ``obs_dim`` entries."""
        if self.residual is not None:
            return obs_dim + 1
        return self.history * obs_dim + self.history - 1

    def memory_dim(self, obs_dim: int) -> int:
        """Entries of the history memory z a copy (0 without history)."""
        return (self.history - 1) * (obs_dim + 1)

    def to_data(self) -> dict | None:
        """The run configuration's ``augmentation`` entry (None: a plain law)."""
        return asdict(self) if self.active else None

    @property
    def slug(self) -> str:
        """The family-name suffix: ``hK`` for a history, ``residual-BASE`` (``@ε`` where ε is
        not the default) for a residual, '' for a plain law (:meth:`parse`'s inverse)."""
        if self.residual is not None:
            return f"residual-{self.residual}" + ("" if self.authority == 0.25 else f"@{self.authority:g}")
        return f"h{self.history}" if self.history > 1 else ""

    @classmethod
    def parse(cls, text: str) -> "Augmentation":
        """``hK`` (a history of K), ``residual-BASE`` or ``residual-BASE@EPS``; '' a plain law."""
        t = str(text).strip()
        try:
            if t.startswith("residual-"):
                base, _, eps = t[len("residual-"):].partition("@")
                return cls(residual=base, authority=float(eps) if eps else 0.25)
            if t.startswith("h") and t[1:].isdigit():
                return cls(history=int(t[1:]))
            if not t:
                return cls()
        except ValueError:
            pass
        raise FlutterInputError(f"augmentation {text!r}: expected hK (a history of K observations, K in [2, "
                                f"{HISTORY_MAX}]) or residual-BASE[@AUTHORITY] (BASE one of "
                                f"{', '.join(RESIDUAL_BASES)})")

    @classmethod
    def from_data(cls, data) -> "Augmentation":
        if data is None:
            return cls()
        if not isinstance(data, dict) or not set(data) <= {"history", "residual", "authority"}:
            raise FlutterInputError(f"augmentation must be a mapping of history, residual, authority, got {data!r}")
        return cls(**data)


def history_features(z: np.ndarray, o: np.ndarray) -> np.ndarray:
    """f = [o, z] (module docstring), rows of copies."""
    return np.concatenate([o, z], axis=1)


def history_advance(z: np.ndarray, o: np.ndarray, a: np.ndarray, k: int) -> np.ndarray:
    """z_{t+1} from z_t, o_t (n × m) and the applied a_t (n × 1): each part shifted by one, the
    newest in front, the oldest dropped."""
    m = o.shape[1]
    obs, act = z[:, :(k - 1) * m], z[:, (k - 1) * m:]
    return np.concatenate([o, obs[:, :(k - 2) * m], a, act[:, :k - 2]], axis=1)


def history_linearization(J: np.ndarray, k: int, m: int) -> LinearizedController:
    """(A_c, B_c, C_c, D_c) of a history law whose policy has the Jacobian ``J`` (1 × (km + k − 1))
    at the trim point: the module docstring's shift with a_t = J_0 o_t + J_z z_t."""
    J = np.asarray(J, dtype=np.float64).reshape(1, -1)
    J0, Jz = J[:, :m], J[:, m:]
    nz = (k - 1) * (m + 1)
    A, B = np.zeros((nz, nz)), np.zeros((nz, m))
    no = (k - 1) * m  # z's observation part, then its action part
    B[:m] = np.eye(m)  # the newest observation
    A[m:no, :no - m] = np.eye(no - m)  # the older ones shifted
    A[no] = Jz[0]  # the newest action a_t = J_0 o_t + J_z z_t
    B[no] = J0[0]
    A[no + 1:, no:nz - 1] = np.eye(k - 2)
    return LinearizedController(A=A, B=B, C=Jz.copy(), D=J0.copy())


def _rows(observation) -> tuple[np.ndarray, bool]:
    o = np.asarray(observation, dtype=np.float64)
    return np.atleast_2d(o), o.ndim == 1


class _Augmented(Controller):
    """What both kinds share: the policy, its name, its observation and the size check."""

    def __init__(self, policy, augmentation: Augmentation, name: str | None = None):
        self.policy = policy
        self.augmentation = augmentation
        self.name = name or getattr(policy, "name", "learned")
        self.path = getattr(policy, "path", None)

    @property
    def observation(self) -> str:
        return self.policy.observation

    @property
    def env_kwargs(self) -> dict:
        return self.policy.env_kwargs

    def check_size(self, obs_dim: int) -> None:
        """The policy's input size against this observation's (a law on an observation it was
        not trained for is refused here, before any episode)."""
        want = self.augmentation.features_dim(obs_dim)
        have = int(self.policy.obs_mean.size)
        if have != want:
            raise FlutterInputError(
                f"law {self.name!r}: its policy reads {have} entries, but {self.augmentation.to_data()} on this "
                f"{obs_dim}-entry {self.observation!r} observation makes {want}: it was trained for another "
                "observation")


class HistoryLaw(_Augmented):
    """A policy on the last k observations and actions (module docstring)."""

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        o, single = _rows(observation)
        n, m = o.shape
        k = self.augmentation.history
        z = fresh_rows(state, episode_start, n, (k - 1) * (m + 1))
        a, _ = self.policy.predict(history_features(z, o).astype(np.float32))
        a = np.clip(np.asarray(a, dtype=np.float32).reshape(n, 1), -1.0, 1.0)  # the applied command
        z = history_advance(z, o, a.astype(np.float64), k)
        return (a[0] if single else a), (z[0] if single else z)

    def for_env(self, env) -> "HistoryLaw":
        self.check_size(law_view(env).obs_dim)
        return self

    def linearize(self, obs_dim: int) -> LinearizedController:
        k = self.augmentation.history
        J = self.policy.linearize(self.augmentation.features_dim(obs_dim)).D
        return history_linearization(J, k, obs_dim)


class ResidualLaw(_Augmented):
    """A bounded learned correction on a base law (module docstring); ``base`` the base law
    bound to the environment, its memory the law's state."""

    def __init__(self, policy, augmentation: Augmentation, base: Controller, name: str | None = None):
        super().__init__(policy, augmentation, name)
        if getattr(base, "name", augmentation.residual) != augmentation.residual:
            raise FlutterInputError(f"law {self.name!r} was trained on base law {augmentation.residual!r}, "
                                    f"not {base.name!r}")
        self.base = base

    @property
    def observation(self) -> str:
        return self.base.observation

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        o, single = _rows(observation)
        n = o.shape[0]
        ab, xb = self.base.predict(o, state=state, episode_start=episode_start)
        ab = np.asarray(ab, dtype=np.float64).reshape(n, 1)
        r, _ = self.policy.predict(np.concatenate([o, ab], axis=1).astype(np.float32))
        a = residual_command(ab, np.asarray(r, dtype=np.float64).reshape(n, 1), self.augmentation.authority)
        return (a[0] if single else a), (xb[0] if single and xb is not None and np.ndim(xb) == 2 else xb)

    def for_env(self, env) -> "ResidualLaw":
        view = law_view(env)
        self.check_size(view.obs_dim)
        return ResidualLaw(self.policy, self.augmentation, self.base.for_env(view), self.name)

    def linearize(self, obs_dim: int) -> LinearizedController:
        b = self.base.linearize(obs_dim)
        J = self.policy.linearize(obs_dim + 1).D
        eps = self.augmentation.authority
        g = 1.0 + eps * float(J[0, -1])
        return LinearizedController(A=b.A, B=b.B, C=g * b.C, D=g * b.D + eps * J[:, :obs_dim])


def residual_command(base_action: np.ndarray, correction: np.ndarray, authority: float) -> np.ndarray:
    """a = clip(a_b + ε r, −1, 1) as float32 rows."""
    return np.clip(base_action + authority * correction, -1.0, 1.0).astype(np.float32)


def augment_law(policy, augmentation: Augmentation, base: Controller | None = None, name: str | None = None):
    """The law of a policy trained with ``augmentation``: the policy itself when plain, else
    its history or residual law (``base`` the residual's base law, designed for the wing)."""
    if not augmentation.active:
        return policy
    if augmentation.residual is not None:
        if base is None:
            raise FlutterInputError(f"law {name or policy.name!r} is a residual on {augmentation.residual!r}: "
                                    "its base law is needed to load it")
        return ResidualLaw(policy, augmentation, base, name)
    return HistoryLaw(policy, augmentation, name)
