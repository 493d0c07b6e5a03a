"""Speed of the aeroelastic model on the default wing.

    python -m benchmarks.timing.speed_model [--json]

Reports: cold build of ``newsom`` at both Mach numbers (empty disk cache: doublet-lattice
panel matrices, modes, tables, Roger fit with β iteration), warm build (cache on disk,
fresh process state), one flutter point (root locus of the rational fit), and a root
locus of 200 dynamic pressures.  Goals (issue 2): cold ≤ 10 s, warm ≤ 0.2 s, flutter
point ≤ 0.1 s, root locus ≤ 0.1 s on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import numpy as np

from benchmarks.timing._timing import best_of
from flutter_env.aeroelastic.flutter import flutter_rfa, root_locus
from flutter_env.wings import NEWSOM


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["FLUTTER_ENV_CACHE"] = tmp

        def build():
            w = NEWSOM.with_overrides()  # a fresh object: no in-memory cached properties
            return [w.model(m) for m in w.machs]

        t = time.perf_counter()
        models = build()
        cold = time.perf_counter() - t
        warm = best_of(build, 3)
        m = models[-1]
        fp = m.flutter("rfa")
        t_flutter = best_of(lambda: flutter_rfa(m.structure, m.fit, velocity=m.velocity))
        qs = np.linspace(0.02, 2.0, 200) * fp.qbar
        t_locus = best_of(lambda: root_locus(m.structure, m.fit, qs, velocity=m.velocity))
    res = {"cold_build_s": cold, "warm_build_s": warm, "flutter_point_s": t_flutter, "root_locus_200_s": t_locus,
           "cores": os.cpu_count()}
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        goals = {"cold_build_s": 10, "warm_build_s": 0.2, "flutter_point_s": 0.1, "root_locus_200_s": 0.1}
        for k, v in res.items():
            g = goals.get(k)
            print(f"{k:<18} {v:8.3f}" + (f"   (goal <= {g} s)" if g else ""))


if __name__ == "__main__":
    main()
