"""What each ``flutter-bench`` command does (``cmd_NAME(args) -> exit code``), and how results
are printed: a table for a person, JSON with ``--json``."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from agents.controllers.external import check_stabilising
from agents.controllers.registry import check_controller, is_learned, make_controller
from agents.learners.run_config import SHIPPED_CURRICULUM, TrainConfig
from agents.learners.search_space import space_from_data
from agents.learners.train import train
from benchmarks.cli.args import (
    check_env,
    curriculum_arg,
    dataclass_values,
    env_kwargs_arg,
    parse_sets,
    randomise_arg,
)
from benchmarks.measure.evaluate import evaluate_cell
from benchmarks.measure.split import SPLIT_PATH
from benchmarks.report.paper import build_report
from benchmarks.report.tuning import tuning_table
from benchmarks.running.budget import budget_record
from benchmarks.running.executors import ProcessExecutor, RayExecutor
from benchmarks.running.tuning import TuneTrainings
from benchmarks.studies import compare
from benchmarks.studies import task_scores as tasks
from benchmarks.studies.grid import DEFAULT_CONTROLLERS, Grid, validate_grid
from benchmarks.studies.reproduce import reproduce
from benchmarks.studies.search import SearchConfig, run_search, selection_check
from benchmarks.studies.search_replay import keep_unchanged
from benchmarks.studies.seeds import promote, reaggregate
from benchmarks.studies.split_design import main_run as split_design_run
from benchmarks.studies.submit import submit
from benchmarks.studies.suite import SuiteError, default_jobs, run_suite
from benchmarks.studies.sweep import judge_policies, run_sweep, sweep_train_env
from benchmarks.studies.sweep_config import SweepConfig
from flutter_env._validate import FlutterInputError
from flutter_env.evaluation.protocol import PROTOCOL
from flutter_env.records.card import describe_wing
from flutter_env.records.files import write_text
from flutter_env.records.summaries import flutter_summary, gust_summary
from flutter_env.tasks import task
from flutter_env.wings import get_wing

#: the sweep's curriculum: the design margin's q̄ ratio until half the design-point
#: evaluation episodes survive (measured: without it no agent learns on the train split)
SWEEP_CURRICULUM = "{qbar_ratio:g}:{survival:g}".format(**SHIPPED_CURRICULUM)


def wing_of(args):
    return get_wing(args.wing, **parse_sets(getattr(args, "set", None)))


def jsonable(obj):
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


#: the sections of a printed result: a key goes under the first whose test it passes
SECTIONS = (("time domain (engine episodes)", lambda k: k.startswith(("td_", "episodes", "duration_s", "survival",
                                                                    "failures", "peak_", "limit_fraction",
                                                                    "mean_return", "seed", "gust_intensity",
                                                                    "actuator", "position_limit", "rate_limit"))),
            ("loop margins (linearised, at the command)", lambda k: k.startswith(("gain_margin", "phase_margin",
                                                                                 "delay_margin", "disk_",
                                                                                 "unstable_open", "margins_"))),
            ("frequency domain and the linear loop", lambda k: k.startswith(("rms_", "white_noise", "psd_", "lin_",
                                                                             "closed_loop", "sampled_", "flutter_",
                                                                             "within", "allowable", "paper_",
                                                                             "activity", "effective", "lqr_",
                                                                             "law_design", "open_loop_eig"))),
            ("condition", lambda k: True))


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)) and v and all(isinstance(x, (list, tuple)) and len(x) == 2 for x in v):
        return ", ".join(f"{a:.4g}{b:+.4g}i" for a, b in v)  # eigenvalues as (re, im) pairs
    if isinstance(v, (list, tuple)) and v and isinstance(v[0], float):
        return ", ".join(f"{x:.4g}" for x in v)
    return "–" if v is None else str(v)


def show(obj: dict, as_json: bool) -> None:
    """JSON, or for a person the same fields as a table in sections (the long lists wrapped)."""
    if as_json:
        print(json.dumps(jsonable(obj), indent=2))
        return
    groups: dict[str, list] = {name: [] for name, _ in SECTIONS}
    for k, v in obj.items():
        groups[next(name for name, test in SECTIONS if test(k))].append((k, v))
    width = max(len(k) for k in obj)
    for name, _ in reversed(SECTIONS):  # the condition first
        if not groups[name]:
            continue
        if len(groups) > 1 and any(groups[n] for n, _ in SECTIONS if n != name):
            print(f"\n[{name}]")
        for k, v in groups[name]:
            text = _cell(v)
            if len(text) > 100:
                text = text[:97] + "..."
            print(f"  {k:<{width}}  {text}")


def cmd_modes(args) -> int:
    wing = wing_of(args)
    st = wing.structure()
    freqs = st.natural_frequencies / (2 * math.pi)
    show({"wing": wing.name, "frequencies_hz": [float(f) for f in freqs], "labels": list(st.labels)}, args.json)
    return 0


def cmd_flutter(args) -> int:
    # a density sweep holds the airspeed, a velocity sweep the density: the other option is refused, not ignored
    for sweep, ignored in (("density", "density"), ("velocity", "velocity")):
        if args.sweep == sweep and getattr(args, ignored) is not None:
            raise FlutterInputError(f"--{ignored} is what a --sweep {sweep} varies; give --"
                                    f"{'velocity' if sweep == 'density' else 'density'} to hold the other")
    if args.density is not None and args.velocity is not None:
        raise FlutterInputError("--density and --velocity: a sweep holds one of them and varies the other; give one")
    wing = wing_of(args)
    out = flutter_summary(wing, args.mach, args.aero, args.method, args.sweep, args.density, args.velocity)
    show(out, args.json)
    return 0


def cmd_describe(args) -> int:
    wing = wing_of(args)
    card = describe_wing(wing, args.out)
    if args.json:
        show(card, True)
    else:
        print(card["markdown"])
    return 0


def cmd_gust(args) -> int:
    wing = wing_of(args)
    out = gust_summary(wing, args.mach, args.gust_intensity, args.scale, args.band_factor, args.out)
    show(out, args.json)
    return 0


def cmd_paper(args) -> int:
    wing = wing_of(args)
    data = build_report(wing, args.out, progress=not args.no_progress)
    if args.json:
        show({k: v for k, v in data.items() if k != "markdown"}, True)
    else:
        print(data["markdown"])
    return 0


def cmd_evaluate(args) -> int:
    name = check_controller(args.controller)
    wing = wing_of(args)
    env_kw = {"actuator": args.actuator, "gust_intensity": args.gust_intensity, **env_kwargs_arg(args.env_kwarg)}
    if args.episodes < (1 if is_learned(name) else 0):
        raise FlutterInputError(f"--episodes must be >= 1 for a learned policy, got {args.episodes}")
    ctrl = make_controller(name, wing, args.mach)
    if name.startswith("statespace:"):
        check_stabilising(ctrl, wing, args.mach, PROTOCOL.design_margin, PROTOCOL.observation_kwargs(ctrl.observation))
    check_env(**{"wing": wing, "mach": args.mach, "qbar_ratio": args.qbar_ratio, "observation": ctrl.observation,
                  **env_kw})
    out = evaluate_cell(ctrl, name, wing, args.mach, args.qbar_ratio, env_kw, args.episodes, args.duration,
                        args.seed, boundary=args.boundary)
    show(out if args.json else {k: v for k, v in out.items() if k not in ("episode_data", "engine", "boundaries")},
           args.json)
    return 0


def refuse_with_resume(args, values: dict) -> None:
    """--resume continues a run with its recorded options: any other option of the run given with
    it (a --seed, an --env-kwarg …) is refused, not ignored."""
    import dataclasses

    defaults = {f.name: f.default for f in dataclasses.fields(TrainConfig)}
    given = [f"--{k.replace('_', '-')} {v}" for k, v in values.items() if k != "timesteps" and v != defaults.get(k)]
    given += [f"--{k.replace('_', '-')}" for k in ("out", "task", "env_kwarg", "curriculum", "force")
              if getattr(args, k, None)]
    if given:
        raise FlutterInputError(f"--resume {args.resume} continues the run with its recorded options; also given: "
                                f"{', '.join(given)} (only --timesteps may change: leave the others out, or start "
                                "a new run with --out)")


def cmd_train(args) -> int:
    env_kw = {**(task(args.task).kwargs if args.task else {}), **env_kwargs_arg(args.env_kwarg)}
    values = dataclass_values(args, TrainConfig)
    if args.resume:  # the run's recorded options; only a larger budget may be given
        refuse_with_resume(args, values)
        summary = train(resume=args.resume, timesteps=args.timesteps, progress=not args.no_progress)
    else:
        options = TrainConfig(**values, env_kwargs=env_kw, curriculum=curriculum_arg(args.curriculum))
        summary = train(options, out=args.out or f"runs/{args.algo}-{args.obs}-seed{args.seed}", force=args.force,
                        progress=not args.no_progress)
    show(summary, args.json)
    if summary.get("signal"):
        return 143 if summary["signal"] == "SIGTERM" else 130
    return 0


def cmd_run(args) -> int:
    if args.controllers is not None and not args.controllers.replace(",", "").strip():
        raise FlutterInputError(f"--controllers needs at least one name, got {args.controllers!r}; leave it out "
                                "for the default laws")
    ctrls = tuple(c.strip() for c in args.controllers.split(",") if c.strip()) if args.controllers else \
        DEFAULT_CONTROLLERS
    ctrls = ctrls + tuple(args.add or ())
    over = {"controllers": ctrls, **{k: v for k, v in dataclass_values(args, Grid).items() if v is not None}}
    grid = validate_grid(Grid.quick(**over) if args.quick else Grid(**over))
    executor = None
    if args.backend == "ray":
        executor = RayExecutor(address=args.address)
        executor._init()  # fail now, naming the extra, if Ray is missing
    elif args.address:
        raise FlutterInputError("--address needs --backend ray")
    try:
        res = run_suite(grid, args.out, jobs=args.jobs or default_jobs(), progress=not args.no_progress,
                        executor=executor, max_env_steps=args.max_env_steps)
    except SuiteError as exc:
        print(f"flutter-bench: {exc}", file=sys.stderr)
        return 1
    if args.json:
        show({k: res[k] for k in ("rows", "boundaries")}, True)
    else:
        print(res["headline"])
        print(f"\nwrote {args.out}/results.json, results.csv, report.md")
    return 0


# -- argument types: each names the option, the value and the valid range -------------------------

def cmd_compare(args) -> int:
    print(compare.from_options([tuple(p) for p in args.pair], [Path(d) for d in args.evaluations],
                               None if args.ladder is None else Path(args.ladder), args.contest,
                               None if args.out is None else Path(args.out)))
    return 0


def cmd_promote(args) -> int:
    show(promote(args.sweep, args.family, args.to, args.task), True)
    return 0


def cmd_tasks(args) -> int:
    res = tasks.run([t.strip() for t in args.tasks.split(",") if t.strip()], args.episodes,
                    tasks.parse_learned(args.learned), args.out, "flutter-bench tasks " + " ".join(sys.argv[2:]),
                    duration=args.duration)
    show(res if args.json else {"tasks.md": str(Path(args.out) / "tasks.md")}, args.json)
    return 0


def cmd_reproduce(args) -> int:
    res = reproduce(args.quick, args.check, args.all)
    show(res, args.json)
    return 1 if args.check and res["stale"] else 0


def cmd_submit(args) -> int:
    card = submit(args.path, args.name, args.out, args.episodes, args.duration,
                  empirical_margins=not args.no_empirical, **({"results": args.results} if args.results else {}))
    law = card["verdict"]["laws"][card["name"]]
    summary = {"card": str(Path(args.out or Path("submissions") / args.name) / "card.md"),
               "survival_mean": law["survival_mean"], "score_mean": law["score_mean"]}
    show(card if args.json else summary, args.json)
    return 0


def _judge_policies(args) -> int:
    """``sweep --policies``: the verdict for registered learned laws, no training."""
    from pathlib import Path

    names = [p.strip() for p in args.policies.split(",") if p.strip()]
    executor = ProcessExecutor(args.jobs) if args.jobs and args.jobs > 1 else None
    agg = judge_policies(names, args.out, split_path=args.split_path or SPLIT_PATH, episodes=args.episodes,
                         duration=args.duration, executor=executor)
    if args.json:
        show(agg, True)
    else:
        print((Path(args.out) / "report.md").read_text())
    return 0


def cmd_sweep(args) -> int:
    from pathlib import Path

    if args.reaggregate:
        agg = reaggregate(args.out, getattr(args, "n_resamples", None) or SweepConfig().n_resamples)
        show(agg, True) if args.json else print((Path(args.out) / "report.md").read_text())
        return 0
    if args.policies:
        return _judge_policies(args)
    executor = trainer = None
    if args.backend == "ray":
        executor = RayExecutor(address=args.address)
        executor._init()
        if not args.ray_tasks:
            trainer = TuneTrainings(args.out, storage=args.storage, address=args.address)
    elif args.address or args.storage or args.ray_tasks:
        raise FlutterInputError("--address, --storage and --ray-tasks need --backend ray")
    elif args.jobs and args.jobs > 1:
        executor = ProcessExecutor(args.jobs)
    train_env = sweep_train_env(args.train_qbar_ratio, randomise_arg(args.randomise),
                                args.train_at_design_point, args.curriculum is not None)
    fixed = args.no_curriculum or args.train_at_design_point
    config = SweepConfig(**dataclass_values(args, SweepConfig), train_env=train_env,
                         curriculum=None if fixed else curriculum_arg(args.curriculum or SWEEP_CURRICULUM))
    agg = run_sweep(config, args.out, progress=not args.no_progress, executor=executor, trainer=trainer)
    if args.json:
        show(agg, True)
    else:
        print((Path(args.out) / "report.md").read_text())
    return 0


def cmd_search(args) -> int:
    """``flutter-bench search``: one learner family's hyperparameter search (:mod:`benchmarks.studies.search`)."""

    space = ()
    if args.space:
        try:
            data = json.loads(Path(args.space).read_text())
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise FlutterInputError(f"--space {args.space}: cannot read a JSON search space ({exc})") from None
        space = space_from_data(args.algo, data)
    config = SearchConfig(**dataclass_values(args, SearchConfig), env_kwargs=env_kwargs_arg(args.env_kwarg),
                          space=space)
    if args.keep_from:
        kept = keep_unchanged(args.keep_from, args.out, config)
        print(f"kept trials 0-{kept - 1} of {args.keep_from}: today's pruner makes their decisions and draws their "
              "points" if kept else f"kept no trial of {args.keep_from}")
    rec = run_search(config, args.out, progress=not args.no_progress)
    if args.check_selection:
        sel = selection_check(config, args.out, progress=not args.no_progress)
        print(f"selection check ({sel['trials_compared']} trials whose selected checkpoint is not the final one, "
              f"{sel['records']['episodes']} fresh validation episodes each): selected better {sel['best_better']}, "
              f"worse {sel['best_worse']}, tied {sel['ties']}")
    if args.json:
        show(rec, True)
        return 0
    b = rec["budget"]
    print(f"{rec['family']} on {rec['task'] or 'the paper wing'}: {b['candidates']} candidates "
          f"({b['complete']} complete, {b['pruned']} pruned, {b['failed']} failed), {b['cpu_hours']:.2f} CPU-h of "
          f"{b['declared_cpu_hours']:g} declared")
    c = rec["chosen"]
    if c is None:
        print("no trial completed")
    else:
        print(f"chosen: trial {c['trial']}, survival {c['survival_rate']:.3f} of {rec['records']['episodes']} x "
              f"{rec['records']['duration_s']:g} s selection episodes; hyperparameters "
              f"{Path(args.out) / c['hyperparams']}")
        print("  " + ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in c["params"].items()))
    return 0


def cmd_split_design(args) -> int:
    """``flutter-bench split-design`` (:mod:`benchmarks.studies.split_design`)."""

    rec = split_design_run(args.out, args.episodes, args.tests, args.split_episodes, progress=not args.no_progress)
    if args.json:
        show(rec, True)
        return 0
    for c in rec["candidates"]:
        p = ", ".join(f"{k} {v:.0%}" for k, v in c["validation_survival"].items())
        mark = "chosen" if c["name"] in rec["chosen"] else ("eligible" if c["eligible"] else "")
        print(f"{c['name']:<42} {p:<52} {mark}")
    pw = rec["power"]
    print(f"groups without an eligible candidate: {', '.join(rec['groups_without_eligible']) or 'none'}")
    print(f"discordance (median) {pw['discordance_median']:.3f}: {pw['episodes_needed']} episodes a condition for a "
          f"10-point difference at power 80 %, Holm over {pw['tests']}; split written to "
          f"{Path(args.out) / 'split.json'}")
    return 0


def cmd_tuning(args) -> int:
    """``flutter-bench tuning`` (:mod:`benchmarks.running.budget`)."""

    rec = budget_record(args.searches, args.design_choice)
    write_text(args.out, json.dumps(rec, indent=1) + "\n")
    print(tuning_table(rec))
    return 0
