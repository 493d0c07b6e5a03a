"""The batched twin of ``FlutterSuppression-v0``: one :class:`FlutterCore` stepping N copies,
as a Gymnasium ``VectorEnv`` (same-step autoreset) here and as a stable-baselines3
``VecEnv`` in :mod:`flutter_env.envs.sb3`.

Copy i is seeded with ``seed + i``, as Gymnasium's vector environments do, so from the same
seeds it reproduces N single environments exactly.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from flutter_env.config import MAX_EPISODE_STEPS, EnvConfig, env_config
from flutter_env.envs.core import OBS_BOUND, FlutterCore
from flutter_env.envs.dynamics import check_actions


class _Batch:
    """Shared logic: seeding, auto-reset, per-copy info dicts (``full_info=True`` for the
    single environment's info in every step; by default only where an episode ends, for speed)."""

    def _init_batch(self, num_envs: int, kwargs: dict) -> None:
        kwargs = dict(kwargs)
        self.full_info = bool(kwargs.pop("full_info", False))
        limit = kwargs.pop("max_episode_steps", None)
        config = kwargs.pop("config", None)
        if config is not None:
            config = env_config(config, **kwargs)
            config = config.replace(max_steps=limit) if limit is not None else config
        else:
            config = EnvConfig.from_kwargs(**{"max_steps": MAX_EPISODE_STEPS if limit is None else limit, **kwargs})
        self.core = FlutterCore(num_envs, config)
        self._seeds: list[int | None] = [None] * num_envs
        self._reset_options: dict | None = None
        self.single_observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (self.core.obs_dim,), np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.clipped_actions = np.zeros(num_envs, dtype=np.int64)
        self.episode_returns = np.zeros(num_envs)

    def get_state(self) -> dict:
        """The twin's state for checkpoints: the core's and the per-copy counters."""
        return {"core": self.core.get_state(), "clipped_actions": self.clipped_actions.copy(),
                "episode_returns": self.episode_returns.copy()}

    def set_state(self, state: dict) -> None:
        self.core.set_state(state["core"])
        self.clipped_actions[:] = state["clipped_actions"]
        self.episode_returns[:] = state["episode_returns"]

    def _reset_copy(self, i: int, seed: int | None) -> None:
        rng = seeding.np_random(seed)[0] if seed is not None or self.core.rngs[i] is None else self.core.rngs[i]
        self.core.reset_one(i, rng, self._reset_options)
        self.clipped_actions[i] = 0
        self.episode_returns[i] = 0.0

    def _reset_all(self, seed: int | Sequence[int | None] | None) -> np.ndarray:
        n = self.core.n
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, (list, tuple)):
            seeds = list(seed)
        else:
            seeds = [int(seed) + i for i in range(n)]
        for i, s in enumerate(seeds):
            self._reset_copy(i, s)
        return self.core.observe()

    def _step_batch(self, actions: np.ndarray):
        out = self.core.step(check_actions(actions, self.core.n))
        self.clipped_actions += out["clipped"]
        self.episode_returns += out["reward"]
        obs = self.core.observe()
        if self.full_info:
            infos = []
            for i in range(self.core.n):
                info = self.core.info(i, self.core.step_flags(out, i))
                info["clipped_actions"] = int(self.clipped_actions[i])
                infos.append(info)
        else:  # per-copy arrays stay on self.core (delta, delta_rate, z); dicts only where episodes end
            infos = [{} for _ in range(self.core.n)]
            for i in np.flatnonzero(out["terminated"] | out["truncated"]):
                infos[i] = self.core.info(int(i), self.core.step_flags(out, int(i)))
        done = out["terminated"] | out["truncated"]
        final = {}
        for i in np.flatnonzero(done):
            final[int(i)] = obs[i].copy()
            self._reset_copy(int(i), None)
        if final:
            fresh = self.core.observe()
            for i in final:
                obs[i] = fresh[i]
        return obs, out, infos, final


class FlutterVectorEnv(_Batch, VectorEnv):
    """Gymnasium ``VectorEnv`` (same-step autoreset: ``infos["final_obs"]``)."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 8, **kwargs: Any):
        kwargs.pop("render_mode", None)
        self._init_batch(num_envs, kwargs)
        self.num_envs = num_envs
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict | None = None):
        self._reset_options = options
        obs = self._reset_all(seed)
        return obs, self._stack_infos([self.core.info(i) for i in range(self.num_envs)])

    def step(self, actions):
        obs, out, infos, final = self._step_batch(actions)
        stacked = self._stack_infos(infos)
        if final:
            mask = np.zeros(self.num_envs, dtype=bool)
            fo = np.empty(self.num_envs, dtype=object)
            for i, o in final.items():
                mask[i] = True
                fo[i] = o
            stacked["final_obs"] = fo
            stacked["_final_obs"] = mask
        return obs, out["reward"].astype(np.float64), out["terminated"], out["truncated"], stacked

    def _stack_infos(self, infos: list[dict]) -> dict:
        keys = {k for d in infos for k in d}
        res: dict = {}
        for k in keys:
            vals = [d.get(k) for d in infos]
            mask = np.array([k in d for d in infos])
            scalar = all(isinstance(v, (int, float, bool, np.floating, np.bool_)) for v in vals if v is not None)
            if scalar and mask.all():
                res[k] = np.array(vals)
            else:
                arr = np.empty(len(vals), dtype=object)
                arr[:] = vals
                res[k] = arr
            res[f"_{k}"] = mask
        return res


def _vector_entry_point(num_envs: int = 1, **kwargs: Any) -> FlutterVectorEnv:
    return FlutterVectorEnv(num_envs, **kwargs)

