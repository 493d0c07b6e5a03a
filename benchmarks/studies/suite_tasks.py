"""The suite's tasks (:mod:`benchmarks.studies.suite`): one frozen record per controller and Mach
number, its id (the name of its cell on disk), what its result depends on, and its cost — the
env steps it takes, checked against a run's budget before any work."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from agents.controllers.policy_files import SPEC, policy_folder
from agents.controllers.registry import entry, is_learned, policy_path
from benchmarks.studies.grid import Grid
from flutter_env._validate import FlutterInputError
from flutter_env.config import DEFAULT_DT
from flutter_env.evaluation.protocol import PROTOCOL
from flutter_env.records.cache import key_of
from flutter_env.records.files import read_json
from flutter_env.wings import get_wing

METRIC_VERSION = 4  # bump when a metric's code changes: every cell is then recomputed


def content_digest(g: Grid, controller: str) -> str:
    """What a task's result depends on besides its grid values: the controller's policy files
    (learned laws) or law file (``statespace:``), the wing's parameters and the metrics' code
    version."""

    h = hashlib.sha256(f"metric {METRIC_VERSION}; wing {key_of(get_wing(g.wing).parameters())}".encode())
    if controller.startswith("statespace:"):  # a law file: its bytes
        h.update(Path(controller.partition(":")[2]).expanduser().read_bytes())
    p = policy_path(controller)
    if p is not None:
        folder = p if p.is_file() or (p / "policy.json").is_file() else next(
            (p / s for s in ("best", "final") if (p / s / "policy.json").is_file()), p)
        for f in sorted(folder.glob("*")) if folder.is_dir() else [folder]:
            if f.is_file():
                h.update(f.name.encode())
                h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _task_id(kind: str, **kw) -> str:
    text = json.dumps({"kind": kind, **kw}, sort_keys=True)
    h = hashlib.sha256(text.encode()).hexdigest()[:12]
    name = "_".join(str(v).replace(":", "-").replace("/", "-") for v in kw.values())[:80]
    return f"{kind}_{name}_{h}"


def task_work(t: SuiteTask) -> int:
    """A task's env steps if every episode ran to its end (the progress bar's unit)."""
    lo, hi, _ = PROTOCOL.boundary_ladder
    n = int(round((hi - lo) / t.boundary_step)) + 1 + 4
    return (n * t.boundary_episodes * int(round(t.boundary_duration / DEFAULT_DT))
            + len(t.qbar_ratios) * len(t.gust_intensities) * t.episodes * int(round(t.duration / DEFAULT_DT)))


def task_cost(t: SuiteTask) -> int:
    """A task's relative cost per env step, for the order tasks are handed out (the costliest
    first, so that two workers finish together): a recurrent policy's LSTM, then any network,
    then a law with an observer, then the rest (measured: ``python -m benchmarks.timing.speed_suite
    --laws``)."""
    c = t.controller
    if is_learned(c):
        spec = policy_folder(policy_path(c)) / SPEC
        recurrent = spec.is_file() and "Lstm" in str(read_json(spec).get("policy", ""))
        return 8 if recurrent else 4
    return 2 if entry(c).kind != "linear" or c.startswith(("lqg", "h2", "hinf")) else 1


@dataclass(frozen=True)
class SuiteTask:
    """One task of a run: a controller at a Mach number over the grid's q̄ ratios × gusts, with
    the grid's counts (a frozen record, handed to the workers as is); ``content`` the digest of
    what its result depends on besides these (:func:`content_digest`), ``id`` its cell's name."""

    kind: str
    controller: str
    mach: float
    qbar_ratios: tuple[float, ...]
    gust_intensities: tuple[float, ...]
    actuator: str
    episodes: int
    duration: float
    seed: int
    boundary_episodes: int
    boundary_duration: float
    boundary_step: float
    wing: str
    content: str
    id: str = ""


def tasks(g: Grid) -> list[SuiteTask]:
    """Every task of a grid, in a fixed order: one a controller and Mach number."""
    digests = {c: content_digest(g, c) for c in dict.fromkeys(g.controllers)}
    out = []
    for c in g.controllers:
        for m in g.machs:
            # the id hashes the values under the names of results version 3 ("ratios", "gusts"), so
            # that a run folder's cells written before the rename still resume
            fields = {"kind": "law", "controller": c, "mach": m, "ratios": list(g.qbar_ratios),
                      "gusts": list(g.gust_intensities),
                      "actuator": g.actuator, "episodes": g.episodes, "duration": g.duration, "seed": g.seed,
                      "boundary_episodes": g.boundary_episodes, "boundary_duration": g.boundary_duration,
                      "boundary_step": g.boundary_step, "wing": g.wing, "content": digests[c]}
            own = {k: v for k, v in fields.items() if k not in ("ratios", "gusts")}
            out.append(SuiteTask(**own, qbar_ratios=tuple(g.qbar_ratios), gust_intensities=tuple(g.gust_intensities),
                                 id=_task_id(**fields)))
    return out


def check_budget(todo: list[SuiteTask], max_env_steps: int) -> int:
    """The grid's env steps (every episode to its end), refused before any work above
    ``max_env_steps``: a one-line error naming the estimate and the option that raises it."""
    steps = sum(map(task_work, todo))
    if steps > max_env_steps:
        raise FlutterInputError(f"the grid needs {steps:.3g} env steps ({len(todo)} tasks), more than "
                                f"--max-env-steps {max_env_steps:.3g}; raise --max-env-steps to run it")
    return steps
