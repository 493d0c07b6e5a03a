"""The controller interface every law implements.

A controller maps the environment's observation o (:class:`flutter_env.envs.dynamics.ObservationMap`)
to the action a ∈ [-1, 1] (the commanded deflection over the position limit), with
stable-baselines3's ``predict(observation, state, episode_start, deterministic) -> (action,
state)``; the state slot carries an observer's or a recurrent policy's memory and is reset
where ``episode_start`` is set.

``linearize(obs_dim)`` returns the controller's own small-signal state space at the trim
point (o = 0), on the action:

    x_c,{k+1} = A_c x_c,k + B_c o_k,     a_k = C_c x_c,k + D_c o_k,

from which :func:`agents.certificate.certify` closes the loop around the sampled wing.  A
memoryless law has no x_c (A_c is 0 × 0) and D_c = ∂a/∂o.  The default here takes D_c by
central differences of ``predict``; laws with an exact form override it.

``observation`` names the observation mode the law reads; ``for_env(env)`` returns the law
ready to act in one environment (a linear law reads that environment's layout and limit).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LinearizedController:
    """(A_c, B_c, C_c, D_c) of the module docstring."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @classmethod
    def static(cls, D: np.ndarray) -> "LinearizedController":
        D = np.asarray(D, dtype=np.float64).reshape(1, -1)
        return cls(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((1, 0)), D)

    @property
    def n_states(self) -> int:
        return self.A.shape[0]


def fresh_rows(state, episode_start, n: int, size: int) -> np.ndarray:
    """A law's per-copy state as an (n, size) float array (a copy; zeros where ``state`` is
    None), with the rows of the copies whose episode starts set to zero."""
    x = np.zeros((n, size)) if state is None else np.array(state, dtype=np.float64, copy=True).reshape(n, size)
    if episode_start is not None:
        x[np.asarray(episode_start, dtype=bool).reshape(n)] = 0.0
    return x


def lti_predict(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, obs_unit: np.ndarray,
                action_scale: float, observation, state=None, episode_start=None):
    """One step of a discrete LTI law on the raw observation o (the environment's entries ×
    ``obs_unit``): δ = C x + D o, x' = A x + B o, a = clip(δ / δ_c, ±1); ``state`` the law's x per
    row (zero where None or where ``episode_start`` is set).  Returns stable-baselines3's
    ``(action, state)``."""
    o = np.atleast_2d(np.asarray(observation, dtype=np.float64))
    single = np.ndim(observation) == 1
    o = o * obs_unit
    n = o.shape[0]
    x = fresh_rows(state, episode_start, n, A.shape[0])
    u = x @ C[0] + o @ D[0]
    new = x @ A.T + o @ B.T
    a = np.clip(u / action_scale, -1.0, 1.0)[:, None].astype(np.float32)
    return (a[0] if single else a), (new[0] if single else new)


def lti_linearization(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, obs_unit: np.ndarray,
                      action_scale: float) -> LinearizedController:
    """The exact (A_c, B_c, C_c, D_c) of :func:`lti_predict` on the action and the environment's
    observation units."""
    return LinearizedController(A=A, B=B * obs_unit[None, :], C=C / action_scale,
                                D=D * obs_unit[None, :] / action_scale)


def finite_difference_jacobian(f, o: np.ndarray, step: np.ndarray | None = None) -> np.ndarray:
    """Central differences of a scalar function of the observation (steps 1e-4 × max(|o|, 1)
    unless given)."""
    h = np.maximum(np.abs(o), 1.0) * 1e-4 if step is None else np.asarray(step, dtype=np.float64)
    J = np.zeros(o.size)
    for i in range(o.size):
        e = np.zeros(o.size)
        e[i] = h[i]
        J[i] = (f((o + e).astype(np.float32)) - f((o - e).astype(np.float32))) / (2 * h[i])
    return J


class Controller:
    """Base of every law (module docstring).  Subclasses provide ``name`` and ``observation``
    (attributes or properties) and ``predict``.

    Two properties of a law decide how it is analysed (one predicate each, set by the law):
    ``linear_time_invariant`` (its linearisation is the law itself: the sampled loop's
    closed-loop flutter q̄ is exact) and ``state_feedback`` (constant gains on the plant state
    at the design point: the paper's Eq. 17 continuous loop applies)."""

    linear_time_invariant = False
    state_feedback = False

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        raise NotImplementedError

    def for_env(self, env) -> "Controller":
        return self

    def linearize(self, obs_dim: int) -> LinearizedController:
        o = np.zeros(obs_dim)
        J = finite_difference_jacobian(lambda ob: float(np.asarray(self.predict(ob)[0]).ravel()[0]), o)
        return LinearizedController.static(J)
