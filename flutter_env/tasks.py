"""Registered tasks in three tiers, each a versioned Gymnasium id.

A task is the environment ``FlutterSuppression`` with fixed arguments; its id names the wing
and the difficulty, and its version changes whenever the dynamics or the reward of those
arguments change (the spec's ``versions``).  Reference scores live in
``results/tasks.json`` (``flutter-bench tasks``), and ``docs/tasks.md`` shows them.

=========================  ======  ==========================================================
id                         tier    what
=========================  ======  ==========================================================
FlutterSection-v0          easy    typical section with a trailing-edge flap (Theodorsen),
                                   1.2 × its flutter q̄, the paper's actuator limits
FlutterGoland-v0           medium  Goland wing, outboard 20 % span flap at 80 % chord,
                                   doublet lattice at Mach 0.45 in sea-level air, 1.3 × its
                                   flutter q̄, limits 2 deg and 200 deg/s
FlutterPaperWing-v0        hard    the paper's wing at its design point (Mach 0.9, 1.5 × q̄_F);
                                   ``FlutterSuppression-v0`` is its alias
FlutterPaperEnvelope-v0    hard    the paper's wing across the train split's envelope and faults:
                                   Mach 0.7 | 0.9, q̄ ratio 1.0:2.0, authority 0.8:1.2,
                                   actuator lag 0:10 ms, accelerometer noise 0:0.05 m/s²
Flutter*-v1                        each -v0 task on the plant of a better rational fit
                                   (``rfa``: the section and the paper's wing roger-2, Goland
                                   roger-4, optimised lags), whose flutter q̄ and frequency lie
                                   within 1 % of the p-k solution of the same tables
=========================  ======  ==========================================================

The -v0 tasks keep the paper's one-lag fit (β = k_F) and their reference scores; their plants'
flutter points are off the tables' p-k by up to -14.7 % in q̄ (Goland).

The typical section is incompressible (Theodorsen): its ``mach`` (0.2) only labels the flight.
The Goland wing's doublet-lattice tables are computed at the task's Mach number, 0.45 (U / a
at 1.3 × q̄_F is 0.46; its flutter speed is found by an airspeed sweep at sea-level density).
Its limits keep the paper wing's headroom: the partial-state LQR law's rms δ per m/s of gust is
about 0.4 of the travel on both (the ``auto`` limits, scaled by control activity at the design
margin, would give the Goland wing 1 deg, 0.8 of the travel at its task's condition).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from flutter_env._validate import FlutterInputError
from flutter_env.config import MAX_EPISODE_STEPS
from flutter_env.wings import get_wing

ENTRY_POINT = "flutter_env.envs.flutter_suppression:FlutterSuppressionEnv"
VECTOR_ENTRY_POINT = "flutter_env.envs.vector:_vector_entry_point"

#: the train split's envelope (Mach drawn from the two tabulated Mach numbers, each new one
#: costing a doublet-lattice solve; the q̄ ratio from a range), and its faults: each drawn
#: uniformly per episode — authority ±20 % (both limits), a first-order lag of 0-10 ms,
#: accelerometer noise 0-0.05 m/s²
ENVELOPE = {"mach": {"choice": [0.7, 0.9]}, "qbar_ratio": {"uniform": [1.0, 2.0]}, "gust_intensity": 1.0}
FAULTS = {"authority": (0.8, 1.2), "lag": (0.0, 0.01), "noise": (0.0, 0.05)}
FAULT_ARGS = {"authority": "authority", "lag": "actuator_lag", "noise": "sensor_noise"}


@dataclass(frozen=True)
class Task:
    """A registered id: its tier, its fixed environment arguments and its version history
    (``(version, what changed)``, oldest first)."""

    id: str
    tier: str
    summary: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    versions: tuple[tuple[int, str], ...] = ((0, "first release"),)

    @property
    def version(self) -> int:
        return self.versions[-1][0]


def _faults() -> dict:
    return {FAULT_ARGS[k]: {"uniform": list(v)} for k, v in FAULTS.items()}


#: the fit of each task's -v1 plant: the least number of optimised lags whose state space flutters
#: within 1 % of the p-k solution of the same tables, in q̄ and in frequency (docs/model.md)
REFITS = {"FlutterSection-v0": "roger-2", "FlutterGoland-v0": "roger-4", "FlutterPaperWing-v0": "roger-2",
          "FlutterPaperEnvelope-v0": "roger-2"}
V1_CHANGE = "the plant's rational fit: {rfa}, optimised lag roots (its flutter point within 1 % of p-k)"


def _refit(t: Task, rfa: str) -> Task:
    """The -v1 of a -v0 task: the same arguments on the plant of the better fit."""
    return Task(t.id.replace("-v0", "-v1"), t.tier, f"{t.summary}; the plant's fit {rfa} (optimised lags)",
                {**t.kwargs, "rfa": rfa}, t.versions + ((1, V1_CHANGE.format(rfa=rfa)),))


TASK_V0: dict[str, Task] = {t.id: t for t in (
    Task("FlutterSection-v0", "easy",
         "typical section with a trailing-edge flap (Theodorsen aerodynamics, one Roger lag) at 1.2 × its "
         "flutter q̄ in von Kármán gusts, the paper's actuator limits",
         {"wing": "typical-section-flap", "mach": 0.2, "qbar_ratio": 1.2, "limits": "paper"}),
    Task("FlutterGoland-v0", "medium",
         "Goland wing with an outboard 20 % span trailing-edge surface at 80 % chord (doublet lattice at Mach "
         "0.45, sea-level air) at 1.3 × its flutter q̄ in von Kármán gusts, limits 2 deg and 200 deg/s",
         {"wing": "goland-dlm", "mach": 0.45, "qbar_ratio": 1.3, "limits": (2.0, 200.0)}),
    Task("FlutterPaperWing-v0", "hard",
         "the paper's wing at its design point (Mach 0.9, 1.5 × q̄_F), von Kármán gusts of 1 m/s; "
         "FlutterSuppression-v0 is its alias", {}),
    Task("FlutterPaperEnvelope-v0", "hard",
         "the paper's wing across the train split's envelope (Mach 0.7 | 0.9, q̄ ratio 1.0:2.0) with actuator "
         "and sensor faults drawn per episode (authority 0.8:1.2, lag 0:10 ms, noise 0:0.05 m/s²)",
         {**ENVELOPE, **_faults()}),
)}
TASKS: dict[str, Task] = {**TASK_V0, **{(v1 := _refit(TASK_V0[tid], rfa)).id: v1 for tid, rfa in REFITS.items()}}
#: ids kept for their old users, and the task they name
ALIASES = {"FlutterSuppression-v0": "FlutterPaperWing-v0"}


def design_condition(wing) -> dict:
    """The condition a law on ``wing`` is designed and validated at: the task's (Mach, q̄ ratio)
    for the easy and medium tiers' wings, {} (the environment's defaults: the paper's design
    point, Mach 0.9, 1.5 × q̄_F) for every other wing."""
    tid = wing_task(wing)
    return {} if tid is None else {k: TASKS[tid].kwargs[k] for k in ("mach", "qbar_ratio")}


def wing_task(wing) -> str | None:
    """The id of the tier task flown on ``wing`` (the paper's wing: ``FlutterSuppression-v0``'s
    entry, None here), for the per-task entries of a hyperparameter file."""
    name = getattr(wing, "name", wing)
    return next((t.id for t in TASKS.values() if t.kwargs.get("wing") == name), None)


def task_wing(task_id: str):
    """The wing a task flies, with its plant's fit (``rfa``) where the task sets one."""
    kw = task(task_id).kwargs
    return get_wing(kw.get("wing", "newsom"), **({"rfa": kw["rfa"]} if kw.get("rfa") else {}))


def task(task_id: str) -> Task:
    """The task of an id (an alias resolves to its task); an unknown id names the valid ones."""
    tid = ALIASES.get(task_id, task_id)
    if tid not in TASKS:
        raise FlutterInputError(f"unknown task {task_id!r}; valid: {', '.join(list(TASKS) + list(ALIASES))}")
    return TASKS[tid]


def register_tasks() -> None:
    """Register every task id and alias with Gymnasium (once)."""
    from gymnasium.envs.registration import register, registry

    for tid, t in {**TASKS, **{a: TASKS[b] for a, b in ALIASES.items()}}.items():
        if tid not in registry:
            register(id=tid, entry_point=ENTRY_POINT, vector_entry_point=VECTOR_ENTRY_POINT,
                     max_episode_steps=MAX_EPISODE_STEPS, kwargs=dict(t.kwargs))
