"""Speed and memory of the environment and its batched twin.

    python -m benchmarks.timing.speed_env [--json] [--steps N]

Runs at 0.8 × q̄_F (the open-loop wing is stable there, so no episode ends and the figures
are of stepping, not of resets) with zero actions; reports steps/s of the single
environment (``env.step`` through ``gym.make``'s wrappers and on the raw class) and of
Gymnasium's ``Pendulum-v1`` through the same wrappers (their ratio), of the
batched twin (stable-baselines3 ``VecEnv``, N = 16 and 256, and the Gymnasium
``VectorEnv``), of a plain ``gymnasium.vector.SyncVectorEnv`` of 8 single environments for
comparison, the peak resident memory; then the batched twin with the open loop at 1.5 × q̄_F,
where episodes end every few hundred steps and resets weigh, and one ``rgb_array`` frame.
Goals: single ≥ 30,000 steps/s and ≥ 1.0 × Pendulum-v1's, batched N = 256 ≥ 3,000,000 environment steps/s, the
open loop at 1.5 ≥ 1,500,000, a frame ≤ 10 ms, on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import resource
import time

import gymnasium as gym
import numpy as np

import flutter_env  # noqa: F401
from benchmarks.timing._timing import rate
from flutter_env.envs import FlutterSuppressionEnv
from flutter_env.envs.sb3 import flutter_vec_env


def _render_rates(a1) -> dict:
    """ms a frame of rgb_array, and ms a step of the human window (Agg: its drawing, no display)."""
    res = {}
    env_r = FlutterSuppressionEnv(render_mode="rgb_array", qbar_ratio=0.8)
    env_r.reset(seed=0)
    env_r.render()
    t = time.perf_counter()
    for _ in range(200):
        env_r.step(a1)
        env_r.render()
    res["render_ms_per_frame"] = (time.perf_counter() - t) / 200 * 1e3
    import matplotlib

    matplotlib.use("Agg")  # the human window's drawing, without a display
    env_h = FlutterSuppressionEnv(render_mode="human", qbar_ratio=0.8)
    env_h.reset(seed=0)
    for _ in range(20):
        env_h.step(a1)
    t = time.perf_counter()
    for _ in range(500):
        env_h.step(a1)
    res["human_ms_per_step"] = (time.perf_counter() - t) / 500 * 1e3  # a window frame every HUMAN_EVERY steps
    env_h.close()
    return res


def _against_pendulum(a1, steps: int, rounds: int = 7) -> dict:
    """Steps/s of Gymnasium's ``Pendulum-v1`` through ``gym.make`` and the ratio of this
    environment's to it, both measured in alternating rounds (the median of the rounds'
    ratios: a shared machine's speed drifts between two separate measurements)."""
    ours = gym.make("FlutterSuppression-v0", qbar_ratio=0.8, max_episode_steps=10**7)
    pend = gym.make("Pendulum-v1", max_episode_steps=10**7)
    ours.reset(seed=0)
    pend.reset(seed=0)
    r_ours, r_pend = [], []
    for _ in range(rounds):
        r_ours.append(rate(lambda: ours.step(a1), max(1000, steps // rounds), 1))
        r_pend.append(rate(lambda: pend.step(a1), max(1000, steps // rounds), 1))
    return {"pendulum_v1_gym_make_steps_per_s": float(np.median(r_pend)),
            "single_over_pendulum": float(np.median(np.array(r_ours) / np.array(r_pend)))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--steps", type=int, default=20000)
    args = ap.parse_args()

    res = {}
    a1 = np.zeros(1, dtype=np.float32)
    for name, env in (("single_gym_make", gym.make("FlutterSuppression-v0", qbar_ratio=0.8, max_episode_steps=10**7)),
                      ("single_raw", FlutterSuppressionEnv(qbar_ratio=0.8))):
        env.reset(seed=0)
        res[f"{name}_steps_per_s"] = rate(lambda env=env: env.step(a1), args.steps, 1)
    res.update(_against_pendulum(a1, args.steps))
    for n in (16, 256):
        venv = flutter_vec_env(n, seed=0, qbar_ratio=0.8, max_episode_steps=10**7)
        venv.reset()
        an = np.zeros((n, 1), dtype=np.float32)
        res[f"sb3_vecenv_{n}_env_steps_per_s"] = rate(lambda venv=venv, an=an: venv.step(an),
                                                       max(200, args.steps // n * 8), n)
    g = gym.make_vec("FlutterSuppression-v0", num_envs=256, vectorization_mode="vector_entry_point",
                     qbar_ratio=0.8, max_episode_steps=10**7)
    g.reset(seed=0)
    a256 = np.zeros((256, 1), dtype=np.float32)
    res["gym_vectorenv_256_env_steps_per_s"] = rate(lambda: g.step(a256), max(200, args.steps // 32), 256)
    # open loop at 1.5 x q̄_F: episodes end every few hundred steps, so resets dominate
    fail = flutter_vec_env(256, seed=0, qbar_ratio=1.5)
    fail.reset()
    res["sb3_vecenv_256_open_loop_1.5_env_steps_per_s"] = rate(lambda: fail.step(a256), max(200, args.steps // 32),
                                                                256)
    ends = 0
    for _ in range(500):
        ends += int(fail.step(a256)[2].sum())
    res["open_loop_1.5_resets_per_step"] = ends / 500
    res.update(_render_rates(a1))
    sync = gym.vector.SyncVectorEnv([lambda: gym.make("FlutterSuppression-v0", qbar_ratio=0.8, max_episode_steps=10**7)
                                     for _ in range(8)])
    sync.reset(seed=0)
    a8 = np.zeros((8, 1), dtype=np.float32)
    res["sync_vector_env_8_env_steps_per_s"] = rate(lambda: sync.step(a8), max(200, args.steps // 8), 8)
    res["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    res["goal_single"] = 30000
    res["goal_single_over_pendulum"] = 1.0
    res["goal_batched_256"] = 3_000_000
    res["goal_open_loop_1.5"] = 1_500_000
    res["goal_render_ms"] = 10
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        for k, v in res.items():
            print(f"{k:<36} {v:,.3g}" if abs(v) < 100 else f"{k:<36} {v:,.0f}")


if __name__ == "__main__":
    main()
