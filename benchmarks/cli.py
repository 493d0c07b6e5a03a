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
import json
import math
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from flutter_env._validate import FlutterInputError, check_nonnegative, check_positive

#: the sweep's curriculum: the design margin's q̄ ratio until half the design-point
#: evaluation episodes survive (measured: without it no agent learns on the train split)
SWEEP_CURRICULUM = "1.5:0.5"


def _parse_sets(items: Sequence[str] | None) -> dict:
    out = {}
    for item in items or []:
        if "=" not in item or not item.split("=", 1)[0].strip():
            raise FlutterInputError(f"--set expects NAME=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def _wing(args):
    from flutter_env.wings import get_wing

    return get_wing(args.wing, **_parse_sets(getattr(args, "set", None)))


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _print(obj: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(_jsonable(obj), indent=2))
        return
    width = max(len(k) for k in obj)
    for k, v in obj.items():
        if isinstance(v, float):
            v = f"{v:.6g}"
        elif isinstance(v, (list, tuple)) and v and isinstance(v[0], float):
            v = ", ".join(f"{x:.4g}" for x in v)
        print(f"{k:<{width}}  {v}")


def cmd_modes(args) -> int:
    wing = _wing(args)
    st = wing.structure()
    freqs = st.natural_frequencies / (2 * math.pi)
    _print({"wing": wing.name, "frequencies_hz": [float(f) for f in freqs], "labels": list(st.labels)}, args.json)
    return 0


def cmd_flutter(args) -> int:
    from flutter_env.summaries import flutter_summary

    wing = _wing(args)
    out = flutter_summary(wing, args.mach, args.aero, args.method, args.sweep, args.density, args.velocity)
    _print(out, args.json)
    return 0


def cmd_describe(args) -> int:
    from flutter_env.card import describe_wing

    wing = _wing(args)
    card = describe_wing(wing, args.out)
    if args.json:
        _print(card, True)
    else:
        print(card["markdown"])
    return 0


def cmd_gust(args) -> int:
    from flutter_env.summaries import gust_summary

    wing = _wing(args)
    out = gust_summary(wing, args.mach, args.sigma, args.scale, args.band_factor, args.out)
    _print(out, args.json)
    return 0


def cmd_paper(args) -> int:
    from benchmarks.paper_report import build_report

    wing = _wing(args)
    data = build_report(wing, args.out, progress=not args.no_progress)
    if args.json:
        _print({k: v for k, v in data.items() if k != "markdown"}, True)
    else:
        print(data["markdown"])
    return 0


def _env_kwargs(items: Sequence[str] | None) -> dict:
    """``--env-kwarg NAME=VALUE``: numbers, 'a,b' ranges as (low, high) (drawn uniformly),
    'a|b|c' as a list (one picked per episode), anything else as text; validated as a whole
    by :class:`flutter_env.config.EnvConfig` before any work."""
    out = {}
    for item in items or []:
        if "=" not in item or not item.split("=", 1)[0].strip():
            raise FlutterInputError(f"--env-kwarg needs NAME=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        if "|" in v:
            try:
                out[k.strip()] = [float(p) for p in v.split("|")]
                continue
            except ValueError:
                raise FlutterInputError(f"--env-kwarg {k.strip()}: 'a|b|...' must list numbers, got {v!r}") from None
        parts = v.split(",")
        try:
            vals = [float(p) for p in parts]
            out[k.strip()] = vals[0] if len(vals) == 1 else tuple(vals)
        except ValueError:
            out[k.strip()] = v
    return out


def _check_env(**kw) -> None:
    from flutter_env.config import EnvConfig

    EnvConfig.from_kwargs(**kw)


def cmd_evaluate(args) -> int:
    from agents.controllers.registry import check_controller, is_learned, make_controller
    from agents.controllers.statespace import check_stabilising
    from benchmarks.evaluate import evaluate_cell
    from flutter_env.evaluation import PROTOCOL

    name = check_controller(args.controller)
    wing = _wing(args)
    env_kw = {"actuator": args.actuator, "gust_intensity": args.gust_intensity, **_env_kwargs(args.env_kwarg)}
    if args.episodes < (1 if is_learned(name) else 0):
        raise FlutterInputError(f"--episodes must be >= 1 for a learned policy, got {args.episodes}")
    ctrl = make_controller(name, wing, args.mach)
    if name.startswith("statespace:"):
        check_stabilising(ctrl, wing, args.mach, PROTOCOL.design_margin, PROTOCOL.observation_kwargs(ctrl.observation))
    _check_env(**{"wing": wing, "mach": args.mach, "qbar_ratio": args.qbar_ratio, "observation": ctrl.observation,
                  **env_kw})
    out = evaluate_cell(ctrl, name, wing, args.mach, args.qbar_ratio, env_kw, args.episodes, args.duration,
                        args.seed, boundary=args.boundary)
    _print(out if args.json else {k: v for k, v in out.items() if k not in ("episode_data", "engine", "boundaries")},
           args.json)
    return 0


def cmd_train(args) -> int:
    from agents.learners.train import train
    from flutter_env.tasks import task

    env_kw = {**(task(args.task).kwargs if args.task else {}), **_env_kwargs(args.env_kwarg)}
    summary = train(algo=args.algo, obs=args.obs, timesteps=args.timesteps, seed=args.seed, n_envs=args.n_envs,
                    config=args.config, out=args.out or f"runs/{args.algo}-{args.obs}-seed{args.seed}",
                    resume=args.resume, env_kwargs=env_kw, eval_every=args.eval_every,
                    eval_episodes=args.eval_episodes, eval_duration=args.eval_duration,
                    checkpoint_every=args.checkpoint_every, checkpoint_seconds=args.checkpoint_seconds,
                    force=args.force, progress=not args.no_progress, curriculum=_curriculum(args.curriculum))
    _print(summary, args.json)
    if summary.get("signal"):
        return 143 if summary["signal"] == "SIGTERM" else 130
    return 0


def _floats(text: str | None, name: str) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise FlutterInputError(f"--{name} needs comma-separated numbers, got {text!r}") from None


def cmd_run(args) -> int:
    from benchmarks.suite import DEFAULT_CONTROLLERS, Grid, SuiteError, default_jobs, run_suite, validate_grid

    if args.controllers is not None and not args.controllers.replace(",", "").strip():
        raise FlutterInputError(f"--controllers needs at least one name, got {args.controllers!r}; leave it out "
                                "for the default laws")
    ctrls = tuple(c.strip() for c in args.controllers.split(",") if c.strip()) if args.controllers else \
        DEFAULT_CONTROLLERS
    ctrls = ctrls + tuple(args.add or ())
    over = {k: v for k, v in {"controllers": ctrls, "machs": _floats(args.machs, "machs"),
                              "ratios": _floats(args.ratios, "ratios"), "gusts": _floats(args.gusts, "gusts"),
                              "actuator": args.actuator, "episodes": args.episodes, "duration": args.duration,
                              "seed": args.seed}.items() if v is not None}
    grid = validate_grid(Grid.quick(**over) if args.quick else Grid(**over))
    executor = None
    if args.backend == "ray":
        from benchmarks.executors import RayExecutor

        executor = RayExecutor(address=args.address)
        executor._init()  # fail now, naming the extra, if Ray is missing
    elif args.address:
        raise FlutterInputError("--address needs --backend ray")
    try:
        res = run_suite(grid, args.out, jobs=args.jobs or default_jobs(), progress=not args.no_progress,
                        executor=executor)
    except SuiteError as exc:
        print(f"flutter-bench: {exc}", file=sys.stderr)
        return 1
    if args.json:
        _print({k: res[k] for k in ("rows", "boundaries")}, True)
    else:
        print(res["headline"])
        print(f"\nwrote {args.out}/results.json, results.csv, report.md")
    return 0


# -- argument types: each names the option, the value and the valid range -------------------------

def cmd_promote(args) -> int:
    from benchmarks.sweep import promote

    _print(promote(args.sweep, args.family, args.to), True)
    return 0


def cmd_tasks(args) -> int:
    from benchmarks import tasks

    res = tasks.run([t.strip() for t in args.tasks.split(",") if t.strip()], args.episodes,
                    tasks.parse_learned(args.learned), args.out, "flutter-bench tasks " + " ".join(sys.argv[2:]))
    _print(res if args.json else {"tasks.md": str(Path(args.out) / "tasks.md")}, args.json)
    return 0


def cmd_reproduce(args) -> int:
    from benchmarks.reproduce import reproduce

    res = reproduce(args.quick, args.check, args.all)
    _print(res, args.json)
    return 1 if args.check and res["stale"] else 0


def cmd_submit(args) -> int:
    from benchmarks.submit import submit

    card = submit(args.path, args.name, args.out, args.episodes, args.duration,
                  empirical_margins=not args.no_empirical)
    law = card["verdict"]["laws"][card["name"]]
    summary = {"card": str(Path(args.out or Path("submissions") / args.name) / "card.md"),
               "survival_mean": law["survival_mean"], "score_mean": law["score_mean"]}
    _print(card if args.json else summary, args.json)
    return 0


def _judge_policies(args) -> int:
    """``sweep --policies``: the verdict for registered learned laws, no training."""
    from pathlib import Path

    from benchmarks.executors import ProcessExecutor
    from benchmarks.sweep import SPLIT_PATH, judge_policies

    names = [p.strip() for p in args.policies.split(",") if p.strip()]
    executor = ProcessExecutor(args.jobs) if args.jobs and args.jobs > 1 else None
    agg = judge_policies(names, args.out, split_path=args.split or SPLIT_PATH, episodes=args.episodes,
                         duration=args.duration, executor=executor)
    if args.json:
        _print(agg, True)
    else:
        print((Path(args.out) / "report.md").read_text())
    return 0


def cmd_sweep(args) -> int:
    from pathlib import Path

    from benchmarks.executors import ProcessExecutor, RayExecutor
    from benchmarks.sweep import SPLIT_PATH, run_sweep

    if args.policies:
        return _judge_policies(args)
    algos = tuple(a.strip() for a in args.algos.split(",") if a.strip())
    obs = tuple(o.strip() for o in args.obs.split(",") if o.strip())
    pairs = None
    if args.families:
        pairs = []
        for f in args.families.split(","):
            a, sep, o = f.strip().partition(":")
            if not sep or not a or not o:
                raise FlutterInputError(f"--families entry {f!r}: expected ALGO:OBS (e.g. sac:partial)")
            pairs.append((a, o))
    timesteps = args.timesteps
    if timesteps is not None and "=" in timesteps:
        budget = {}
        for part in timesteps.split(","):
            a, _, n = part.partition("=")
            try:
                budget[a.strip()] = int(float(n))
            except ValueError:
                raise FlutterInputError(f"--timesteps entry {part!r}: expected ALGO=STEPS with STEPS an integer "
                                        ">= 1") from None
        timesteps = budget
    elif timesteps is not None:
        try:
            timesteps = int(timesteps)
        except ValueError:
            raise FlutterInputError(f"--timesteps must be an integer >= 1 or ALGO=STEPS,..., got {timesteps!r}") \
                from None
        if timesteps < 1:
            raise FlutterInputError(f"--timesteps must be an integer >= 1, got {timesteps}")
    executor = trainer = None
    if args.backend == "ray":
        executor = RayExecutor(address=args.address)
        executor._init()
        if not args.ray_tasks:
            from benchmarks.tuning import TuneTrainings

            trainer = TuneTrainings(args.out, storage=args.storage, address=args.address)
    elif args.address or args.storage or args.ray_tasks:
        raise FlutterInputError("--address, --storage and --ray-tasks need --backend ray")
    elif args.jobs and args.jobs > 1:
        executor = ProcessExecutor(args.jobs)
    train_env = None
    if args.train_qbar is not None or args.randomise:
        from benchmarks.sweep import train_split

        train_env = train_split(args.train_qbar, _randomise(args.randomise))
    agg = run_sweep(algos, obs, args.seeds, args.out, timesteps=timesteps, n_envs=args.n_envs, pairs=pairs,
                    train_env=train_env, curriculum=None if args.no_curriculum else _curriculum(args.curriculum),
                    split_path=args.split or SPLIT_PATH, episodes=args.episodes, duration=args.duration,
                    progress=not args.no_progress, executor=executor, trainer=trainer)
    if args.json:
        _print(agg, True)
    else:
        print((Path(args.out) / "report.md").read_text())
    return 0


def _typed(kind: str, check):
    def parse(text: str):
        try:
            return check(text)
        except FlutterInputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    parse.__name__ = kind
    return parse


def _int_at_least(name: str, low: int):
    def check(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise FlutterInputError(f"{name} must be an integer >= {low}, got {text!r}") from None
        if v < low:
            raise FlutterInputError(f"{name} must be an integer >= {low}, got {v}")
        return v
    return _typed(f"integer >= {low}", check)


def _range(name: str):
    def check(text: str) -> tuple[float, float]:
        try:
            lo, hi = (float(v) for v in text.split(","))
        except ValueError:
            raise FlutterInputError(f"{name} must be LOW,HIGH with 0 < LOW < HIGH, got {text!r}") from None
        if not 0 < lo < hi:
            raise FlutterInputError(f"{name} must be LOW,HIGH with 0 < LOW < HIGH, got {text!r}")
        return lo, hi
    return _typed("LOW,HIGH", check)


def _curriculum(text: str | None) -> dict | None:
    """``--curriculum Q:S``: the q̄ ratio to start at and the survival share that widens it."""
    if not text:
        return None
    try:
        q, s = (float(v) for v in text.split(":"))
    except ValueError:
        raise FlutterInputError(f"--curriculum must be QBAR_RATIO:SURVIVAL (e.g. 1.5:0.5), got {text!r}") from None
    return {"qbar_ratio": q, "survival": s}


def _randomise(text: str | None) -> dict | None:
    """``--randomise authority,lag=0:0.02,noise``: names, each with an optional LOW:HIGH."""
    if not text:
        return None
    out = {}
    for item in text.split(","):
        name, sep, rng = item.strip().partition("=")
        if not sep:
            out[name] = None
            continue
        try:
            lo, hi = (float(v) for v in rng.split(":"))
        except ValueError:
            raise FlutterInputError(f"--randomise {name}: the range must be LOW:HIGH, got {rng!r}") from None
        out[name] = (lo, hi)
    return out


def _positive(name: str, unit: str = ""):
    return _typed("positive number", lambda t: check_positive(name, t, unit))


def _nonnegative(name: str, unit: str = ""):
    return _typed("non-negative number", lambda t: check_nonnegative(name, t, unit))


def _mach(low_open: bool):
    from flutter_env._validate import check_range

    return _typed("Mach number", lambda t: check_range("mach", t, 0.0, 1.0, low_open=low_open, high_open=True))


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    from agents.controllers.registry import names as controller_names
    from agents.learners.algorithms import ALGORITHMS
    from flutter_env.evaluation import PROTOCOL
    from flutter_env.wings import WINGS

    p = _Parser(prog="flutter-bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)

    def wing_args(sp):
        sp.add_argument("--wing", default="newsom", help=f"one of {', '.join(WINGS)} (default newsom)")
        sp.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a wing parameter")
        sp.add_argument("--json", action="store_true", help="machine-readable output")

    sp = sub.add_parser("modes", help="natural frequencies of a wing")
    wing_args(sp)
    sp.set_defaults(func=cmd_modes)

    sp = sub.add_parser("flutter", help="open-loop flutter point")
    wing_args(sp)
    sp.add_argument("--mach", type=_mach(False), default=None, help="Mach number in [0, 1) (default: the wing's last)")
    sp.add_argument("--aero", default=None, help="dlm | strip (| theodorsen for the typical section)")
    sp.add_argument("--method", default="rfa", choices=["rfa", "pk"],
                    help="rfa (root locus of the rational fit) | pk (p-k on the tables)")
    sp.add_argument("--sweep", default=None, choices=["density", "velocity"],
                    help="density at the match-point airspeed U = M a, or airspeed at fixed density "
                         "(default: the wing's own)")
    sp.add_argument("--density", type=_positive("density", "kg/m^3"), default=None,
                    help="fixed density for a velocity sweep (kg/m^3, > 0)")
    sp.add_argument("--velocity", type=_positive("velocity", "m/s"), default=None,
                    help="fixed airspeed for a density sweep (m/s, > 0)")
    sp.set_defaults(func=cmd_flutter)

    sp = sub.add_parser("describe", help="the wing's card and pictures (planform, modes, root locus)")
    wing_args(sp)
    sp.add_argument("--out", default=None, help="folder for card.md and PNG figures")
    sp.set_defaults(func=cmd_describe)

    sp = sub.add_parser("gust", help="von Kármán forming filter at the wing's airspeed, against the exact PSD")
    wing_args(sp)
    sp.add_argument("--mach", type=_mach(False), default=None, help="Mach number in [0, 1)")
    sp.add_argument("--sigma", type=_positive("sigma", "m/s"), default=1.0, help="rms gust velocity (m/s, > 0)")
    sp.add_argument("--scale", type=_positive("scale", "m"), default=None, help="scale length L (m, > 0), default 762")
    sp.add_argument("--band-factor", type=_positive("band_factor"), default=1.5,
                    help="band top as a multiple of the highest mode (> 0)")
    sp.add_argument("--out", default=None, help="folder for the PSD comparison plot")
    sp.set_defaults(func=cmd_gust)

    sp = sub.add_parser("paper", help="the paper's study redone on the wing: report.md, report.json, figures")
    wing_args(sp)
    sp.add_argument("--out", default="out/paper", help="folder for the report (default out/paper)")
    sp.add_argument("--no-progress", action="store_true", help="no progress bar")
    sp.set_defaults(func=cmd_paper)

    sp = sub.add_parser("evaluate", help="metrics of a control law at a condition")
    wing_args(sp)
    sp.add_argument("--controller", default="lqr-partial",
                    help=f"{' | '.join(controller_names())} | ppo:PATH | statespace:PATH (default lqr-partial)")
    sp.add_argument("--mach", type=_mach(True), default=0.9, help="Mach number in (0, 1)")
    sp.add_argument("--qbar-ratio", type=_positive("qbar_ratio"), default=PROTOCOL.design_margin,
                    help="dynamic pressure / open-loop flutter q̄ (> 0)")
    sp.add_argument("--episodes", type=_int_at_least("episodes", 0), default=PROTOCOL.ladder_episodes,
                    help=f"time-domain episodes (integer >= 0; 0: frequency domain only; default "
                         f"{PROTOCOL.ladder_episodes}, the ladder's)")
    sp.add_argument("--duration", type=_positive("duration", "s"), default=PROTOCOL.ladder_duration_s,
                    help=f"episode length (s, > 0; default {PROTOCOL.ladder_duration_s:g})")
    sp.add_argument("--seed", type=_int_at_least("seed", 0), default=PROTOCOL.reporting_seed,
                    help=f"episode i uses seed + i (integer >= 0; default {PROTOCOL.reporting_seed}, the protocol's "
                         "reporting records)")
    sp.add_argument("--actuator", default="limited", choices=["limited", "ideal"], help="limited (default) | ideal")
    sp.add_argument("--gust-intensity", type=_nonnegative("gust_intensity", "m/s"), default=1.0,
                    help="rms gust velocity (m/s, >= 0)")
    sp.add_argument("--env-kwarg", action="append", metavar="NAME=VALUE", help="any environment argument")
    sp.add_argument("--boundary", action="store_true",
                    help="also the survival curve over the protocol's q̄ ladder, its survival boundary and the "
                         "small-signal boundary")
    sp.set_defaults(func=cmd_evaluate)

    sp = sub.add_parser("train", help="train an agent on the batched twin")
    sp.add_argument("--json", action="store_true", help="machine-readable output")
    sp.add_argument("--algo", default="ppo", choices=sorted(ALGORITHMS), help="learning algorithm")
    sp.add_argument("--obs", default="partial", choices=["full", "partial", "sensors"], help="observation mode")
    sp.add_argument("--timesteps", type=_int_at_least("timesteps", 1), default=None,
                    help="environment steps in all (integer >= 1; default: the config's n_timesteps)")
    sp.add_argument("--seed", type=_int_at_least("seed", 0), default=0, help="integer >= 0")
    sp.add_argument("--n-envs", type=_int_at_least("n_envs", 1), default=None,
                    help="copies of the environment (integer >= 1; default: the config's n_envs)")
    sp.add_argument("--config", default=None, help="rl-zoo YAML (default agents/hyperparams/ALGO.yml)")
    sp.add_argument("--out", default=None, help="run folder (default runs/ALGO-OBS-seedS); must be new or empty")
    sp.add_argument("--force", action="store_true", help="replace a non-empty --out folder")
    sp.add_argument("--resume", default=None,
                    help="run folder to continue from its checkpoint, with its recorded options")
    sp.add_argument("--task", default=None, metavar="ID",
                    help="a registered task id (flutter_env.tasks, e.g. FlutterGoland-v0): its environment "
                         "arguments, under any --env-kwarg")
    sp.add_argument("--env-kwarg", action="append", metavar="NAME=VALUE",
                    help="environment argument, e.g. mach=0.7 or wing=goland")
    sp.add_argument("--eval-every", type=_int_at_least("eval_every", 1), default=200_000,
                    help="steps between evaluations (>= 1)")
    sp.add_argument("--eval-episodes", type=_int_at_least("eval_episodes", 1), default=PROTOCOL.training_eval_episodes,
                    help="episodes of each evaluation (fixed seeds, >= 1)")
    sp.add_argument("--eval-duration", type=_positive("eval_duration", "s"), default=PROTOCOL.training_eval_duration_s,
                    help="length of an evaluation episode (s, > 0)")
    sp.add_argument("--checkpoint-every", type=_int_at_least("checkpoint_every", 1), default=200_000,
                    help="steps between checkpoints (>= 1)")
    sp.add_argument("--checkpoint-seconds", type=_positive("checkpoint_seconds", "s"), default=60.0,
                    help="wall time between checkpoints (s, > 0; taken at the next rollout boundary)")
    sp.add_argument("--curriculum", default=None, metavar="Q:S",
                    help="train at q̄ ratio Q until a periodic evaluation survives a share >= S, then on the "
                         "q̄ distribution of --env-kwarg qbar_ratio=LOW,HIGH (the sweep's default: 1.5:0.5)")
    sp.add_argument("--no-progress", action="store_true", help="no progress bar")
    sp.set_defaults(func=cmd_train)

    sp = sub.add_parser("run", help="the benchmark suite: every controller across the envelope, one report")
    sp.add_argument("--out", default="out/bench", help="folder for results.json, results.csv, report.md")
    sp.add_argument("--quick", action="store_true", help="reduced grid that still covers every controller")
    sp.add_argument("--jobs", type=_int_at_least("jobs", 1), default=None,
                    help="local processes (integer >= 1; default: up to 2)")
    sp.add_argument("--controllers", default=None,
                    help="comma-separated (default: open-loop, the LQR laws, lqg-sensors and the shipped PPO policies)")
    sp.add_argument("--add", action="append", metavar="ppo:PATH", help="add a learned controller")
    sp.add_argument("--backend", default="local", choices=["local", "ray"],
                    help="local processes (default) | ray (tasks on a Ray cluster: the 'ray' extra)")
    sp.add_argument("--address", default=None, help="Ray cluster address (default: RAY_ADDRESS, else a local Ray)")
    sp.add_argument("--machs", default=None, help="Mach numbers in (0, 1), e.g. 0.7,0.9")
    sp.add_argument("--ratios", default=None, help="q̄ ratios (> 0), e.g. 0.8,1,1.25,1.5,1.75,2")
    sp.add_argument("--gusts", default=None, help="rms gust intensities (m/s, > 0), e.g. 1,1.83")
    sp.add_argument("--actuator", default=None, choices=["limited", "ideal"],
                    help="actuator of every cell: limited (default, the paper's limits) | ideal (linear, ±90 deg)")
    sp.add_argument("--episodes", type=_int_at_least("episodes", 2), default=None,
                    help="episodes a cell (integer >= 2)")
    sp.add_argument("--duration", type=_positive("duration", "s"), default=None, help="episode length (s, > 0)")
    sp.add_argument("--seed", type=_int_at_least("seed", 0), default=None,
                    help=f"first episode seed (integer >= 0; default {PROTOCOL.reporting_seed}, the reporting records)")
    sp.add_argument("--json", action="store_true", help="machine-readable output")
    sp.add_argument("--no-progress", action="store_true", help="no progress bar")
    sp.set_defaults(func=cmd_run)

    sp = sub.add_parser("sweep", help="train every (algorithm, observation, seed) on the train split, judge on the "
                                      "held-out test split with the classical laws, aggregate (IQM, bootstrap CIs)")
    sp.add_argument("--algos", default="ppo", help="comma-separated algorithms (ppo)")
    sp.add_argument("--obs", default="partial", help="comma-separated observation modes: full, partial, sensors")
    sp.add_argument("--seeds", type=_int_at_least("seeds", 1), default=5, help="seeds per family (integer >= 1)")
    sp.add_argument("--families", default=None,
                    help="comma-separated ALGO:OBS pairs instead of every --algos x --obs (e.g. "
                         "ppo:partial,sac:partial,recurrent-ppo:sensors)")
    sp.add_argument("--timesteps", default=None,
                    help="environment steps a run: an integer >= 1, or ALGO=STEPS,... per algorithm "
                         "(default: the algorithm's YAML)")
    sp.add_argument("--n-envs", type=_int_at_least("n_envs", 1), default=None, help="copies a run (integer >= 1)")
    sp.add_argument("--train-qbar", type=_range("train_qbar"), default=None,
                    help="the train split's q̄ ratio range LOW,HIGH (default 1.0,2.0)")
    sp.add_argument("--curriculum", default=SWEEP_CURRICULUM, metavar="Q:S",
                    help="train at q̄ ratio Q until a periodic evaluation survives a share >= S, then on the "
                         f"train split's q̄ range (default {SWEEP_CURRICULUM})")
    sp.add_argument("--no-curriculum", action="store_true", help="draw q̄ from the train split's range from the start")
    sp.add_argument("--randomise", default=None, metavar="NAME[=LOW:HIGH],...",
                    help="domain randomisation of the train split, drawn per episode: authority (default "
                         "0.8:1.2, both actuator limits), lag (0:0.01 s), noise (0:0.05 m/s², accelerometers)")
    sp.add_argument("--policies", default=None, metavar="NAME,...",
                    help="no training: judge these registered learned laws (e.g. ppo-partial,sac-partial; each a "
                         "family of one seed) against the classical laws on the split")
    sp.add_argument("--split", default=None, help="test split JSON (default benchmarks/test_split.json)")
    sp.add_argument("--episodes", type=_int_at_least("episodes", 1), default=None,
                    help="episodes a condition (integer >= 1; default: the split's)")
    sp.add_argument("--duration", type=_positive("duration", "s"), default=None,
                    help="episode length (s, > 0; default: the split's)")
    sp.add_argument("--out", default="out/sweep", help="folder of runs, evaluations and the aggregate report")
    sp.add_argument("--jobs", type=_int_at_least("jobs", 1), default=None,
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
    sp.set_defaults(func=cmd_sweep)

    sp = sub.add_parser("promote", help="copy a sweep family's median seed (by validation score) as a policy folder")
    sp.add_argument("--sweep", required=True, help="the sweep's --out folder")
    sp.add_argument("--family", required=True, help="ALGO-OBS, e.g. ppo-partial")
    sp.add_argument("--to", required=True, help="policy folder to write (e.g. agents/policies/ppo-partial)")
    sp.set_defaults(func=cmd_promote)

    sp = sub.add_parser("tasks", help="reference scores of the registered task ids (random, open loop, the "
                                      "classical laws, a learned law)")
    from benchmarks.tasks import add_arguments as _task_arguments

    _task_arguments(sp)
    sp.add_argument("--json", action="store_true", help="machine-readable output")
    sp.set_defaults(func=cmd_tasks)

    sp = sub.add_parser("reproduce", help="regenerate every generated table of README.md and docs/ (--quick: from "
                                          "the shipped result files; --check: fail on a stale one)")
    from benchmarks.reproduce import add_arguments as _reproduce_arguments

    _reproduce_arguments(sp)
    sp.add_argument("--json", action="store_true", help="machine-readable output")
    sp.set_defaults(func=cmd_reproduce)

    sp = sub.add_parser("submit", help="judge a law of your own (a .npz/.mat state-space file or a policy folder) "
                                       "on the reporting records beside the shipped laws; writes a results card")
    sp.add_argument("path", help="law file (.npz or .mat: A, B, C, D, observation[, dt]) or policy folder")
    sp.add_argument("--name", required=True, help="the law's name on the card (a-z, 0-9, '.', '_', '-')")
    sp.add_argument("--out", default=None, help="card folder, new or empty (default submissions/NAME)")
    sp.add_argument("--episodes", type=int, default=None, help="episodes a condition (default: the split's, 100)")
    sp.add_argument("--duration", type=float, default=None, help="episode length (s; default: the split's, 20)")
    sp.add_argument("--no-empirical", action="store_true", help="linearised margins only (no engine batch)")
    sp.add_argument("--json", action="store_true", help="the whole card as JSON")
    sp.set_defaults(func=cmd_submit)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # bad options (one line already printed, code 2) or --help (0)
        return int(exc.code or 0)
    try:
        return int(args.func(args) or 0)
    except FlutterInputError as exc:
        print(f"flutter-bench: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(f"\nflutter-bench: {exc or 'interrupted'}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
