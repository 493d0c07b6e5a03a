"""The ladder: every law at each Mach number's design point on the reporting records
(``flutter-bench ladder``).

Each law is designed once (model-based laws on the nominal model at 1.5 × q̄_F, then frozen;
learned laws as shipped) and run through the engine (:func:`benchmarks.measure.evaluate.evaluate_cell`)
at its Mach number's design point: von Kármán σ_w = 1 m/s, the limited actuator with the
paper's 12 deg and 1200 deg/s, the protocol's accelerometer noise for the laws on the
``sensors`` observation, ``PROTOCOL.ladder_episodes`` × ``PROTOCOL.ladder_duration_s`` episodes
seeded from ``PROTOCOL.reporting_seed`` (the reporting range: no design choice saw them).

Per Mach number: the table of survival and rms (with the linearised loop's rms and flutter-mode
damping), the paired ranking (:func:`benchmarks.report.suite.paired_table`: every pair of
laws, exact McNemar with Holm over all pairs), and ``lqg-gust`` against every other law on the same records.
Writes ``ladder.json`` (per-episode data included) and ``ladder.md`` to ``--out``.
"""

from __future__ import annotations

import time
from pathlib import Path

from agents.controllers.registry import make_controller
from benchmarks.cli.args import int_at_least, positive, registered_laws
from benchmarks.measure.evaluate import evaluate_cell
from benchmarks.report.format import episode_key
from benchmarks.report.ladder import ladder_report
from flutter_env.evaluation.protocol import PROTOCOL
from flutter_env.records.files import read_record, write_study
from flutter_env.wings import get_wing

#: every law of the shipped ladder (results/ladder): a full run reproduces it
LAWS = ("lqr-partial", "lqg-sensors", "mpc", "mpc-sensors", "hinf-sensors", "lqg-gust", "h2-gust", "mpc-gust",
        "ppo-full", "ppo-partial-design", "ppo-partial", "sac-partial", "rppo-sensors", "open-loop", "lqr-full",
        "lqr-weighted", "ppo-partial-h4", "residual-lqg-gust", "ppo-partial-robust", "ppo-sensors-h4", "td3-partial",
        "ppo-partial-searched", "rppo-partial")
MACHS = (0.9, 0.7)


def run_ladder(laws=LAWS, machs=MACHS, episodes: int = PROTOCOL.ladder_episodes,
               duration: float = PROTOCOL.ladder_duration_s, seed: int = PROTOCOL.reporting_seed, bar=None) -> dict:
    """Every law at every Mach number's design point (module docstring)."""

    wing = get_wing("newsom")
    rows, eps = [], {}
    for mach in machs:
        for name in laws:
            t0 = time.perf_counter()
            ctrl = make_controller(name, wing, mach)
            ev = evaluate_cell(ctrl, name, wing, mach, PROTOCOL.design_margin, episodes=episodes, duration=duration,
                               seed=seed, analytic_boundary=False)
            key = episode_key(name, mach, PROTOCOL.design_margin, 1.0)
            eps[key] = ev["episode_data"]
            rows.append({"controller": name, "mach": mach, "qbar_ratio": PROTOCOL.design_margin,
                         "gust_intensity_m_s": 1.0, "observation": ctrl.observation,
                         "sensor_noise_m_s2": PROTOCOL.observation_kwargs(ctrl.observation).get("sensor_noise", 0.0),
                         **{k: ev.get(k) for k in ("survival_rate", "td_rms_delta_deg_per_mps", "td_rms_delta_ci_low",
                                                   "td_rms_delta_ci_high", "td_rms_delta_rate_deg_s_per_mps",
                                                   "limit_fraction", "lin_rms_delta_deg_per_mps",
                                                   "flutter_mode_damping", "closed_loop_max_abs_eig")},
                         "wall_s": round(time.perf_counter() - t0, 2)})
            if bar is not None:
                bar.update(1)
    return {"protocol": PROTOCOL.to_json(), "records": {"seed": seed, "episodes": episodes, "duration_s": duration,
                                                        "seed_range": PROTOCOL.seed_range(seed, episodes)},
            "rows": rows, "episodes": eps}


def merge(old: dict, new: dict) -> dict:
    """``old`` with the rows and episodes of ``new``'s laws replaced (the records must agree)."""
    if old["records"] != new["records"]:
        raise SystemExit(f"--update: the records differ ({old['records']} against {new['records']})")
    laws = {r["controller"] for r in new["rows"]}
    rows = []
    for r in old["rows"]:  # each law keeps its place
        if r["controller"] in laws:
            rows += [n for n in new["rows"] if n["controller"] == r["controller"] and n["mach"] == r["mach"]]
        else:
            rows.append(r)
    rows += [n for n in new["rows"] if n not in rows]
    eps = {k: v for k, v in old["episodes"].items() if k.split("|")[0] not in laws}
    eps.update(new["episodes"])
    return {**old, "rows": rows, "episodes": eps}


def add_arguments(ap) -> None:
    """``flutter-bench ladder``'s options."""
    ap.add_argument("--laws", default=",".join(LAWS), help="comma-separated registered laws")
    ap.add_argument("--episodes", type=int_at_least("episodes", 2), default=PROTOCOL.ladder_episodes,
                    help=f"episodes a law (integer >= 2; default {PROTOCOL.ladder_episodes})")
    ap.add_argument("--duration", type=positive("duration", "s"), default=PROTOCOL.ladder_duration_s,
                    help=f"episode length (s, > 0; default {PROTOCOL.ladder_duration_s:g})")
    ap.add_argument("--out", default="out/ladder", help="folder for ladder.json and ladder.md (default out/ladder)")
    ap.add_argument("--update", action="store_true",
                    help="rerun only --laws and replace their rows in --out's ladder.json (same records)")


def from_args(args) -> dict:
    """Run the ladder of ``args`` (:func:`add_arguments`); write and print its report."""
    from tqdm import tqdm

    laws = registered_laws(args.laws)
    with tqdm(total=len(laws) * len(MACHS), desc="ladder", unit="law") as bar:
        ladder = run_ladder(laws, episodes=args.episodes, duration=args.duration, bar=bar)
    out = Path(args.out)
    if args.update and (out / "ladder.json").is_file():
        ladder = merge(read_record(out / "ladder.json"), ladder)
    print(write_study(out, "ladder", ladder, ladder_report(ladder)))
    return ladder


if __name__ == "__main__":  # the study's one door is ``flutter-bench ladder``; this spelling reaches it
    import runpy
    import sys

    sys.argv[1:1] = ["ladder"]
    runpy.run_module("benchmarks.cli", run_name="__main__")
