"""The training side of :mod:`agents.controllers.augmented`: a ``VecEnvWrapper`` that hands the
learner the features f_t of a history or residual law and turns its action into the command
the law would give, with the same functions the law uses at evaluation.

The wrapper's memory (the history z, or the base law's state and its last action) is part of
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
    """``venv`` with the features of ``augmentation`` as its observation; ``base`` the residual's
    base law bound to ``venv``'s environment (None for a history)."""

    def __init__(self, venv, augmentation: Augmentation, base=None):
        self.augmentation = augmentation
        self.base = base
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
        self.base_state = None
        self.base_action = np.zeros((n, 1))
        self.obs = np.zeros((n, m))

    # -- features -------------------------------------------------------------------
    def _features(self, o: np.ndarray, starts: np.ndarray) -> np.ndarray:
        """The features of raw observations ``o``, the memory of copies ``starts`` reset first."""
        o = np.asarray(o, dtype=np.float64)
        if self.augmentation.residual is not None:
            ab, self.base_state = self.base.predict(o, state=self.base_state, episode_start=starts)
            self.base_action = np.asarray(ab, dtype=np.float64).reshape(-1, 1)
            return np.concatenate([o, self.base_action], axis=1).astype(np.float32)
        self.z[starts] = 0.0
        return history_features(self.z, o).astype(np.float32)

    def _terminal(self, o: np.ndarray, i: int) -> np.ndarray:
        """The features of copy ``i``'s terminal observation, from its memory before the reset
        (the base law's state is not advanced by it)."""
        o = np.asarray(o, dtype=np.float64).reshape(1, -1)
        if self.augmentation.residual is not None:
            st = None if self.base_state is None else self.base_state[i:i + 1]
            ab, _ = self.base.predict(o, state=st, episode_start=np.zeros(1, dtype=bool))
            return np.concatenate([o, np.asarray(ab, dtype=np.float64).reshape(1, 1)], axis=1)[0].astype(np.float32)
        return history_features(self.z[i:i + 1], o)[0].astype(np.float32)

    # -- VecEnv ---------------------------------------------------------------------
    def reset(self):
        o = self.venv.reset()
        self.base_state = None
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
        st = {"z": self.z.copy(), "base_action": self.base_action.copy(), "obs": self.obs.copy()}
        if self.base_state is not None:
            st["base_state"] = np.array(self.base_state, dtype=np.float64)
        return st

    def set_state(self, state: dict) -> None:
        self.z = np.array(state["z"], dtype=np.float64)
        self.base_action = np.array(state["base_action"], dtype=np.float64)
        self.obs = np.array(state["obs"], dtype=np.float64)
        self.base_state = None if "base_state" not in state else np.array(state["base_state"], dtype=np.float64)
