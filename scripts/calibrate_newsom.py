"""Calibrate the ``newsom`` wing's beam to the paper's published facts.

Targets (REFERENCE.md section 1): first and fifth natural frequencies 5.92 and 59.30 Hz;
root-locus flutter 5.003 kPa / 70.0 rad/s (Mach 0.9) and 6.368 kPa / 72.5 rad/s (Mach 0.7);
frequency-domain (p-k) flutter 4.908 and 6.512 kPa.  The planform, the tunnel gas and the
mesh are fixed (see flutter_env/wings/newsom.py); the beam's stiffness, mass and inertia
distributions are fitted by bounded least squares on the relative errors.

    python scripts/calibrate_newsom.py            # prints the fitted parameters
"""

from __future__ import annotations

import json
import sys

import numpy as np
from scipy.optimize import least_squares

from flutter_env.flutter import flutter_pk
from flutter_env.model import fit_at_flutter
from flutter_env.wings.newsom import NEWSOM

NAMES = ["EI_root", "GJ_root", "ea_fraction", "cg_fraction", "gyration", "EI_exp", "GJ_exp", "mass_root"]
LOG = {"EI_root", "GJ_root", "mass_root"}
BOUNDS = {"EI_root": (1e3, 1e7), "GJ_root": (1e2, 1e6), "ea_fraction": (0.25, 0.55), "cg_fraction": (0.3, 0.65),
          "gyration": (0.16, 0.45), "EI_exp": (0.5, 4.0), "GJ_exp": (0.5, 4.0), "mass_root": (1.0, 30.0)}
WEIGHTS = {"f1": 5.0, "f5": 5.0, "q_pk_0.9": 0.5, "q_pk_0.7": 0.5}
TARGETS = {"f1": 5.92, "f5": 59.30, "q_rfa_0.9": 5003.0, "w_0.9": 70.0, "q_pk_0.9": 4908.0,
           "q_rfa_0.7": 6368.0, "w_0.7": 72.5, "q_pk_0.7": 6512.0}


def evaluate(wing) -> dict:
    out = {"f1": float(wing.modes.frequencies_hz[0]), "f5": float(wing.modes.frequencies_hz[-1])}
    st = wing.structure()
    for mach in (0.9, 0.7):
        tb = wing.tables(mach)
        sw = wing.sweep_at(mach)
        pk = flutter_pk(st, tb, **sw)
        _, fp = fit_at_flutter(st, tb, sw, k_start=pk.k_reduced, weights=wing.fit_weights(tb.k_reduced))
        out[f"q_pk_{mach}"] = pk.qbar
        out[f"q_rfa_{mach}"] = fp.qbar
        out[f"w_{mach}"] = fp.omega
    return out


BASE = NEWSOM


def to_wing(x: np.ndarray):
    vals = {n: (float(np.exp(v)) if n in LOG else float(v)) for n, v in zip(NAMES, x)}
    return BASE.with_overrides(**vals)


def residuals(x: np.ndarray) -> np.ndarray:
    try:
        res = evaluate(to_wing(x))
    except Exception as exc:  # noqa: BLE001 - an infeasible point is penalised, not fatal
        print("infeasible:", exc, file=sys.stderr)
        return np.full(len(TARGETS), 1.0)
    r = np.array([WEIGHTS.get(k, 1.0) * (res[k] / TARGETS[k] - 1.0) for k in TARGETS])
    print(" ".join(f"{v:+.4f}" for v in r), file=sys.stderr)
    return r


def main() -> None:
    import argparse
    import math

    global BASE
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--max-nfev", type=int, default=200)
    ap.add_argument("--le-sweep-deg", type=float, default=None, help="planform sweep to calibrate at")
    args = ap.parse_args()
    if args.le_sweep_deg is not None:
        BASE = NEWSOM.with_overrides(le_sweep=math.radians(args.le_sweep_deg))
    p0 = BASE.parameters()
    x0 = np.array([np.log(p0[n]) if n in LOG else p0[n] for n in NAMES])
    lb = np.array([np.log(BOUNDS[n][0]) if n in LOG else BOUNDS[n][0] for n in NAMES])
    ub = np.array([np.log(BOUNDS[n][1]) if n in LOG else BOUNDS[n][1] for n in NAMES])
    sol = least_squares(residuals, np.clip(x0, lb, ub), bounds=(lb, ub), diff_step=1e-3, x_scale="jac",
                        max_nfev=args.max_nfev)
    w = to_wing(sol.x)
    res = evaluate(w)
    print(json.dumps({"le_sweep_deg": math.degrees(w.le_sweep), "cost": float(sol.cost),
                      "parameters": {n: getattr(w, n) for n in NAMES},
                      "achieved": res, "relative_error": {k: res[k] / TARGETS[k] - 1 for k in TARGETS}}, indent=2))


if __name__ == "__main__":
    main()
