"""The training side of :mod:`agents.controllers.augmented`: a ``VecEnvWrapper`` that hands the
learner the features f_t of a history or residual law and turns its action into the command
the law would give, with the same functions the law uses at evaluation.

A residual's base is designed at each Mach number the run's episodes fly at (the corners of its
Mach distribution: 0.7 and 0.9 on the train split), as it is at evaluation, where the registry
designs it at the condition's Mach; each copy acts by the design nearest its episode's Mach.

The wrapper's memory (the history z, or the base laws' states and the last base action) is part of
the training state: :meth:`AugmentedVecEnv.get_state` / :meth:`set_state` carry it through a
checkpoint, so that a resumed run goes on bit for bit.  At an episode's end the copy's memory
is reset before the new episode's first features, as the law's ``episode_start`` does; the
terminal observation in ``infos`` is given as the features of the ended episode.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnvWrapper

from agents.controllers.augmented import Augmentation, history_advance, history_features, residual_command


class AugmentedVecEnv(VecEnvWrapper):
    """``venv`` (the batched twin) with the features of ``augmentation`` as its observation;
    ``bases`` the residual's base law designed at each Mach number, {Mach: law bound to ``venv``}
    (None for a history)."""

    def __init__(self, venv, augmentation: Augmentation, bases: dict | None = None):
        self.augmentation = augmentation
        self.bases = dict(bases or {})
        self.machs = np.array(sorted(self.bases), dtype=float)
        m = int(venv.observation_space.shape[0])
        self.m = m
        lo, hi = venv.observation_space.low, venv.observation_space.high
        if augmentation.residual is not None:
            low, high = np.append(lo, -1.0), np.append(hi, 1.0)
        else:
            k = augmentation.history
            low = np.concatenate([np.tile(lo, k), -np.ones(k - 1)])
            high = np.concatenate([np.tile(hi, k), np.ones(k - 1)])
        space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        super().__init__(venv, observation_space=space)
        n = venv.num_envs
        self.z = np.zeros((n, augmentation.memory_dim(m)))
        self.base_states: list = [None] * len(self.machs)
        self.base_action = np.zeros((n, 1))
        self.obs = np.zeros((n, m))
        self.keys = np.zeros(n, dtype=np.int64)  # each copy's base: the design nearest its Mach

    def base_for(self, mach: float):
        """The base law designed nearest Mach ``mach``."""
        return self.bases[float(self.machs[int(np.argmin(np.abs(self.machs - mach)))])]

    def _base_actions(self, o: np.ndarray, starts: np.ndarray) -> np.ndarray:
        """Every copy's base action from the design nearest its episode's Mach (each design's
        state carried for every copy; a copy's rows of another design are unused and reset at
        its next episode)."""
        self.keys = np.abs(self.venv.core.per_copy.mach[:, None] - self.machs[None, :]).argmin(axis=1)
        a = np.zeros((o.shape[0], 1))
        for j, m in enumerate(self.machs):
            aj, self.base_states[j] = self.bases[float(m)].predict(o, state=self.base_states[j], episode_start=starts)
            rows = self.keys == j
            a[rows] = np.asarray(aj, dtype=np.float64).reshape(-1, 1)[rows]
        return a

    # -- features -------------------------------------------------------------------
    def _features(self, o: np.ndarray, starts: np.ndarray) -> np.ndarray:
        """The features of raw observations ``o``, the memory of copies ``starts`` reset first."""
        o = np.asarray(o, dtype=np.float64)
        if self.augmentation.residual is not None:
            self.base_action = self._base_actions(o, starts)
            return np.concatenate([o, self.base_action], axis=1).astype(np.float32)
        self.z[starts] = 0.0
        return history_features(self.z, o).astype(np.float32)

    def _terminal(self, o: np.ndarray, i: int) -> np.ndarray:
        """The features of copy ``i``'s terminal observation, from its memory before the reset
        (the base law's state is not advanced by it)."""
        o = np.asarray(o, dtype=np.float64).reshape(1, -1)
        if self.augmentation.residual is not None:
            j = int(self.keys[i])  # the ended episode's design
            st = None if self.base_states[j] is None else self.base_states[j][i:i + 1]
            ab, _ = self.bases[float(self.machs[j])].predict(o, state=st, episode_start=np.zeros(1, dtype=bool))
            return np.concatenate([o, np.asarray(ab, dtype=np.float64).reshape(1, 1)], axis=1)[0].astype(np.float32)
        return history_features(self.z[i:i + 1], o)[0].astype(np.float32)

    # -- VecEnv ---------------------------------------------------------------------
    def reset(self):
        o = self.venv.reset()
        self.base_states = [None] * len(self.machs)
        self.obs = np.asarray(o, dtype=np.float64)
        return self._features(self.obs, np.ones(self.num_envs, dtype=bool))

    def step_async(self, actions) -> None:
        a = np.clip(np.asarray(actions, dtype=np.float64).reshape(self.num_envs, 1), -1.0, 1.0)
        if self.augmentation.residual is not None:
            a = residual_command(self.base_action, a, self.augmentation.authority).astype(np.float64)
        else:
            self.z = history_advance(self.z, self.obs, a.astype(np.float32).astype(np.float64),
                                     self.augmentation.history)
        self.venv.step_async(a.astype(np.float32))

    def step_wait(self):
        o, reward, done, infos = self.venv.step_wait()
        done = np.asarray(done, dtype=bool)
        for i in np.flatnonzero(done):
            term = infos[i].get("terminal_observation")
            if term is not None:
                infos[i]["terminal_observation"] = self._terminal(term, int(i))
        self.obs = np.asarray(o, dtype=np.float64)
        return self._features(self.obs, done), reward, done, infos

    # -- checkpoint -----------------------------------------------------------------
    def get_state(self) -> dict:
        """The wrapper's memory as arrays (module docstring)."""
        st = {"z": self.z.copy(), "base_action": self.base_action.copy(), "obs": self.obs.copy(),
              "keys": self.keys.copy()}
        for j, bs in enumerate(self.base_states):
            if bs is not None:
                st[f"base_state_{j}"] = np.array(bs, dtype=np.float64)
        return st

    def set_state(self, state: dict) -> None:
        self.z = np.array(state["z"], dtype=np.float64)
        self.base_action = np.array(state["base_action"], dtype=np.float64)
        self.obs = np.array(state["obs"], dtype=np.float64)
        self.keys = np.array(state["keys"], dtype=np.int64)
        self.base_states = [None if f"base_state_{j}" not in state else np.array(state[f"base_state_{j}"],
                                                                                  dtype=np.float64)
                            for j in range(len(self.machs))]
