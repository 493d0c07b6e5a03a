"""Stability as a flutter engineer reads it, for every law: the linearised loop margins against
the empirical ones (``flutter-bench stability``).

Linearised (:mod:`agents.margins`): the sampled loop broken at the actuator command at each Mach
number's design point (1.5 × q̄_F) — gain margins up and down, phase and delay margins, the
symmetric disk margin — and, for the laws on the accelerometers, the loop broken at each
accelerometer in turn; the robust flutter boundaries (6 dB / 45 deg, and the 6 dB disk) over the
protocol's q̄ ladder.

Empirical: the same law in the environment with a known perturbation between its command and
the actuator (``loop_gain``, ``loop_delay``), every perturbation's episodes in one engine batch at
the design point (``PROTOCOL.boundary_episodes`` × ``boundary_duration_s``, σ_w = 1 m/s, the
limited actuator, the reporting records of the survival curve): the empirical gain margin up
(down) is the last gain of 1, 2, … 20 dB (-1 … -20 dB) before the first at which survival's
Wilson 95 % lower bound falls below the protocol's level, the delay margin likewise over 1 … 20
steps (2 … 40 ms).  A margin beyond the grid is reported as "> its end"; a law that fails the
level unperturbed has none.  For a linear law the two agree where the loop stays linear; the
limits (saturation) and, for a learned law, its nonlinearity, are what separate them.

Where the paper stands: its Q = 0 laws (``lqr-full``, ``lqr-partial``) at the design point and at
+50 % (2.25 × q̄_F).  Writes ``stability.json`` and ``stability.md`` to ``--out``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agents.controllers.registry import make_controller
from agents.margins import law_margins, margin_curve
from benchmarks.cli.args import registered_laws
from benchmarks.measure.evaluate import law_core
from benchmarks.report.stability import stability_report
from flutter_env._validate import FlutterInputError
from flutter_env.config import EnvConfig
from flutter_env.evaluation.engine import run_batch
from flutter_env.evaluation.episodes import Cell
from flutter_env.evaluation.runs import PROTOCOL, wilson_interval
from flutter_env.records.files import read_record, write_study
from flutter_env.wings import get_wing

#: every law of the shipped margins (results/stability): a full run reproduces them (the robust law's
#: margins beside its study: results/study-robust/margins)
LAWS = ("lqr-full", "lqr-partial", "lqg-sensors", "hinf-sensors", "lqg-gust", "h2-gust", "ppo-partial", "sac-partial",
        "td3-partial", "rppo-sensors", "ppo-partial-searched", "ppo-partial-design", "ppo-full", "residual-lqg-gust",
        "rppo-partial")
MACHS = (0.9, 0.7)
GAIN_DB = tuple(float(v) for v in range(1, 21))
DELAY_STEPS = tuple(range(1, 21))
PAPER_LAWS = ("lqr-full", "lqr-partial")
PAPER_RATIOS = (1.5, 2.25)


def _core(law, mach: float, ratio: float):
    return law_core(law, mach, ratio)


def linearised(name: str, law, mach: float) -> dict:
    """Margins at the design point (command, and each accelerometer) and the robust boundaries."""

    core = _core(law, mach, PROTOCOL.design_margin)
    bound = law.for_env(core)
    out = law_margins(bound, core)
    curve = margin_curve(bound, core, mach, PROTOCOL.ladder_ratios, design_ratio=PROTOCOL.design_margin)
    out.update({k: curve[k] for k in ("robust_mil_boundary_ratio", "robust_disk_boundary_ratio", "robust_mil_status",
                                      "robust_disk_status")})
    return out


def _last_passing(values, passes) -> tuple[float | None, bool]:
    """The last grid value before the first failing one; (None, False) where the first fails,
    (end, True) where none fails ("beyond the grid")."""
    last = None
    for v, ok in zip(values, passes):
        if not ok:
            return last, False
        last = v
    return last, True


def empirical(law, mach: float, episodes: int = PROTOCOL.boundary_episodes,
              duration: float = PROTOCOL.boundary_duration_s) -> dict:
    """The empirical margins of the module docstring (one engine batch)."""

    r = PROTOCOL.design_margin
    cells = [Cell(r)] + [Cell(r, loop_gain=10 ** (db / 20)) for db in GAIN_DB]
    cells += [Cell(r, loop_gain=10 ** (-db / 20)) for db in GAIN_DB] + [Cell(r, loop_delay=n) for n in DELAY_STEPS]
    cfg = EnvConfig.from_kwargs(mach=mach, qbar_ratio=r, observation=law.observation,
                                **PROTOCOL.observation_kwargs(law.observation))
    seed = PROTOCOL.reporting_seed + PROTOCOL.boundary_seed_offset
    eps, stats = run_batch(law, cfg, cells, episodes, duration, seed)
    surv = [int(e.survived.sum()) for e in eps]
    ok = [wilson_interval(s, episodes)[0] >= PROTOCOL.boundary_level for s in surv]
    g = len(GAIN_DB)
    up, up_beyond = _last_passing(GAIN_DB, ok[1:1 + g])
    down, down_beyond = _last_passing(GAIN_DB, ok[1 + g:1 + 2 * g])
    delay, delay_beyond = _last_passing(DELAY_STEPS, ok[1 + 2 * g:])
    nominal = ok[0]
    dt = cfg.dt
    return {"nominal_passes": nominal, "nominal_survivors": surv[0], "episodes": episodes, "duration_s": duration,
            "seed": seed, "gain_margin_up_db": up if nominal else None, "gain_up_beyond_grid": up_beyond,
            "gain_margin_down_db": None if (down is None or not nominal) else -down,
            "gain_down_beyond_grid": down_beyond,
            "delay_margin_ms": None if (delay is None or not nominal) else 1e3 * delay * dt,
            "delay_beyond_grid": delay_beyond, "survivors": surv, "env_steps": stats.env_steps}


def paper_laws() -> list[dict]:
    """The paper's Q = 0 laws' margins at the design point and at +50 % (module docstring)."""

    rows = []
    for mach in MACHS:
        for name in PAPER_LAWS:
            law = make_controller(name, get_wing("newsom"), mach)
            for ratio in PAPER_RATIOS:
                core = _core(law, mach, ratio)
                rows.append({"controller": name, "mach": mach, "qbar_ratio": ratio,
                             **law_margins(law.for_env(core), core, sensors=False)["command"]})
    return rows


def run(laws=LAWS, machs=MACHS, empirical_too: bool = True, bar=None) -> dict:
    rows = []
    for mach in machs:
        for name in laws:
            law = make_controller(name, get_wing("newsom"), mach)
            row = {"controller": name, "mach": mach, "linearised": linearised(name, law, mach)}
            if empirical_too:
                row["empirical"] = empirical(law, mach)
            rows.append(row)
            if bar is not None:
                bar.update(1)
    return {"protocol": PROTOCOL.to_json(), "gain_grid_db": list(GAIN_DB), "delay_grid_steps": list(DELAY_STEPS),
            "rows": rows, "paper_laws": paper_laws()}


def add_arguments(ap) -> None:
    """``flutter-bench stability``'s options."""
    ap.add_argument("--laws", default=",".join(LAWS), help="comma-separated registered laws")
    ap.add_argument("--no-empirical", action="store_true", help="the linearised margins only (seconds)")
    ap.add_argument("--out", default="out/stability",
                    help="folder for stability.json and stability.md (default out/stability)")
    ap.add_argument("--update", action="store_true",
                    help="keep OUT/stability.json's rows of the other laws, replace those of --laws")


def from_args(args) -> dict:
    """Run the stability study of ``args`` (:func:`add_arguments`); write and print its report."""
    from tqdm import tqdm

    laws = registered_laws(args.laws)
    with np.errstate(all="ignore"), tqdm(total=len(laws) * len(MACHS), desc="margins", unit="law") as bar:
        res = run(laws, empirical_too=not args.no_empirical, bar=bar)
    out = Path(args.out)
    if args.update and (out / "stability.json").is_file():
        res = merged(read_record(out / "stability.json"), res, laws)
    print(write_study(out, "stability", res, stability_report(res), default=float))
    return res


def merged(old: dict, new: dict, laws) -> dict:
    """``new``'s rows of ``laws`` in place of ``old``'s, the other laws' rows kept (``--update``);
    refused where the protocol or the grids differ (the rows would not be comparable)."""
    for key in ("protocol", "gain_grid_db", "delay_grid_steps"):
        if old.get(key) != new[key]:
            raise FlutterInputError(f"--update: the stability record's {key} differs from this run's; rerun every "
                                    "law into a new --out")
    keep = [r for r in old["rows"] if r["controller"] not in set(laws)]
    return {**new, "rows": keep + new["rows"]}


if __name__ == "__main__":  # the study's one door is ``flutter-bench stability``; this spelling reaches it
    import runpy
    import sys

    sys.argv[1:1] = ["stability"]
    runpy.run_module("benchmarks.cli", run_name="__main__")
