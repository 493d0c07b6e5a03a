"""Per-step cost of the MPC laws on the default wing (one core).

    python -m benchmarks.timing.speed_mpc [--json] [--steps 5000] [--horizon 20]

Runs ``mpc`` (full state) and ``mpc-sensors`` (Kalman estimate) for ``--steps`` steps of one
environment copy at the Mach 0.9 design point in 1 m/s von Kármán turbulence, limited
actuator, and reports the QP solve time per step (OSQP, warm-started: median and 95th
percentile over the steps where a constraint is active; the other steps take the
unconstrained plan, a matrix-vector product), the fraction of steps that needed the QP, the
solver fallbacks, and the whole predict call's time per step.  Goal: median QP solve
≤ 0.5 ms at the default horizon.
"""

from __future__ import annotations

import argparse
import json
import time

from agents.controllers.mpc import design_mpc
from flutter_env.envs.sb3 import FlutterVecEnv
from flutter_env.wings import NEWSOM


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--horizon", type=int, default=10, help="MPC horizon (steps)")
    args = ap.parse_args()
    import torch

    torch.set_num_threads(1)

    m = NEWSOM.model(0.9)
    out = {}
    for sensors in (False, True):
        law = design_mpc(m, 1.5, sensors=sensors, horizon=args.horizon)
        venv = FlutterVecEnv(1, seed=0, observation="sensors" if sensors else "full", max_episode_steps=10**7)
        obs = venv.reset()
        b = law.for_env(venv)
        st = None
        t0 = time.perf_counter()
        for _ in range(args.steps):
            a, st = b.predict(obs, st, None)
            obs, _, done, _ = venv.step(a)
            if done.any():
                obs = venv.reset()
                st = None
        wall = time.perf_counter() - t0
        s = b.summary()
        s["qp_fraction"] = s["qp_solves"] / max(s["solves"], 1)
        s["predict_and_step_ms"] = 1e3 * wall / args.steps
        out[law.name] = s
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k}: horizon {v['horizon']}, QP on {100 * v['qp_fraction']:.1f} % of steps, solve median "
                  f"{v['solve_ms_median']:.3f} ms (95th percentile {v['solve_ms_p95']:.3f} ms), "
                  f"fallbacks {v['fallbacks']}, predict + step {v['predict_and_step_ms']:.3f} ms a step")


if __name__ == "__main__":
    main()
