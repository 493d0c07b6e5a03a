"""Calibrate the ``newsom`` wing to the paper's published numbers.

Targets and tolerances: :mod:`flutter_env.aeroelastic.calibration` (modes 1 and 5, the root-locus
flutter points at Mach 0.9 and 0.7, every root of Table 1 at both Mach numbers, the
partial-state flutter-mode damping of Table 3, and the rms control activity of both Q = 0
laws at Mach 0.9).  The planform, the tunnel gas (Freon-12), the mesh and the control
surface's layout are fixed in ``flutter_env/wings/newsom.py``; the beam's stiffness, mass,
centre-of-mass and inertia distributions (and, with ``--planform``, the sweep and the tip
chord) are fitted by bounded least squares on the residuals normalised by their tolerances.

    python scripts/calibrate_newsom.py                 # from the shipped wing: prints the fit
    python scripts/calibrate_newsom.py --max-nfev 300 --out fit.json

On a 2-core machine one evaluation takes 1-2 s with the planform fixed (the doublet-lattice
matrices are cached) and 8-10 s when the planform moves; the default run (``--max-nfev 200``)
takes about 10 minutes from the shipped wing.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import warnings

import numpy as np
from scipy.optimize import least_squares

from flutter_env.aeroelastic.calibration import compare_with_paper, residual_table, residual_vector
from flutter_env.records.files import write_text
from flutter_env.wings.newsom import NEWSOM

#: fitted parameters: (lower, upper, log-scaled)
PARAMETERS = {
    "EI_root": (1e3, 1e7, True), "GJ_root": (1e2, 1e6, True), "mass_root": (0.5, 100.0, True),
    "ea_fraction": (0.25, 0.55, False), "cg_fraction": (0.25, 0.65, False), "gyration": (0.12, 0.5, False),
    "EI_exp": (0.5, 4.5, False), "GJ_exp": (0.5, 4.5, False), "mass_exp": (0.0, 3.0, False),
}
PLANFORM = {"le_sweep": (math.radians(10.0), math.radians(40.0), False), "tip_chord": (0.15, 0.6, False)}


def _x_of(wing, params: dict) -> np.ndarray:
    p = wing.parameters()
    return np.array([math.log(p[n]) if log else p[n] for n, (_, _, log) in params.items()])


def _wing_of(base, params: dict, x: np.ndarray):
    vals = {n: (float(math.exp(v)) if log else float(v)) for (n, (_, _, log)), v in zip(params.items(), x)}
    return base.with_overrides(**vals)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--max-nfev", type=int, default=200, help="evaluations of the least-squares solver")
    ap.add_argument("--planform", action="store_true", help="fit the leading-edge sweep and tip chord too")
    ap.add_argument("--start", default=None, help="JSON file of parameters to start from (a previous --out)")
    ap.add_argument("--out", default=None, help="write the fitted parameters and residual table here (JSON)")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore", RuntimeWarning)
    base = NEWSOM
    if args.start:
        with open(args.start) as fh:
            base = base.with_overrides(**json.load(fh)["parameters"])
    params = dict(PARAMETERS)
    if args.planform:
        params.update(PLANFORM)
    lb = np.array([math.log(lo) if log else lo for lo, _, log in params.values()])
    ub = np.array([math.log(hi) if log else hi for _, hi, log in params.values()])
    x0 = np.clip(_x_of(base, params), lb + 1e-9, ub - 1e-9)
    n_res = len(residual_vector(compare_with_paper(base)))
    best = {"cost": math.inf, "x": x0}
    t0 = time.time()
    count = [0]

    def residuals(x: np.ndarray) -> np.ndarray:
        count[0] += 1
        try:
            r = residual_vector(compare_with_paper(_wing_of(base, params, x)))
            if r.size != n_res or not np.all(np.isfinite(r)):
                raise ValueError("roots could not be paired with the paper's")
        except Exception as exc:  # noqa: BLE001 - an infeasible point is penalised, not fatal
            print(f"[{count[0]}] infeasible: {str(exc)[:100]}", file=sys.stderr)
            return np.full(n_res, 30.0)
        cost = 0.5 * float(r @ r)
        if cost < best["cost"]:
            best.update(cost=cost, x=x.copy())
        print(f"[{count[0]} {time.time() - t0:6.0f} s] cost {cost:9.2f} best {best['cost']:9.2f} "
              f"max |r| {np.max(np.abs(r)):6.2f}", file=sys.stderr, flush=True)
        return r

    least_squares(residuals, x0, bounds=(lb, ub), diff_step=2e-3, x_scale="jac", max_nfev=args.max_nfev)
    wing = _wing_of(base, params, best["x"])
    rows = compare_with_paper(wing)
    fitted = {n: getattr(wing, n) for n in params}
    report = {"parameters": fitted, "cost": best["cost"], "evaluations": count[0],
              "seconds": time.time() - t0, "targets": [r.as_dict() for r in rows]}
    print("\n".join(residual_table(rows)))
    print(json.dumps({"parameters": fitted, "cost": best["cost"], "evaluations": count[0],
                      "seconds": round(time.time() - t0, 1)}, indent=2))
    if args.out:
        write_text(args.out, json.dumps(report, indent=2, default=float) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
