"""Controllers by name.

Each entry maps a name (or a ``prefix:`` followed by a path) to a constructor
``make(wing, mach, protocol, arg) -> Controller``.  Linear laws are designed on the wing at
``protocol.design_margin`` × the open-loop flutter q̄ of that Mach number and keep their gains;
learned laws load from their policy folder (the shipped ones live in
``agents/policies/<name>/``; ``ppo:PATH`` loads any run or policy folder).

Adding a law is one new module under ``agents/controllers/`` and one :func:`register` line.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

from agents.controllers.interface import Controller
from flutter_env._validate import FlutterInputError
from flutter_env.evaluation.protocol import PROTOCOL, EvaluationProtocol

POLICY_DIR = Path(__file__).resolve().parent.parent / "policies"


@dataclass(frozen=True)
class Entry:
    """A registered controller: ``kind`` 'linear' (analytic boundary: Eq. 17 for the LQR
    laws, the sampled loop with the filter fixed for LQG), 'predictive' (MPC: empirical
    boundary) or 'learned' (empirical boundary, a policy folder); ``path`` the policy folder
    of a learned law (None: from the name's
    suffix)."""

    name: str
    kind: str
    make: Callable[..., Controller]
    path: Path | None = None
    help: str = ""


_ENTRIES: dict[str, Entry] = {}
_PREFIXES: dict[str, Entry] = {}


def register(entry: Entry, prefix: bool = False) -> None:
    """Add an entry; a learned entry with a folder makes its law from that folder."""
    if entry.kind == "learned" and entry.path is not None and not prefix:
        folder, name = entry.path, entry.name
        entry = replace(entry, make=lambda wing, mach, protocol=PROTOCOL, arg=None: _learned(
            wing, mach, protocol, path=folder, name=name))
    (_PREFIXES if prefix else _ENTRIES)[entry.name] = entry


def _linear(name: str):
    def make(wing, mach: float, protocol: EvaluationProtocol = PROTOCOL, arg: str | None = None) -> Controller:
        from agents.controllers.linear import design_law

        return design_law(name, wing.model(mach), protocol.design_margin)

    return make


def _learned(wing, mach: float, protocol: EvaluationProtocol = PROTOCOL, arg: str | None = None,
             path: Path | None = None, name: str | None = None) -> Controller:
    from agents.controllers.augmented import Augmentation, augment_law
    from agents.controllers.learned import load_learned

    policy = load_learned(path if path is not None else Path(arg).expanduser(), name)
    try:
        aug = Augmentation.from_data(policy.config.get("augmentation"))
    except FlutterInputError as exc:
        raise FlutterInputError(f"policy {policy.path}: config.json's augmentation: {exc}") from None
    base = make_controller(aug.residual, wing, mach, protocol) if aug.residual is not None else None
    return augment_law(policy, aug, base, name)


def _statespace(wing, mach: float, protocol: EvaluationProtocol = PROTOCOL, arg: str | None = None) -> Controller:
    """A law from a file (frozen: the same matrices at every Mach number; the front ends refuse
    one whose loop is unstable at their design point, :func:`agents.controllers.external.check_stabilising`)."""
    from agents.controllers.external import load_statespace

    return load_statespace(arg or "")


def _lqg(wing, mach: float, protocol: EvaluationProtocol) -> Controller:
    from agents.controllers.observer import design_lqg

    return design_lqg(wing.model(mach), protocol.design_margin)


def _hinf(wing, mach: float, protocol: EvaluationProtocol) -> Controller:
    from agents.controllers.hinf import design_hinf

    return design_hinf(wing.model(mach), protocol.design_margin)


def _mpc(wing, mach: float, protocol: EvaluationProtocol, sensors: bool, gust: bool = False) -> Controller:
    from agents.controllers.mpc import design_mpc

    return design_mpc(wing.model(mach), protocol.design_margin, sensors=sensors, gust=gust)


def _h2(observation: str):
    def make(wing, mach: float, protocol: EvaluationProtocol = PROTOCOL, arg: str | None = None) -> Controller:
        from agents.controllers.h2 import design_h2

        return design_h2(wing.model(mach), protocol.design_margin, observation)

    return make


register(Entry("open-loop", "linear", _linear("open-loop"), help="no control (δ = 0)"))
register(Entry("lqr-full", "linear", _linear("lqr-full"), help="full-state LQR, Q = 0 (the paper's Table 2)"))
register(Entry("lqr-partial", "linear", _linear("lqr-partial"),
               help="lqr-full with the displacement gains zeroed (Table 3)"))
register(Entry("lqr-weighted", "linear", _linear("lqr-weighted"),
               help="full-state LQR with the torsion weight of Figs. 11-12's minimum"))
register(Entry("lqg-sensors", "linear", lambda wing, mach, protocol=PROTOCOL, arg=None: _lqg(wing, mach, protocol),
               help="steady-state Kalman filter on the accelerometers with the lqr-partial gains (LQG)"))
register(Entry("lqg-gust", "linear", _h2("sensors"),
               help="H2 (LQG) on the gust-augmented plant: Kalman filter of wing + von Kármán gust on the "
                    "accelerometers, minimum rms δ gains with a rate weight (agents/controllers/h2.py)"))
register(Entry("h2-gust", "linear", _h2("partial"),
               help="the same H2 law on the partial state (q̇, q̈): the filter estimates q and the gust"))
register(Entry("hinf-sensors", "linear",
               lambda wing, mach, protocol=PROTOCOL, arg=None: _hinf(wing, mach, protocol),
               help="H∞ output feedback on the accelerometers (SLICOT SB10DD, weights in agents/controllers/hinf.py)"))
register(Entry("mpc", "predictive", lambda wing, mach, protocol=PROTOCOL, arg=None: _mpc(wing, mach, protocol, False),
               help="linear MPC, full state, the actuator's limits as hard constraints (OSQP)"))
register(Entry("mpc-sensors", "predictive",
               lambda wing, mach, protocol=PROTOCOL, arg=None: _mpc(wing, mach, protocol, True),
               help="linear MPC from the Kalman filter's estimate (accelerometers)"))
register(Entry("mpc-gust", "predictive",
               lambda wing, mach, protocol=PROTOCOL, arg=None: _mpc(wing, mach, protocol, True, gust=True),
               help="linear MPC predicting the estimated gust, following lqg-gust within the limits"))
register(Entry("ppo-partial", "learned", _learned, POLICY_DIR / "ppo-partial",
               "shipped PPO policy, partial state: the median seed of the study's ppo-partial family (trained across "
               "the envelope)"))
register(Entry("ppo-full", "learned", _learned, POLICY_DIR / "ppo-full",
               "PPO on the full state trained at the design point only (Mach 0.9, 1.5 x q̄_F; ppo_full.yml, 6 M steps); "
               "the validation-median seed of its 5-seed family (results/study-design-full)"))
register(Entry("ppo-partial-design", "learned", _learned, POLICY_DIR / "ppo-partial-design",
               "PPO on the partial state trained at the design point only (Mach 0.9, 1.5 x q̄_F; 6 M steps); the "
               "validation-median seed of its 5-seed family (results/study-design-partial)"))
register(Entry("sac-partial", "learned", _learned, POLICY_DIR / "sac-partial",
               "shipped SAC policy, partial state: the validation-median seed of its 5-seed family (the sweep's "
               "recipe, 1 M steps, results/study-offpolicy)"))
register(Entry("td3-partial", "learned", _learned, POLICY_DIR / "td3-partial",
               "shipped TD3 policy, partial state: the validation-median seed of its 5-seed family (the sweep's "
               "recipe, 1 M steps, results/study-offpolicy)"))
register(Entry("rppo-sensors", "learned", _learned, POLICY_DIR / "rppo-sensors",
               "shipped RecurrentPPO (LSTM) policy on the accelerometers: the validation-median seed of its "
               "5-seed family (the sweep's recipe, 3 M steps, results/study-rppo)"))
register(Entry("rppo-partial", "learned", _learned, POLICY_DIR / "rppo-partial",
               "shipped RecurrentPPO (LSTM) policy on the partial state (q̇, q̈): the validation-median seed of its "
               "5-seed family (the sweep's recipe, 3 M steps, results/study-rppo-partial)"))
register(Entry("ppo-partial-h4", "learned", _learned, POLICY_DIR / "ppo-partial-h4",
               "shipped PPO policy with memory on the partial state: the last 4 observations and 3 actions; the "
               "validation-median seed of its 5-seed family (the sweep's recipe, 6 M steps)"))
register(Entry("ppo-sensors-h4", "learned", _learned, POLICY_DIR / "ppo-sensors-h4",
               "shipped PPO policy with memory on the accelerometers: the last 4 observations and 3 actions; the "
               "validation-median seed of its 5-seed family (the sweep's recipe, 6 M steps)"))
register(Entry("residual-lqg-gust", "learned", _learned, POLICY_DIR / "residual-lqg-gust",
               "lqg-gust plus a learned PPO correction bounded to 0.037 of the command scale (residual RL, the base "
               "designed at each Mach number; the authority and hyperparameters its search chose, "
               "results/search/ppo-paper-residual); the validation-median seed of its 5-seed family (6 M steps, "
               "results/study-residual-searched)"))
register(Entry("ppo-section", "learned", _learned, POLICY_DIR / "ppo-section",
               "shipped PPO policy of the easy task FlutterSection-v0 (typical section, partial state; the "
               "validation-median seed of five, 6 M steps, the point its search chose: "
               "results/search/ppo-section-mended, results/study-section-mended)"))
register(Entry("ppo-goland", "learned", _learned, POLICY_DIR / "ppo-goland",
               "shipped PPO policy of the medium task FlutterGoland-v0 (partial state; the validation-median seed of "
               "five, 8 M steps, the task's own entry of agents/hyperparams/ppo.yml: a 1-s discount horizon)"))
register(Entry("ppo-goland-v1", "learned", _learned, POLICY_DIR / "ppo-goland-v1",
               "shipped PPO policy of FlutterGoland-v1 (the four-lag plant; partial state; one seed, 8 M steps, "
               "the Goland wing's entry of agents/hyperparams/ppo.yml)"))
register(Entry("ppo-partial-robust", "learned", _learned, POLICY_DIR / "ppo-partial-robust",
               "PPO on the partial state trained with the loop perturbed per episode (gain 0.85-1.2, delay 0-1 "
               "step; the range chosen on validation records), the sweep's recipe otherwise; the validation-median "
               "seed of its 5-seed family (results/study-robust-seeds)"))
register(Entry("ppo-partial-searched", "learned", _learned, POLICY_DIR / "ppo-partial-searched",
               "PPO on the partial state with the hyperparameters and curriculum its TPE search chose (0.6 CPU-h, "
               "results/search/ppo-paper-curriculum-shipped); the validation-median seed of its 5-seed family "
               "(the sweep's recipe, 6 M steps, results/study-searched)"))
register(Entry("ppo", "learned", _learned, help="any PPO run or policy folder: ppo:PATH"), prefix=True)
register(Entry("statespace", "linear", _statespace,
               help="any LTI law from a .npz or .mat file of A, B, C, D and its observation: statespace:PATH"),
         prefix=True)


def names() -> tuple[str, ...]:
    """Registered fixed names, in registration order."""
    return tuple(_ENTRIES)


def entry(name: str) -> Entry:
    """The entry of a name; a ``prefix:PATH`` name resolves to its prefix's entry."""
    if name in _ENTRIES:
        return _ENTRIES[name]
    head, sep, _ = name.partition(":")
    if sep and head in _PREFIXES:
        return _PREFIXES[head]
    valid = ", ".join(list(_ENTRIES) + [f"{p}:PATH" for p in _PREFIXES])
    raise FlutterInputError(f"unknown controller {name!r}; valid: {valid}")


def is_learned(name: str) -> bool:
    return entry(name).kind == "learned"


def policy_path(name: str) -> Path | None:
    """Folder of a learned controller name (None for linear laws); raises at once if missing."""
    e = entry(name)
    if e.kind != "learned":
        return None
    p = e.path if e.path is not None else Path(name.partition(":")[2]).expanduser()
    if not p.exists():
        raise FlutterInputError(f"policy file not found for {name!r}: {p}")
    return p


def check_controller(name: str) -> str:
    """Validate a controller name before any work (missing or damaged policy and law files included)."""
    policy_path(name)
    if name not in _ENTRIES and entry(name) is _PREFIXES.get("statespace"):
        from agents.controllers.external import read_statespace

        read_statespace(name.partition(":")[2])
    return name


def load_law(name: str, env, protocol: EvaluationProtocol = PROTOCOL) -> Controller:
    """The law ``name`` ready to act in ``env`` (an environment, its batched twin, or a core):
    designed for the environment's wing at its nominal Mach number (a model-based law) or
    loaded (a learned one), and bound to it."""
    from flutter_env.envs.view import law_view

    view = law_view(env)
    law = make_controller(name, view.wing, view.config.nominal_mach, protocol)
    return law.for_env(view) if hasattr(law, "for_env") else law


def make_controller(name: str, wing, mach: float, protocol: EvaluationProtocol = PROTOCOL) -> Controller:
    """The controller ``name`` for ``wing`` at Mach ``mach`` (module docstring)."""
    e = entry(name)
    if e.kind == "learned":
        return _learned(wing, mach, protocol, path=policy_path(name), name=name)
    return e.make(wing, mach, protocol, name.partition(":")[2] if name not in _ENTRIES else None)
