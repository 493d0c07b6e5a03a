"""The batched twin as a stable-baselines3 ``VecEnv`` (see :mod:`flutter_env.envs.vector`)."""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from flutter_env.envs.render import RENDER_FPS
from flutter_env.envs.vector import _Batch


class FlutterVecEnv(_Batch, VecEnv):
    """stable-baselines3 ``VecEnv`` of the environment (auto-reset, ``terminal_observation``,
    ``TimeLimit.truncated``); wrap in ``VecMonitor`` for episode statistics."""

    def __init__(self, num_envs: int = 8, seed: int | None = None, **kwargs: Any):
        self._init_batch(num_envs, kwargs)  # render_mode None or "rgb_array"
        VecEnv.__init__(self, num_envs, self.single_observation_space, self.single_action_space)
        self.metadata = {**getattr(self, "metadata", {}), "render_modes": ["rgb_array"], "render_fps": RENDER_FPS}
        self._seed_next = seed
        self._actions = np.zeros(num_envs)

    def reset(self):
        seed = self._seed_next if self._seed_next is not None else None
        if seed is None and any(s is not None for s in self._seeds):
            seed = self._seeds  # VecEnv.seed() stored per-copy seeds
        self._seed_next = None
        self._seeds = [None] * self.num_envs
        # VecEnv.set_options: one options dict for every copy (the condition of the next episodes)
        opts = [o for o in (self._options or []) if o]
        self._reset_options = opts[0] if opts else None
        obs = self._reset_all(seed)
        self.reset_infos = [self.core.info(i) for i in range(self.num_envs)]
        return obs

    def seed(self, seed: int | None = None):
        if seed is None:
            seed = int(np.random.SeedSequence().generate_state(1)[0])
        self._seeds = [seed + i for i in range(self.num_envs)]
        return self._seeds

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        obs, out, infos, final = self._step_batch(self._actions)
        for i, o in final.items():
            infos[i]["TimeLimit.truncated"] = bool(out["truncated"][i] and not out["terminated"][i])
            infos[i]["terminal_observation"] = o
        done = out["terminated"] | out["truncated"]
        return obs, out["reward"].astype(np.float32), done, infos

    def close(self) -> None:
        pass

    def get_images(self):
        """stable-baselines3's frames (``VecVideoRecorder``): copy 0's only, with its traces."""
        frames = _Batch.render(self)
        return [] if frames is None else [frames[0]]

    def render(self, mode: str | None = None):
        """Copy 0's frame (stable-baselines3's ``render`` tiles one image)."""
        frames = _Batch.render(self)
        return None if frames is None else frames[0]

    def get_attr(self, attr_name: str, indices=None):
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        return [getattr(self, method_name)(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]

    def observation_layout(self):
        return self.core.observation_layout()

    @property
    def position_limit(self) -> float:
        return self.core.position_limit

    @property
    def command_scale(self) -> float:
        return self.core.command_scale


def flutter_vec_env(n_envs: int = 8, seed: int | None = None, **kwargs: Any) -> FlutterVecEnv:
    """The stable-baselines3 ``VecEnv`` twin of ``n_envs`` copies (copy i seeded ``seed + i``),
    with the environment's keyword arguments.  (Named apart from stable-baselines3's
    ``make_vec_env(env_id, n_envs, ...)``, which builds a ``DummyVecEnv`` of single
    environments instead.)"""
    return FlutterVecEnv(n_envs, seed=seed, **kwargs)
