"""Does checkpoint selection pick better weights than the last ones? (``flutter-bench selection``)

A run's ``best/`` is the checkpoint its periodic evaluation chose (the protocol's selection
records: validation seeds, :data:`flutter_env.evaluation.protocol.PROTOCOL`'s ``training_eval_*``); its
``final/`` is the weights at the end.  Both are scored on the same fresh reporting records of a
task, as the task is registered (:func:`benchmarks.studies.task_scores.score`: ``episodes`` copies seeded
``seed + i``, one episode each), and compared per run by the exact McNemar test on the paired
outcomes (Holm over the runs given: the declared family).  The protocol asks that the chosen one
is better than the final weights more often than not; a run whose two are the same file is a tie
by construction and is counted as such.

Writes ``selection.json`` and ``selection.md`` to ``--out``.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from agents.controllers.registry import make_controller
from benchmarks.cli.args import duration_arg, int_at_least
from benchmarks.measure.statistics import holm, mcnemar_exact
from benchmarks.studies.task_scores import MAX_DURATION_S, check_duration, nominal_mach, score
from flutter_env._validate import FlutterInputError
from flutter_env.evaluation.protocol import PROTOCOL
from flutter_env.records.files import write_study
from flutter_env.records.markdown import table
from flutter_env.tasks import task, task_wing


def _digest(folder: Path) -> str:
    return hashlib.sha256((folder / "policy.safetensors").read_bytes()).hexdigest()


def compare_run(run: Path, task_id: str, episodes: int, seed: int, duration: float | None = None) -> dict:
    """``best/`` against ``final/`` of one run on the task's records (module docstring)."""
    for part in ("best", "final"):
        if not (run / part / "policy.safetensors").is_file():
            raise FlutterInputError(f"--runs {run}: no {part}/policy.safetensors (a finished training run has both)")
    wing = task_wing(task_id)
    mach = nominal_mach(wing)
    row = {"run": str(run), "same_weights": _digest(run / "best") == _digest(run / "final")}
    outcome = {}
    for part in ("best", "final"):
        law = make_controller(f"ppo:{run / part}", wing, mach)
        s = score(law, task_id, law.observation, episodes, seed, duration)
        outcome[part] = np.asarray(s["episode_survived"], dtype=bool)
        row[part] = {k: s[k] for k in ("survival_rate", "survival_ci95", "rms_delta_deg_per_mps")}
    row["mcnemar"] = mcnemar_exact(outcome["best"], outcome["final"])
    return row


def run(runs: list[Path], task_id: str, episodes: int, seed: int, duration: float | None = None) -> dict:
    duration = check_duration(duration)
    rows = [compare_run(Path(r), task_id, episodes, seed, duration) for r in runs]
    for r, p in zip(rows, holm([r["mcnemar"]["p_value"] for r in rows])):
        r["p_holm"] = p
        b, f = r["best"]["survival_rate"], r["final"]["survival_rate"]
        r["verdict"] = "chosen better" if p < 0.05 and b > f else "final better" if p < 0.05 else "tie"
    return {"task": task_id, "records": {"seed": seed, "episodes": episodes,
                                         "seed_range": PROTOCOL.seed_range(seed, episodes),
                                         **({} if duration is None else {"duration_s": float(duration)})},
            "rows": rows, "chosen_better_or_equal": sum(r["best"]["survival_rate"] >= r["final"]["survival_rate"]
                                                        for r in rows)}


def report(res: dict) -> str:
    rec = res["records"]
    lines = [f"# Checkpoint selection on {res['task']}", "",
             f"Each run's chosen checkpoint (best/) against its final weights on the same {rec['episodes']} "
             f"{rec['seed_range']} records (seeds {rec['seed']} on, the task as registered"
             + ("" if "duration_s" not in rec else f" but for its {rec['duration_s']:g}-s episodes")
             + "); exact McNemar, Holm "
             f"over the {len(res['rows'])} runs.", ""]
    def rms(v):
        return "–" if v is None else f"{v:.3f}"

    cells = [[Path(r["run"]).name, f"{r['best']['survival_rate']:.3f}", f"{r['final']['survival_rate']:.3f}",
              f"{r['mcnemar']['only_a']} / {r['mcnemar']['only_b']}", f"{r['p_holm']:.3g}",
              r["verdict"] + (" (same weights)" if r["same_weights"] else ""),
              f"{rms(r['best']['rms_delta_deg_per_mps'])} / {rms(r['final']['rms_delta_deg_per_mps'])}"]
             for r in res["rows"]]
    lines += table(("run", "chosen survival", "final survival", "only chosen / only final survives", "p (Holm)",
                    "verdict", "rms δ chosen / final (deg per m/s, survivors)"), cells)
    lines += ["", f"The chosen checkpoint survives at least as often as the final weights in "
                  f"{res['chosen_better_or_equal']} of {len(res['rows'])} runs."]
    return "\n".join(lines) + "\n"


def add_arguments(ap) -> None:
    """``flutter-bench selection``'s options."""
    ap.add_argument("--runs", nargs="+", required=True, help="finished training run folders (each with best/, final/)")
    ap.add_argument("--task", required=True, help="the registered task the records come from (e.g. FlutterGoland-v0)")
    ap.add_argument("--episodes", type=int_at_least("episodes", 2), default=200,
                    help="records a policy (integer >= 2; default 200)")
    ap.add_argument("--seed", type=int_at_least("seed", 0), default=PROTOCOL.reporting_seed,
                    help=f"first record's seed (default {PROTOCOL.reporting_seed}, the reporting range)")
    ap.add_argument("--duration", type=duration_arg("duration", MAX_DURATION_S), default=None,
                    help=f"episode length (s, in (0, {MAX_DURATION_S:g}]; default the task's registered time limit)")
    ap.add_argument("--out", default="out/selection", help="folder for selection.json and selection.md")


def from_args(args) -> dict:
    task(args.task)
    res = run(args.runs, args.task, args.episodes, args.seed, args.duration)
    print(write_study(args.out, "selection", res, report(res)))
    return res
