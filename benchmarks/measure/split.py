"""The held-out test split (``benchmarks/test_split.json``): its schema, its conditions as
environment arguments, and a law's evaluation on every condition through the engine (designed
once per Mach number and frozen, or redesigned per condition for the oracle rows)."""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from agents.controllers.registry import make_controller
from benchmarks import BENCHMARKS_DIR
from flutter_env._validate import FlutterInputError
from flutter_env.config import ACTUATOR_DRAWS, EnvConfig
from flutter_env.evaluation.engine import run_batch
from flutter_env.evaluation.episodes import Cell, summarise
from flutter_env.wings import get_wing

SPLIT_PATH = BENCHMARKS_DIR / "test_split.json"
#: version 4 (:mod:`benchmarks.studies.split_design`); version 3 stays at :data:`SPLIT_PATH` for its scores
SPLIT_V4_PATH = BENCHMARKS_DIR / "test_split_v4.json"


SPLIT_VERSIONS = (1, 2, 3, 4)
SPLIT_SCHEMA = "flutter_env test split"
#: a condition's keys in the file; ``env`` holds any other environment argument
CONDITION_KEYS = ("name", "mach", "qbar_ratio", "gust_intensity", "env")


def _jsonable(v):
    return list(v) if isinstance(v, tuple) else v


@dataclass(frozen=True)
class SplitCondition:
    """One held-out condition: its name, its environment (:class:`flutter_env.config.EnvConfig`,
    validated by the environment's own checks; the observation is a law's: :meth:`config`) and
    the environment arguments the file gives beyond Mach, q̄ ratio and gust (``env``)."""

    name: str
    env: EnvConfig
    arguments: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def from_json(cls, c: Any, where: str) -> "SplitCondition":
        if not isinstance(c, dict) or set(c) - set(CONDITION_KEYS):
            raise FlutterInputError(f"{where}: keys must be {', '.join(CONDITION_KEYS)}; got {c!r}")
        if not c.get("name") or not isinstance(c["name"], str):
            raise FlutterInputError(f"{where}: each condition needs a name, got {c.get('name')!r}")
        extra = c.get("env") or {}
        if not isinstance(extra, dict):
            raise FlutterInputError(f"{where}: env must be a mapping of environment arguments, got {extra!r}")
        if set(extra) & set(CONDITION_KEYS[1:4]) or "observation" in extra:
            raise FlutterInputError(f"{where}: env may not repeat mach, qbar_ratio, gust_intensity or set the "
                                    f"observation (a law's own); got {sorted(extra)}")
        args = tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in extra.items()))
        try:
            env = EnvConfig.from_kwargs(mach=c.get("mach"), qbar_ratio=c.get("qbar_ratio"),
                                        gust_intensity=c.get("gust_intensity"), **dict(args))
        except (FlutterInputError, TypeError, ValueError) as exc:
            raise FlutterInputError(f"{where}: {exc}") from None
        if not isinstance(env.mach, float) or not isinstance(env.qbar_ratio, float):
            raise FlutterInputError(f"{where}: a test condition has one mach and one qbar_ratio, not a distribution")
        return cls(c["name"], env, args)

    def to_json(self) -> dict:
        return {"name": self.name, "mach": self.env.mach, "qbar_ratio": self.env.qbar_ratio,
                "gust_intensity": self.env.gust_intensity, "env": {k: _jsonable(v) for k, v in self.arguments}}

    def env_kwargs(self, observation: str) -> dict:
        """The condition as environment arguments (``gym.make``'s) for a law reading ``observation``."""
        return {"mach": self.env.mach, "qbar_ratio": self.env.qbar_ratio, "gust_intensity": self.env.gust_intensity,
                "observation": observation, **dict(self.arguments)}

    def config(self, observation: str, wing: str = "newsom") -> EnvConfig:
        """The condition's environment for a law reading ``observation`` on ``wing``."""
        return EnvConfig.from_kwargs(wing=wing, **self.env_kwargs(observation))


@dataclass(frozen=True)
class Split:
    """The held-out test split (``benchmarks/test_split.json``): ``episodes`` × ``duration_s``
    s at each condition, on the gust records of seeds ``seed`` on, the same for every law.
    Pickled as its JSON form (a condition's wing stays behind)."""

    version: int
    episodes: int
    duration_s: float
    seed: int
    conditions: tuple[SplitCondition, ...]
    description: str = ""

    @classmethod
    def from_json(cls, d: Any, source: str = "test split") -> "Split":
        """The split a JSON document gives, checked: a clear one-line error names what is wrong
        (``source``: where it came from, for the message)."""
        if not isinstance(d, dict) or d.get("version") not in SPLIT_VERSIONS:
            got = d.get("version") if isinstance(d, dict) else d
            raise FlutterInputError(f"{source}: 'version' must be one of {', '.join(map(str, SPLIT_VERSIONS))}, "
                                    f"got {got!r}")
        for key, kind in (("episodes", int), ("duration_s", (int, float)), ("seed", int), ("conditions", list)):
            if not isinstance(d.get(key), kind) or isinstance(d.get(key), bool):
                raise FlutterInputError(f"{source}: {key!r} must be {getattr(kind, '__name__', 'a number')}, "
                                        f"got {d.get(key)!r}")
        if d["episodes"] < 1 or d["duration_s"] <= 0 or not d["conditions"]:
            raise FlutterInputError(f"{source}: episodes >= 1, duration_s > 0 and at least one condition needed")
        conds = tuple(SplitCondition.from_json(c, f"{source}, condition {i}") for i, c in enumerate(d["conditions"]))
        names = [c.name for c in conds]
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise FlutterInputError(f"{source}: each condition needs a unique name; repeated: {dup}")
        return cls(int(d["version"]), int(d["episodes"]), float(d["duration_s"]), int(d["seed"]), conds,
                   str(d.get("description", "")))

    def to_json(self) -> dict:
        return {"schema": SPLIT_SCHEMA, "version": self.version, "description": self.description,
                "episodes": self.episodes, "duration_s": self.duration_s, "seed": self.seed,
                "conditions": [c.to_json() for c in self.conditions]}

    def __reduce__(self):
        return Split.from_json, (self.to_json(),)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.conditions)

    def only(self, *names: str) -> "Split":
        """The split restricted to the conditions named (in the split's order)."""
        missing = sorted(set(names) - set(self.names))
        if missing:
            raise FlutterInputError(f"no condition {missing} in the split; valid: {list(self.names)}")
        return replace(self, conditions=tuple(c for c in self.conditions if c.name in names))


def load_split(path: str | Path = SPLIT_PATH) -> Split:
    """The test split in ``path``, checked against its schema (versions 1-4 share it; 4
    (``test_split_v4.json``) has conditions chosen on validation records to discriminate
    (:mod:`benchmarks.studies.split_design`); 3 raised the episodes to the protocol's 100; 2 gives
    the reduced-authority condition as ``authority`` instead of smaller ``limits``, so that
    a learned law's action asks for the same deflection)."""
    p = Path(path)
    try:
        d = json.loads(p.read_text())
    except (OSError, ValueError) as exc:
        raise FlutterInputError(f"test split {p}: cannot read it as JSON ({exc})") from None
    return Split.from_json(d, f"test split {p}")


def evaluate_on_split(policy, observation: str, split: Split, wing: str = "newsom",
                      episodes: int | None = None, duration: float | None = None, progress: bool = False,
                      oracle: bool = False) -> dict:
    """Survival and rms δ, δ̇ per m/s of one law at every condition of the split, through the
    engine: one batch per set of environment arguments other than the actuator's (one for the
    shipped split) holding every condition's episodes at its own Mach number, each condition's
    actuator and sensors per copy.  A classical law is given as its name: designed at each Mach
    number's design point, bound once to that Mach number's nominal environment and frozen.
    ``oracle``: the law redesigned on each condition's own environment (actuator and sensors as
    its nominal), one batch a condition: the "oracle redesign" row."""
    if oracle:
        return _oracle_on_split(policy, observation, split, wing, episodes, duration)

    E = int(episodes or split.episodes)
    D = float(duration or split.duration_s)
    groups: dict[tuple, list[int]] = {}
    for j, c in enumerate(split.conditions):
        c.config(observation, wing)  # a condition this law's observation cannot take fails here, named
        groups.setdefault(tuple((k, v) for k, v in c.arguments if k not in ACTUATOR_DRAWS), []).append(j)
    rows: list[dict | None] = [None] * len(split.conditions)
    for other, idx in groups.items():
        conds = [split.conditions[j] for j in idx]
        machs = sorted({c.env.mach for c in conds})
        law = {m: make_controller(policy, get_wing(wing), m) for m in machs} if isinstance(policy, str) else policy
        cfg = EnvConfig.from_kwargs(wing=wing, mach=conds[0].env.mach, observation=observation,
                                    qbar_ratio=conds[0].env.qbar_ratio, **dict(other))
        cells = [Cell(c.env.qbar_ratio, c.env.gust_intensity, mach=c.env.mach,
                      **{k: (float(getattr(c.env, k)) if k in dict(c.arguments) else None) for k in ACTUATOR_DRAWS})
                 for c in conds]
        eps, _ = run_batch(law, cfg, cells, E, D, split.seed)
        for j, c, ep in zip(idx, conds, eps):
            rows[j] = _split_row(c, ep)
    return {"observation": observation, "episodes": E, "duration_s": D, "rows": rows}


def _split_row(c: SplitCondition, ep) -> dict:
    r = summarise(ep)
    return {"condition": c.name, "survival_rate": r.survival_rate,
            "td_rms_delta_deg_per_mps": r.td_rms_delta_deg_per_mps,
            "td_rms_delta_rate_deg_s_per_mps": r.td_rms_delta_rate_deg_s_per_mps,
            "limit_fraction": r.limit_fraction, "episode_data": ep.to_json()}


def _oracle_on_split(name: str, observation: str, split: Split, wing: str, episodes, duration) -> dict:
    """:func:`evaluate_on_split` with the classical law ``name`` redesigned on each condition's
    own environment (its actuator and sensors as nominal), one batch a condition."""

    E = int(episodes or split.episodes)
    D = float(duration or split.duration_s)
    rows = []
    for c in split.conditions:
        law = make_controller(name, get_wing(wing), c.env.mach)
        eps, _ = run_batch(law, c.config(observation, wing), [Cell(c.env.qbar_ratio, c.env.gust_intensity)], E, D,
                           split.seed)
        rows.append(_split_row(c, eps[0]))
    return {"observation": observation, "episodes": E, "duration_s": D, "rows": rows, "oracle_redesign": True}


def check_reusable(ev: dict, job: dict, path: Path) -> None:
    """An evaluation found on disk is reused only where it was made with the job's settings
    (observation, episodes, duration, the split's conditions and first seed); otherwise a
    one-line error names the difference (never a silent reuse)."""
    split = job["split"]
    want = {"observation": job["obs"], "episodes": int(job["episodes"] or split.episodes),
            "duration_s": float(job["duration"] or split.duration_s), "conditions": list(split.names),
            "seed": split.seed}
    rows = ev.get("rows") or []
    have = {"observation": ev.get("observation"), "episodes": ev.get("episodes"), "duration_s": ev.get("duration_s"),
            "conditions": [r.get("condition") for r in rows],
            "seed": (rows[0].get("episode_data") or {}).get("seed") if rows else None}
    diff = [f"{k} {have[k]!r} (this run: {want[k]!r})" for k in want if have[k] != want[k]]
    if diff:
        raise FlutterInputError(f"{path} was made with other settings: {'; '.join(diff)}; use a new --out folder "
                                "or remove the file")
