"""The batched twin of ``FlutterSuppression-v0``: one :class:`FlutterCore` stepping N copies,
as a Gymnasium ``VectorEnv`` (next-step or same-step autoreset) here and as a stable-baselines3
``VecEnv`` in :mod:`flutter_env.envs.sb3`.

Copy i is seeded with ``seed + i``, as Gymnasium's vector environments do, so from the same
seeds it reproduces N single environments exactly.
"""

from __future__ import annotations

from collections import abc
from typing import Any, Sequence

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from flutter_env._validate import FlutterInputError, check_count
from flutter_env.config import MAX_EPISODE_STEPS, EnvConfig, env_config
from flutter_env.envs.core import OBS_BOUND, FlutterCore
from flutter_env.envs.dynamics import check_actions
from flutter_env.envs.readout import step_flags
from flutter_env.envs.render import RENDER_FPS, FrameRenderer


class _Frames(abc.Sequence):
    """The twin's frames, each drawn when read (a video recorder of the first copy draws one)."""

    def __init__(self, renderer, n: int, history0: list):
        self._r, self._n, self._h = renderer, n, history0
        self._drawn: dict[int, np.ndarray] = {}  # a recorder reads a frame more than once

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self._n))]
        if not -self._n <= i < self._n:
            raise IndexError(i)
        i %= self._n
        if i not in self._drawn:
            self._drawn[i] = self._r.frame(i, self._h if i == 0 else [])
        return self._drawn[i]


class _Batch:
    """Shared logic: seeding, auto-reset, per-copy info dicts (``full_info=True`` for the
    single environment's info in every step; by default only where an episode ends, for speed)."""

    def _init_batch(self, num_envs: int, kwargs: dict) -> None:
        num_envs = check_count("num_envs", num_envs)
        kwargs = dict(kwargs)
        self.full_info = bool(kwargs.pop("full_info", False))
        mode = kwargs.pop("render_mode", None)
        if mode not in (None, "rgb_array"):
            raise FlutterInputError(f"render_mode of the batched twin must be None or 'rgb_array', got {mode!r}")
        self.render_mode = mode
        self._history0: list[tuple[float, float]] = []  # copy 0's (tip, δ) for its frames' traces
        self._renderer = None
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
        own = self.core.per_copy.rngs[i]
        rng = seeding.np_random(seed)[0] if seed is not None or own is None else own
        self.core.reset_one(i, rng, self._reset_options)
        self.clipped_actions[i] = 0
        self.episode_returns[i] = 0.0

    def _reset_all(self, seed: int | Sequence[int | None] | None) -> np.ndarray:
        self._history0 = []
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

    def _record0(self, out: dict) -> None:
        """Copy 0's history for its frames (rgb_array only); a new episode starts a new one."""
        if self.render_mode is not None:
            if out["terminated"][0] or out["truncated"][0]:
                self._history0 = []
            else:
                self._history0.append((float(out["tip"][0]), float(self.core.delta[0])))

    def render(self):
        """A sequence of ``num_envs`` RGB frames, each drawn when read (Gymnasium's vector
        convention): copy i's planform and δ gauge, copy 0's with the traces of its episode
        (:class:`flutter_env.envs.render.FrameRenderer`, about 1 ms a frame)."""
        if self.render_mode is None:
            return None
        key = self.core.cond[0].key if self.core.cond[0] is not None else None
        if self._renderer is None or self._renderer[0] != key:
            self._renderer = (key, FrameRenderer(self.core))
        return _Frames(self._renderer[1], self.core.n, self._history0)

    def _step_batch(self, actions: np.ndarray, dict_infos: bool = True):
        out = self.core.step(check_actions(actions, self.core.n))
        self._record0(out)
        self.clipped_actions += out["clipped"]
        self.episode_returns += out["reward"]
        obs = self.core.observe()
        if not dict_infos:
            infos: list[dict] = []
        elif self.full_info:
            infos = []
            for i in range(self.core.n):
                info = self.core.info(i, step_flags(out, i))
                info["clipped_actions"] = int(self.clipped_actions[i])
                infos.append(info)
        else:  # per-copy arrays stay on self.core (delta, delta_rate, z); dicts only where episodes end
            infos = [{} for _ in range(self.core.n)]
            for i in np.flatnonzero(out["terminated"] | out["truncated"]):
                infos[i] = self.core.info(int(i), step_flags(out, int(i)))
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


#: the info keys every step carries, one array entry per copy (Gymnasium's vector convention)
INFO_KEYS = ("delta", "delta_rate", "w_g", "tip_deflection", "mach", "qbar", "qbar_ratio", "clipped_actions")
AUTORESET_MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}


class FlutterVectorEnv(_Batch, VectorEnv):
    """Gymnasium ``VectorEnv`` of the environment.

    ``autoreset_mode``: ``"next_step"`` (Gymnasium's default, what its vector wrappers need:
    a copy whose episode ended returns its last observation with the flags, and is reset
    by the next ``step``, whose action for it is ignored and whose reward for it is 0) or
    ``"same_step"`` (the copy is reset within the step that ended it; its last observation
    is in ``infos["final_obs"]``).  Either way a copy reproduces a single environment from
    the same seed.  Infos follow Gymnasium's vector convention: ``infos[key]`` an array over
    the copies and ``infos["_" + key]`` its mask; every step carries :data:`INFO_KEYS`, and
    ``divergence`` (a message) where a copy diverged."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": RENDER_FPS}

    def __init__(self, num_envs: int = 8, autoreset_mode: str | AutoresetMode = "next_step", **kwargs: Any):
        mode = autoreset_mode
        if isinstance(mode, str):
            if mode.lower() not in AUTORESET_MODES:
                raise FlutterInputError(f"autoreset_mode must be one of {', '.join(AUTORESET_MODES)}, got {mode!r}")
            mode = AUTORESET_MODES[mode.lower()]
        elif mode not in AUTORESET_MODES.values():
            raise FlutterInputError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {mode!r}")
        self._init_batch(num_envs, kwargs)
        self.num_envs = num_envs
        self.autoreset_mode = mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._pending = np.zeros(num_envs, dtype=bool)

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict | None = None):
        self._reset_options = options
        obs = self._reset_all(seed)
        self._pending[:] = False
        return obs, self._infos(None)

    def step(self, actions):
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            obs, out, _, final = self._step_batch(actions, dict_infos=False)
            infos = self._infos(out)
            if final:
                mask = np.zeros(self.num_envs, dtype=bool)
                fo = np.empty(self.num_envs, dtype=object)
                for i, o in final.items():
                    mask[i] = True
                    fo[i] = o
                infos["final_obs"] = fo
                infos["_final_obs"] = mask
            return obs, out["reward"].astype(np.float64), out["terminated"], out["truncated"], infos
        pending = np.flatnonzero(self._pending)
        # the copies that ended last step are reset now, from their generators' states as
        # they were (the batched step below must not advance them)
        saved = {int(i): self.core.per_copy.rng_states(int(i)) for i in pending}
        out = self.core.step(check_actions(actions, self.core.n))
        self._record0(out)
        for i, st in saved.items():
            self.core.per_copy.restore_rng_states(i, st)
            self._reset_copy(i, None)
        reward = out["reward"].astype(np.float64)
        term, trunc = out["terminated"].copy(), out["truncated"].copy()
        if pending.size:
            reward[pending] = 0.0
            term[pending] = False
            trunc[pending] = False
            out = {**out, "terminated": term, "truncated": trunc,
                   "clipped": np.where(self._pending, False, out["clipped"])}
        live = ~self._pending
        self.clipped_actions += out["clipped"] & live
        self.episode_returns += np.where(live, reward, 0.0)
        self._pending = term | trunc
        return self.core.observe(), reward, term, trunc, self._infos(out)

    def _infos(self, out: dict | None) -> dict:
        """Vector-convention infos from the core's arrays (no per-copy dicts)."""
        core = self.core
        n = self.num_envs
        s, r = core.per_copy, core.readout
        res = {"delta": core.delta.copy(), "delta_rate": core.delta_rate.copy(), "w_g": r.gusts(s),
               "tip_deflection": r.tip_deflections(s), "mach": core.per_copy.mach.copy(),
               "qbar": core.per_copy.qbar.copy(), "qbar_ratio": core.per_copy.qbar_ratio.copy(),
               "clipped_actions": self.clipped_actions.copy()}
        if self.full_info:
            res["state"] = core.per_copy.v[:, :core.n_plant].copy()
        ones = np.ones(n, dtype=bool)
        for k in list(res):
            res[f"_{k}"] = ones
        if out is not None:
            for k, key in (("action_clipped", "clipped"), ("position_saturated", "position_saturated"),
                           ("rate_saturated", "rate_saturated")):
                res[k] = np.asarray(out[key], dtype=bool).copy()
                res[f"_{k}"] = ones
            term = np.asarray(out["terminated"], dtype=bool)
            if term.any():
                msg = np.empty(n, dtype=object)
                for i in np.flatnonzero(term):
                    msg[i] = core.info(int(i), step_flags(out, int(i))).get("divergence")
                res["divergence"] = msg
                res["_divergence"] = term.copy()
        return res


def _vector_entry_point(num_envs: int = 1, **kwargs: Any) -> FlutterVectorEnv:
    return FlutterVectorEnv(num_envs, **kwargs)

