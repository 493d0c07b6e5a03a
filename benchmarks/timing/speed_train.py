"""Training throughput on 2 cores: PPO on the batched twin against a DummyVecEnv of single
environments, same hyperparameters (agents/hyperparams/ppo.yml), same number of copies; PPO
with the earlier update shape (16 copies x 256 steps, minibatch 512, 10 epochs) for
comparison; RecurrentPPO (its YAML); and SAC (``sac.yml`` and ``sac_fast.yml``) and TD3 on the
batched twin (their YAMLs; steps after ``learning_starts``, the gradient updates included).
One torch thread each.

    python -m benchmarks.timing.speed_train [--json] [--steps N]

The wall time of the shipped runs is in each policy's config.json (``wall_s``) and in the
README.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from agents.learners.algorithms import HYPERPARAMS_DIR, get_algorithm
from agents.learners.run_config import algorithm_kwargs, load_hyperparams, resolve_hyperparams
from benchmarks.timing._timing import print_results
from flutter_env.envs.sb3 import flutter_vec_env


def _rate(make_env, steps: int, hp: dict, algo: str = "ppo") -> float:
    import torch
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    torch.set_num_threads(1)
    vn = VecNormalize(VecMonitor(make_env()), gamma=hp.get("gamma", 0.99), **hp["normalize"])
    kw = algorithm_kwargs(hp)
    model = get_algorithm(algo).load_class()(hp.get("policy", "MlpPolicy"), vn, seed=0, device="cpu",
                                               policy_kwargs=hp["policy_kwargs"], **kw)
    model.learn(hp["n_steps"] * vn.num_envs)  # warm
    t = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t)


def _offpolicy_rate(algo: str, steps: int, yaml=None) -> float:
    import torch
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    torch.set_num_threads(1)
    a = get_algorithm(algo)
    hp = resolve_hyperparams(load_hyperparams(yaml or a.hyperparams, algo=algo))
    kw = algorithm_kwargs(hp)
    kw["learning_starts"] = 1000
    vn = VecNormalize(VecMonitor(flutter_vec_env(int(hp["n_envs"]), seed=0)), gamma=kw.get("gamma", 0.99),
                      **hp["normalize"])
    model = a.load_class()(hp.get("policy", "MlpPolicy"), vn, seed=0, device="cpu",
                           policy_kwargs=hp["policy_kwargs"], **kw)
    model.learn(2000)  # past learning_starts
    t = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--steps", type=int, default=65536)
    args = ap.parse_args()
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    import flutter_env  # noqa: F401

    hp = load_hyperparams()
    n = int(hp["n_envs"])
    res = {"n_envs": n,
           "batched_twin_steps_per_s": _rate(lambda: flutter_vec_env(n, seed=0), args.steps, hp),
           "dummy_vec_env_steps_per_s": _rate(
               lambda: DummyVecEnv([lambda: gym.make("FlutterSuppression-v0") for _ in range(n)]), args.steps, hp)}
    res["speedup"] = res["batched_twin_steps_per_s"] / res["dummy_vec_env_steps_per_s"]
    earlier = dict(hp, n_envs=16, n_steps=256, batch_size=512, n_epochs=10)
    res["earlier_shape_16x256_b512_e10_steps_per_s"] = _rate(lambda: flutter_vec_env(16, seed=0), args.steps, earlier)

    rhp = resolve_hyperparams(load_hyperparams(get_algorithm("recurrent-ppo").hyperparams, algo="recurrent-ppo"))
    res["recurrent_ppo_steps_per_s"] = _rate(
        lambda: flutter_vec_env(int(rhp["n_envs"]), seed=0, observation="sensors"), max(args.steps // 4, 8192), rhp,
        "recurrent-ppo")
    for algo in ("sac", "td3"):
        res[f"{algo}_batched_twin_steps_per_s"] = _offpolicy_rate(algo, max(2000, args.steps // 16))

    res["sac_fast_yml_steps_per_s"] = _offpolicy_rate("sac", max(2000, args.steps // 16),
                                                      HYPERPARAMS_DIR / "sac_fast.yml")
    print_results(res, args.json, "")

if __name__ == "__main__":
    np.seterr(all="warn")
    main()
