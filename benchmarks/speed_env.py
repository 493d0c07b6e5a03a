"""Speed and memory of the environment and its batched twin.

    python -m benchmarks.speed_env [--json] [--steps N]

Runs at 0.8 × q̄_F (the open-loop wing is stable there, so no episode ends and the figures
are of stepping, not of resets) with zero actions; reports steps/s of the single
environment (``env.step`` through ``gym.make``'s wrappers and on the raw class), of the
batched twin (stable-baselines3 ``VecEnv``, N = 16 and 256, and the Gymnasium
``VectorEnv``), of a plain ``gymnasium.vector.SyncVectorEnv`` of 8 single environments for
comparison, and the peak resident memory.  Goals (environment issue):
single ≥ 30,000 steps/s, batched N = 256 ≥ 3,000,000 environment steps/s on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import resource
import time

import gymnasium as gym
import numpy as np

import flutter_env  # noqa: F401


def _rate(step, n_steps: int, per_call: int) -> float:
    step()  # warm
    t = time.perf_counter()
    for _ in range(n_steps):
        step()
    return n_steps * per_call / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--steps", type=int, default=20000)
    args = ap.parse_args()
    from flutter_env.envs import FlutterSuppressionEnv
    from flutter_env.envs.sb3 import make_vec_env

    res = {}
    a1 = np.zeros(1, dtype=np.float32)
    for name, env in (("single_gym_make", gym.make("FlutterSuppression-v0", qbar_ratio=0.8, max_episode_steps=10**9)),
                      ("single_raw", FlutterSuppressionEnv(qbar_ratio=0.8))):
        env.reset(seed=0)
        res[f"{name}_steps_per_s"] = _rate(lambda env=env: env.step(a1), args.steps, 1)
    for n in (16, 256):
        venv = make_vec_env(n, seed=0, qbar_ratio=0.8, max_episode_steps=10**9)
        venv.reset()
        an = np.zeros((n, 1), dtype=np.float32)
        res[f"sb3_vecenv_{n}_env_steps_per_s"] = _rate(lambda venv=venv, an=an: venv.step(an),
                                                       max(200, args.steps // n * 8), n)
    g = gym.make_vec("FlutterSuppression-v0", num_envs=256, vectorization_mode="vector_entry_point",
                     qbar_ratio=0.8, max_episode_steps=10**9)
    g.reset(seed=0)
    a256 = np.zeros((256, 1), dtype=np.float32)
    res["gym_vectorenv_256_env_steps_per_s"] = _rate(lambda: g.step(a256), max(200, args.steps // 32), 256)
    sync = gym.vector.SyncVectorEnv([lambda: gym.make("FlutterSuppression-v0", qbar_ratio=0.8, max_episode_steps=10**9)
                                     for _ in range(8)])
    sync.reset(seed=0)
    a8 = np.zeros((8, 1), dtype=np.float32)
    res["sync_vector_env_8_env_steps_per_s"] = _rate(lambda: sync.step(a8), max(200, args.steps // 8), 8)
    res["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    res["goal_single"] = 30000
    res["goal_batched_256"] = 3_000_000
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        for k, v in res.items():
            print(f"{k:<36} {v:,.0f}")


if __name__ == "__main__":
    main()
