"""The classical laws' design choices, made on validation records (``flutter-bench design-choice``).

Each candidate design is built once per Mach number on the nominal model at the design point
(the protocol's ``design_margin`` × q̄_F) and frozen, then run at that design point (σ_w =
1 m/s, limited actuator with the paper's limits, the protocol's accelerometer noise) on
``episodes`` × ``PROTOCOL.ladder_duration_s`` episodes seeded from ``PROTOCOL.validation_seed``:
records in the validation range, which no reported figure uses.  Rule: among the candidates
whose linearised loop (design fixed) is stable at every q̄ ratio from 1.0 to 1.5 (every 0.05:
from the open-loop flutter point to the design point, the range the wing flies through to reach
it), the most surviving
episodes, then the lowest mean rms δ of the survivors; a candidate unstable somewhere in that
range ranks below every stable one.

Candidates: the H2 laws' rate weight ρ (``lqg-gust``, ``h2-gust``: 10⁻⁹ … 10⁻² s², 15 values) and the
H∞ law's (ρ, ρ_r, γ factor) over {4, 8, 16} × {1, 2, 3} × {1.5, 3, 5}.  The result is written to
``results/design_choice.json``; the constants of :mod:`agents.controllers.h2` and
:mod:`agents.controllers.hinf` are that file's choices (a test holds them equal).
"""

from __future__ import annotations

import itertools
import time
from pathlib import Path

import numpy as np

from agents.certificate import certify, linearize
from agents.controllers.h2 import design_h2
from agents.controllers.hinf import design_hinf
from benchmarks.cli.args import int_at_least
from benchmarks.measure.evaluate import law_core
from flutter_env._validate import FlutterInputError
from flutter_env.evaluation.runs import PROTOCOL, run_episodes
from flutter_env.records.files import read_record, write_record
from flutter_env.wings import get_wing

#: the record, relative to the working folder (a checkout's root: its results/; never the installed package)
OUT = Path("results") / "design_choice.json"
MACHS = (0.7, 0.9)
RATE_GRID = tuple(float(f"{v:.3g}") for v in np.geomspace(1e-9, 1e-2, 15))
HINF_GRID = tuple({"rho": a, "rho_rate": b, "gamma_factor": g}
                  for a, b, g in itertools.product((4.0, 8.0, 16.0), (1.0, 2.0, 3.0), (1.5, 3.0, 5.0)))
LAWS = ("lqg-gust", "h2-gust", "hinf-sensors")


def candidates(name: str) -> tuple[dict, ...]:
    """The design parameters tried for a law (module docstring)."""
    if name in ("lqg-gust", "h2-gust"):
        return tuple({"rate_weight": r} for r in RATE_GRID)
    if name == "hinf-sensors":
        return HINF_GRID
    raise SystemExit(f"design_choice: unknown law {name!r}; valid: {', '.join(LAWS)}")


def candidate_law(name: str, model, params: dict):
    """The unbound law ``name`` with design parameters ``params`` at the design point."""

    if name == "hinf-sensors":
        return design_hinf(model, PROTOCOL.design_margin, **params)
    return design_h2(model, PROTOCOL.design_margin, "sensors" if name == "lqg-gust" else "partial", **params)


STABLE_RANGE = tuple(float(v) for v in np.round(np.arange(1.0, 1.5 + 1e-9, 0.05), 6))


def stable_over_range(law, mach: float) -> bool:
    """Whether the law's linearised loop, designed and bound at the design point, is stable at
    every q̄ ratio of :data:`STABLE_RANGE`."""

    core = law_core(law, mach)
    bound = law.for_env(core)
    lin = linearize(bound, core.obs_dim)
    return all(certify(bound, core, core.condition(mach, r), lin=lin).stable for r in STABLE_RANGE)


def score(law, mach: float, episodes: int) -> dict:
    """Survivors and rms of ``law`` on the validation records at Mach ``mach``'s design point,
    and whether its loop is stable over :data:`STABLE_RANGE`."""
    kw = {"mach": mach, "qbar_ratio": PROTOCOL.design_margin, "observation": law.observation,
          **PROTOCOL.observation_kwargs(law.observation)}
    r = run_episodes(law, kw, episodes, PROTOCOL.ladder_duration_s, PROTOCOL.validation_seed)
    return {"stable_over_range": stable_over_range(law, mach),
            "survivors": int(round(r["survival_rate"] * episodes)), "episodes": int(episodes),
            "rms_delta_deg_per_mps": r["td_rms_delta_deg_per_mps"],
            "rms_delta_rate_deg_s_per_mps": r["td_rms_delta_rate_deg_s_per_mps"]}


def rank_key(s: dict) -> tuple:
    """Stable over the range first, then most survivors, then the lowest rms δ (a law with no
    survivor ranks by survivors only)."""
    rms = s["rms_delta_deg_per_mps"]
    return (not s.get("stable_over_range", True), -s["survivors"], rms if rms is not None else np.inf)


def choose(name: str, episodes: int, wing: str = "newsom", bar=None) -> dict:
    """Every candidate of ``name`` scored at each Mach number, the choice per Mach number and
    the CPU seconds it took (this process: the tuning budget's classical side)."""
    w = get_wing(wing)
    out: dict = {}
    for mach in MACHS:
        cpu0 = time.process_time()
        model = w.model(mach)
        rows = []
        for params in candidates(name):
            try:
                s = score(candidate_law(name, model, params), mach, episodes)
            except FlutterInputError as exc:  # a candidate with no design (no stabilising solution) is recorded
                s = {"stable_over_range": False, "survivors": 0, "episodes": int(episodes),
                     "rms_delta_deg_per_mps": None,
                     "rms_delta_rate_deg_s_per_mps": None, "error": str(exc).splitlines()[0]}
            rows.append({"params": params, **s})
            if bar is not None:
                bar.update(1)
        best = min(rows, key=rank_key)
        out[f"{mach:g}"] = {"candidates": rows, "chosen": best["params"], "cpu_s": time.process_time() - cpu0}
    return out


def add_arguments(ap) -> None:
    """``flutter-bench design-choice``'s options."""
    ap.add_argument("--laws", default=",".join(LAWS), help=f"comma-separated of {', '.join(LAWS)}")
    ap.add_argument("--episodes", type=int_at_least("episodes", 1), default=64,
                    help="validation episodes per candidate (integer >= 1; default 64)")
    ap.add_argument("--out", default=str(OUT),
                    help="the JSON record (default results/design_choice.json in the working folder)")


def from_args(args) -> dict:
    """Make the design choices of ``args`` (:func:`add_arguments`); write the record, print each choice."""
    from tqdm import tqdm

    laws = [n.strip() for n in args.laws.split(",") if n.strip()]
    total = sum(len(candidates(n)) for n in laws) * len(MACHS)
    record = {"rule": "linearised loop stable over q̄ 1.0-1.5 x q̄_F, then most survivors, then lowest mean rms δ of "
                      "the survivors", "stable_range": list(STABLE_RANGE), "seed": PROTOCOL.validation_seed,
              "seed_range": PROTOCOL.seed_range(PROTOCOL.validation_seed, args.episodes),
              "episodes": args.episodes, "duration_s": PROTOCOL.ladder_duration_s,
              "qbar_ratio": PROTOCOL.design_margin, "sensor_noise_m_s2": PROTOCOL.sensor_noise, "laws": {}}
    out = Path(args.out)
    if out.is_file():  # choices of laws not rerun are kept
        kept = read_record(out).get("laws", {})
        record["laws"] = {n: v for n, v in kept.items() if n not in laws}
    with tqdm(total=total, desc="design choices", unit="design") as bar:
        for n in laws:
            record["laws"][n] = choose(n, args.episodes, bar=bar)
    write_record(out, record)
    for n, per in record["laws"].items():
        for mach, d in per.items():
            best = min(d["candidates"], key=rank_key)
            print(f"{n} Mach {mach}: {d['chosen']}  survivors {best['survivors']}/{best['episodes']}, "
                  f"rms δ {best['rms_delta_deg_per_mps']}")
    return record


if __name__ == "__main__":  # the study's one door is ``flutter-bench design-choice``; this spelling reaches it
    import runpy
    import sys

    sys.argv[1:1] = ["design-choice"]
    runpy.run_module("benchmarks.cli", run_name="__main__")
