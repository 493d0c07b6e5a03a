"""flutter-bench: the project's one command line (parse, call, print).

    flutter-bench modes --wing newsom --json
    flutter-bench flutter --wing newsom --mach 0.9 --method rfa --json
    flutter-bench describe --wing newsom --out DIR
    flutter-bench evaluate --controller lqr-partial --json
    flutter-bench run --quick
    flutter-bench sweep --algos ppo --obs partial --seeds 5
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from typing import Sequence

from agents.controllers.registry import names as controller_names
from agents.learners.run_config import TrainConfig
from benchmarks.cli import commands
from benchmarks.cli.args import (
    check_out_folder,
    dataclass_options,
    earlier_name,
    flight_mach_arg,
    int_at_least,
    mach_arg,
    nonnegative,
    positive,
    range_arg,
)
from benchmarks.cli.commands import SWEEP_CURRICULUM
from benchmarks.studies import design_choice, ladder, selection, stability
from benchmarks.studies.design_choice import OUT as DESIGN_CHOICE
from benchmarks.studies.grid import DEFAULT_CONTROLLERS, MAX_RUN_ENV_STEPS, Grid
from benchmarks.studies.reproduce import add_arguments as reproduce_arguments
from benchmarks.studies.search import SearchConfig
from benchmarks.studies.sweep_config import SweepConfig
from benchmarks.studies.task_scores import add_arguments as task_arguments
from flutter_env._validate import FlutterInputError
from flutter_env.arguments import MACH_MIN
from flutter_env.evaluation.protocol import PROTOCOL
from flutter_env.wings import WINGS


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def wing_args(sp) -> None:
    sp.add_argument("--wing", default="newsom", help=f"one of {', '.join(WINGS)} (default newsom)")
    sp.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a wing parameter")
    sp.add_argument("--json", action="store_true", help="machine-readable output")


def _add_modes(sub) -> None:
    sp = sub.add_parser("modes", help="natural frequencies of a wing")
    wing_args(sp)
    sp.set_defaults(func=commands.cmd_modes)


def _add_flutter(sub) -> None:
    sp = sub.add_parser("flutter", help="open-loop flutter point")
    wing_args(sp)
    sp.add_argument("--mach", type=mach_arg(False), default=None,
                    help="Mach number in [0, 1) (default: the wing's last)")
    sp.add_argument("--aero", default=None, help="dlm | strip (| theodorsen for the typical section)")
    sp.add_argument("--method", default="rfa", choices=["rfa", "pk"],
                    help="rfa (root locus of the rational fit) | pk (p-k on the tables)")
    sp.add_argument("--sweep", default=None, choices=["density", "velocity"],
                    help="density at the match-point airspeed U = M a, or airspeed at fixed density "
                         "(default: the wing's own)")
    sp.add_argument("--density", type=positive("density", "kg/m^3"), default=None,
                    help="fixed density for a velocity sweep (kg/m^3, > 0)")
    sp.add_argument("--velocity", type=positive("velocity", "m/s"), default=None,
                    help="fixed airspeed for a density sweep (m/s, > 0)")
    sp.set_defaults(func=commands.cmd_flutter)


def _add_describe(sub) -> None:
    sp = sub.add_parser("describe", help="the wing's card and pictures (planform, modes, root locus)")
    wing_args(sp)
    sp.add_argument("--out", default=None, help="folder for card.md and PNG figures")
    sp.set_defaults(func=commands.cmd_describe)


def _add_gust(sub) -> None:
    sp = sub.add_parser("gust", help="von Kármán forming filter at the wing's airspeed, against the exact PSD")
    wing_args(sp)
    sp.add_argument("--mach", type=mach_arg(False), default=None, help="Mach number in [0, 1)")
    earlier_name(sp, sp.add_argument("--gust-intensity", type=positive("gust_intensity", "m/s"), default=1.0,
                                     help="rms gust velocity σ_w (m/s, > 0)"), "--sigma")
    sp.add_argument("--scale", type=positive("scale", "m"), default=None, help="scale length L (m, > 0), default 762")
    sp.add_argument("--band-factor", type=positive("band_factor"), default=1.5,
                    help="band top as a multiple of the highest mode (> 0)")
    sp.add_argument("--out", default=None, help="folder for the PSD comparison plot")
    sp.set_defaults(func=commands.cmd_gust)


def _add_paper(sub) -> None:
    sp = sub.add_parser("paper", help="the paper's study redone on the wing: report.md, report.json, figures")
    wing_args(sp)
    sp.add_argument("--out", default="out/paper", help="folder for the report (default out/paper)")
    sp.add_argument("--no-progress", action="store_true", help="no progress bar")
    sp.set_defaults(func=commands.cmd_paper)


def _add_evaluate(sub) -> None:
    sp = sub.add_parser("evaluate", help="metrics of a control law at a condition")
    wing_args(sp)
    sp.add_argument("--controller", default="lqr-partial",
                    help=f"{' | '.join(controller_names())} | ppo:PATH | statespace:PATH (default lqr-partial)")
    sp.add_argument("--mach", type=flight_mach_arg(), default=0.9, help=f"Mach number in [{MACH_MIN:g}, 1)")
    sp.add_argument("--qbar-ratio", type=positive("qbar_ratio"), default=PROTOCOL.design_margin,
                    help="dynamic pressure / open-loop flutter q̄ (> 0)")
    sp.add_argument("--episodes", type=int_at_least("episodes", 0), default=PROTOCOL.ladder_episodes,
                    help=f"time-domain episodes (integer >= 0; 0: frequency domain only; default "
                         f"{PROTOCOL.ladder_episodes}, the ladder's)")
    sp.add_argument("--duration", type=positive("duration", "s"), default=PROTOCOL.ladder_duration_s,
                    help=f"episode length (s, > 0; default {PROTOCOL.ladder_duration_s:g})")
    sp.add_argument("--seed", type=int_at_least("seed", 0), default=PROTOCOL.reporting_seed,
                    help=f"episode i uses seed + i (integer >= 0; default {PROTOCOL.reporting_seed}, the protocol's "
                         "reporting records)")
    sp.add_argument("--actuator", default="limited", choices=["limited", "ideal"], help="limited (default) | ideal")
    sp.add_argument("--gust-intensity", type=nonnegative("gust_intensity", "m/s"), default=1.0,
                    help="rms gust velocity (m/s, >= 0)")
    sp.add_argument("--env-kwarg", action="append", metavar="NAME=VALUE", help="any environment argument")
    sp.add_argument("--boundary", action="store_true",
                    help="also the survival curve over the protocol's q̄ ladder, its survival boundary and the "
                         "small-signal boundary")
    sp.set_defaults(func=commands.cmd_evaluate)


def _add_train(sub) -> None:
    sp = sub.add_parser("train", help="train an agent on the batched twin")
    sp.add_argument("--json", action="store_true", help="machine-readable output")
    dataclass_options(sp, TrainConfig)  # --algo, --obs, --timesteps, --seed, --n-envs, --config, --eval-*, ...
    sp.add_argument("--out", default=None, help="run folder (default runs/ALGO-OBS-seedS); must be new or empty")
    sp.add_argument("--force", action="store_true", help="replace a non-empty --out folder")
    sp.add_argument("--resume", default=None,
                    help="run folder to continue from its checkpoint, with its recorded options")
    sp.add_argument("--task", default=None, metavar="ID",
                    help="a registered task id (flutter_env.tasks, e.g. FlutterGoland-v0): its environment "
                         "arguments, under any --env-kwarg")
    sp.add_argument("--env-kwarg", action="append", metavar="NAME=VALUE",
                    help="environment argument, e.g. mach=0.7 or wing=goland")
    sp.add_argument("--curriculum", default=None, metavar="Q:S",
                    help="train at q̄ ratio Q until a periodic evaluation survives a share >= S, then on the "
                         "q̄ distribution of --env-kwarg qbar_ratio=LOW:HIGH (the sweep's default: 1.5:0.5)")
    sp.add_argument("--no-progress", action="store_true", help="no progress bar")
    sp.set_defaults(func=commands.cmd_train)


def _add_run(sub) -> None:
    sp = sub.add_parser("run", help="the benchmark suite: every controller across the envelope, one report")
    sp.add_argument("--out", default="out/bench",
                    help="folder for results.json, results.csv, report.md and the figures (default out/bench)")
    sp.add_argument("--quick", action="store_true",
                    help="reduced grid: Mach 0.9, q̄ ratios 1, 1.5, 2, 20 × 10 s a cell (about a minute on two cores)")
    sp.add_argument("--jobs", type=int_at_least("jobs", 1), default=None,
                    help="local processes (integer >= 1; default: up to 2)")
    sp.add_argument("--controllers", default=None,
                    help=f"comma-separated (default: {', '.join(DEFAULT_CONTROLLERS)})")
    sp.add_argument("--add", action="append", metavar="NAME",
                    help="add a law to the default ones: a registered name, ppo:PATH or statespace:PATH")
    sp.add_argument("--backend", default="local", choices=["local", "ray"],
                    help="local processes (default) | ray (tasks on a Ray cluster: the 'ray' extra)")
    sp.add_argument("--address", default=None, help="Ray cluster address (default: RAY_ADDRESS, else a local Ray)")
    sp.add_argument("--max-env-steps", type=int_at_least("max-env-steps", 1), default=MAX_RUN_ENV_STEPS,
                    help="refuse a grid whose env steps (every episode to its end) exceed this, before any work "
                         f"(integer >= 1; default {MAX_RUN_ENV_STEPS:.0e}, about 13 x the default grid)")
    dataclass_options(sp, Grid, quick=Grid.QUICK)  # --machs, --qbar-ratios, --gust-intensities, --episodes, ...
    sp.add_argument("--json", action="store_true", help="machine-readable output")
    sp.add_argument("--no-progress", action="store_true", help="no progress bar")
    sp.set_defaults(func=commands.cmd_run)


def _add_sweep(sub) -> None:
    sp = sub.add_parser("sweep", help="train every (algorithm, observation, seed) on the train split, judge on the "
                                      "held-out test split with the classical laws, aggregate (IQM, bootstrap CIs)")
    dataclass_options(sp, SweepConfig)  # --algos --obs --seeds --families --timesteps --n-envs --split ...
    earlier_name(sp, sp.add_argument("--train-qbar-ratio", type=range_arg("train_qbar_ratio"), default=None,
                                     help="the train split's q̄ ratio range LOW:HIGH (default 1.0:2.0)"), "--train-qbar")
    sp.add_argument("--train-at-design-point", action="store_true",
                    help="train at the environment's design point only (Mach 0.9, 1.5 × q̄_F, 1 m/s; no curriculum) "
                         "instead of the train split, as ppo-full and ppo-partial-design were")
    either = sp.add_mutually_exclusive_group()
    either.add_argument("--curriculum", default=None, metavar="Q:S",
                        help="train at q̄ ratio Q until a periodic evaluation survives a share >= S, then on the "
                             f"train split's q̄ range (default {SWEEP_CURRICULUM})")
    either.add_argument("--no-curriculum", action="store_true",
                        help="draw q̄ from the train split's range from the start")
    sp.add_argument("--randomise", default=None, metavar="NAME[=LOW:HIGH],...",
                    help="domain randomisation of the train split, drawn per episode: authority (default "
                         "0.8:1.2, both actuator limits), lag (0:0.01 s), noise (0:0.05 m/s², accelerometers), "
                         "loop_gain (0.85:1.2) and loop_delay (0:1 steps, each whole step equally likely): "
                         "robust training's loop perturbations")
    sp.add_argument("--policies", default=None, metavar="NAME,...",
                    help="no training: judge these registered learned laws (e.g. ppo-partial,sac-partial; each a "
                         "family of one seed) against the classical laws on the split")
    sp.add_argument("--reaggregate", action="store_true",
                    help="no training, no evaluation: recompute --out's aggregate from its evaluations on disk")
    sp.add_argument("--out", default="out/sweep", help="folder of runs, evaluations and the aggregate report")
    sp.add_argument("--jobs", type=int_at_least("jobs", 1), default=None,
                    help="local processes, one run or evaluation each (integer >= 1; default 1)")
    sp.add_argument("--backend", default="local", choices=["local", "ray"],
                    help="local (default) | ray (each training a Ray Tune trial, each evaluation a Ray task: "
                         "the 'ray' extra)")
    sp.add_argument("--address", default=None, help="Ray cluster address (default: RAY_ADDRESS, else a local Ray)")
    sp.add_argument("--storage", default=None,
                    help="Ray Tune storage (default OUT/tune; on several machines a folder all mount, or a cloud URI)")
    sp.add_argument("--ray-tasks", action="store_true",
                    help="with --backend ray: trainings as plain Ray tasks instead of Tune trials")
    sp.add_argument("--json", action="store_true", help="machine-readable output")
    sp.add_argument("--no-progress", action="store_true", help="no progress bars")
    sp.set_defaults(func=commands.cmd_sweep)


def _add_search(sub) -> None:
    sp = sub.add_parser("search", help="tune one learner family's hyperparameters on validation records (Optuna "
                                       "TPE, median pruning, a declared CPU budget; resumable)")
    dataclass_options(sp, SearchConfig)  # --algo --obs --task --trials --budget-cpu-hours --trial-timesteps ...
    sp.add_argument("--env-kwarg", action="append", metavar="NAME=VALUE",
                    help="environment argument, over the task's (e.g. mach=0.7 or qbar_ratio=1.0:2.0)")
    sp.add_argument("--space", default=None, metavar="FILE.json",
                    help="search space entries replacing the learner's defaults (agents/learners/search_space.py)")
    sp.add_argument("--out", required=True, help="the search's folder (new, or one to continue)")
    sp.add_argument("--keep-from", default=None, metavar="SEARCH",
                    help="a finished search of the same settings: a new --out starts with its trials that today's "
                         "pruner leaves unchanged (benchmarks/studies/search_replay.py), then goes on")
    sp.add_argument("--check-selection", action="store_true",
                    help="after the search: each trial's selected checkpoint against its final weights on fresh "
                         "validation records (selection.json)")
    sp.add_argument("--json", action="store_true", help="the tuning record as JSON")
    sp.add_argument("--no-progress", action="store_true", help="no progress bar")
    sp.set_defaults(func=commands.cmd_search)


def _add_tuning(sub) -> None:
    sp = sub.add_parser("tuning", help="both sides' tuning budgets in one record: the searches' and the classical "
                                       "design choices' candidates, CPU-hours, records and chosen values")
    sp.add_argument("searches", nargs="+", help="search folders (flutter-bench search --out)")
    sp.add_argument("--design-choice", default=str(DESIGN_CHOICE),
                    help="the classical design choices' record (default results/design_choice.json in the working "
                         "folder)")
    sp.add_argument("--out", required=True, help="the record to write (JSON)")
    sp.set_defaults(func=commands.cmd_tuning)


def _add_split_design(sub) -> None:
    sp = sub.add_parser("split-design", help="choose test-split conditions that discriminate, on validation "
                                             "records (benchmarks/studies/split_design.py); writes OUT/split.json "
                                             "and design.json")
    sp.add_argument("--episodes", type=int_at_least("episodes", 1), default=100,
                    help="validation episodes a candidate and reference law (integer >= 1; default 100)")
    sp.add_argument("--tests", type=int_at_least("tests", 1), default=240,
                    help="paired tests the verdict corrects over (Holm), for the power calculation (default 240)")
    sp.add_argument("--split-episodes", type=int_at_least("split_episodes", 1), default=None,
                    help="episodes a condition of the split (default: the power calculation's)")
    sp.add_argument("--out", default="out/split-design", help="folder for validation.json, split.json, design.json")
    sp.add_argument("--json", action="store_true", help="the design record as JSON")
    sp.add_argument("--no-progress", action="store_true", help="no progress bar")
    sp.set_defaults(func=commands.cmd_split_design)


def _add_compare(sub) -> None:
    sp = sub.add_parser("compare", help="paired comparisons of two laws on common records: exact McNemar per "
                                        "condition, Holm over all, the split's aggregate with a joint bootstrap")
    sp.add_argument("--pair", action="append", nargs=2, default=[], metavar=("A", "B"),
                    help="two law names (evaluation files' names); repeat for each pair of the declared family")
    sp.add_argument("--contest", action="store_true",
                    help="instead of --pair: at each condition the best classical law against the best learned law "
                         "(contest.json, contest.md; one --evaluations folder)")
    sp.add_argument("--evaluations", action="append", default=[], metavar="DIR",
                    help="a sweep folder whose evaluations/ hold split evaluations (repeatable; searched in order)")
    sp.add_argument("--ladder", default=None, metavar="FILE", help="a ladder.json (the reporting records)")
    sp.add_argument("--out", default=None, help="folder for compare.json and compare.md (default: print only)")
    sp.set_defaults(func=commands.cmd_compare)


def _add_promote(sub) -> None:
    sp = sub.add_parser("promote", help="copy a sweep family's median seed (by validation score) as a policy folder")
    sp.add_argument("--sweep", required=True, help="the sweep's --out folder")
    sp.add_argument("--family", required=True, help="ALGO-OBS, e.g. ppo-partial")
    sp.add_argument("--to", required=True, help="policy folder to write (e.g. agents/policies/ppo-partial)")
    sp.add_argument("--task", default=None, metavar="ID", help="the task the runs were trained on (flutter-bench "
                                                               "train --task): recorded as the policy's trained_on")
    sp.set_defaults(func=commands.cmd_promote)


def _add_tasks(sub) -> None:
    sp = sub.add_parser("tasks", help="reference scores of the registered task ids (random, open loop, the "
                                      "classical laws, a learned law)")
    task_arguments(sp)
    sp.add_argument("--json", action="store_true", help="machine-readable output")
    sp.set_defaults(func=commands.cmd_tasks)


def _add_studies(sub) -> None:
    """The design-point studies, each its module's options and ``from_args``."""
    for name, module, text in (
            ("ladder", ladder, "every law at each Mach number's design point on the reporting records (200 × 60 s)"),
            ("stability", stability, "loop margins at the design points: linearised, and measured on the engine"),
            ("design-choice", design_choice, "the classical laws' free parameters chosen on validation records"),
            ("selection", selection, "training runs' chosen checkpoints against their final weights on fresh "
                                     "records")):
        sp = sub.add_parser(name, help=text)
        module.add_arguments(sp)
        sp.set_defaults(func=lambda args, m=module: m.from_args(args) and 0)


def _add_reproduce(sub) -> None:
    sp = sub.add_parser("reproduce", help="regenerate every generated table of README.md and docs/ (--quick: from "
                                          "the shipped result files; --check: fail on a stale one)")
    reproduce_arguments(sp)
    sp.add_argument("--json", action="store_true", help="machine-readable output")
    sp.set_defaults(func=commands.cmd_reproduce)


def _add_submit(sub) -> None:
    sp = sub.add_parser("submit", help="judge a law of your own (a .npz/.mat state-space file or a policy folder) "
                                       "on the reporting records beside the shipped laws; writes a results card")
    sp.add_argument("path", help="law file (.npz or .mat: A, B, C, D, observation[, dt]) or policy folder")
    sp.add_argument("--name", required=True, help="the law's name on the card (a-z, 0-9, '.', '_', '-')")
    sp.add_argument("--out", default=None, help="card folder, new or empty (default submissions/NAME)")
    sp.add_argument("--episodes", type=int_at_least("episodes", 1), default=None,
                    help="episodes a condition (integer >= 1; default: the split's, 100)")
    sp.add_argument("--duration", type=positive("duration", "s"), default=None,
                    help="episode length (s, > 0; default: the split's, 20)")
    sp.add_argument("--no-empirical", action="store_true", help="linearised margins only (no engine batch)")
    sp.add_argument("--results", default=None, metavar="DIR",
                    help="the shipped verdict's folder whose evaluations are reused (default: the one the package "
                         "ships, benchmarks/data/verdict-shipped)")
    sp.add_argument("--json", action="store_true", help="the whole card as JSON")
    sp.set_defaults(func=commands.cmd_submit)


ADDERS = (_add_modes, _add_flutter, _add_describe, _add_gust, _add_paper,
          _add_evaluate, _add_train, _add_run, _add_sweep, _add_search, _add_tuning, _add_split_design, _add_promote,
          _add_compare, _add_tasks, _add_studies, _add_reproduce, _add_submit)


def build_parser() -> argparse.ArgumentParser:
    """The parser: one sub-command each from :data:`ADDERS`."""
    p = _Parser(prog="flutter-bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    for add in ADDERS:
        add(sub)
    return p


#: the commands whose --out names a file, not a folder
FILE_OUTPUT = ("tuning", "design-choice")


def _terminated(signum, frame) -> None:
    """SIGTERM (a scheduler's or ``kill``'s stop) raised as Ctrl-C is, marked: every command's
    orderly stop (what was kept, how to continue) then runs for it too; exit 143."""
    stop = KeyboardInterrupt()
    stop.signal = "SIGTERM"
    raise stop


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # bad options (one line already printed, code 2) or --help (0)
        return int(exc.code or 0)
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        if getattr(args, "out", None) is not None and args.command not in FILE_OUTPUT:
            check_out_folder(args.out)
        return int(args.func(args) or 0)
    except FlutterInputError as exc:
        print(f"flutter-bench: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        term = getattr(exc, "signal", None) == "SIGTERM"
        print(f"\nflutter-bench: {exc or 'interrupted'}{' (SIGTERM)' if term else ''}", file=sys.stderr)
        return 143 if term else 130
    except BrokenPipeError:  # the reader went away (`| head`): stop quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    finally:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
