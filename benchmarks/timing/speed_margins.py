"""Time of one margin computation (``python -m benchmarks.timing.speed_margins``): the loop at the command
of each law at Mach 0.9's design point (the law linearised and the loop built once), then
:func:`agents.margins.margins` timed over ``--repeat`` calls; the goal is 50 ms, so that the robust
boundary's search over q̄ is cheap."""

from __future__ import annotations

import argparse
import time

import numpy as np

from agents.certificate import linearize
from agents.controllers.registry import make_controller
from agents.margins import command_loop, margins
from benchmarks.measure.evaluate import law_core
from flutter_env.wings import get_wing

LAWS = ("lqr-partial", "lqg-gust", "hinf-sensors", "ppo-partial", "rppo-sensors")


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20, help="timed calls per law (>= 1)")
    args = ap.parse_args(argv)
    out = {}
    for name in LAWS:
        law = make_controller(name, get_wing("newsom"), 0.9)
        core = law_core(law, 0.9)
        bound = law.for_env(core)
        lin = linearize(bound, core.obs_dim)
        loop = command_loop(core, core.cond[0], lin)
        margins(command_loop(core, core.cond[0], lin))  # warm
        t = []
        for _ in range(max(1, args.repeat)):
            fresh = command_loop(core, core.cond[0], lin)  # a new loop: its Schur form is computed again
            t0 = time.perf_counter()
            margins(fresh)
            t.append(time.perf_counter() - t0)
        out[name] = {"states": int(loop.A0.shape[0]), "median_ms": 1e3 * float(np.median(t)),
                     "max_ms": 1e3 * float(np.max(t))}
        print(f"{name:14s} {out[name]['states']:3d} states  margins {out[name]['median_ms']:.1f} ms median "
              f"({out[name]['max_ms']:.1f} max)")
    return out


if __name__ == "__main__":
    main()
