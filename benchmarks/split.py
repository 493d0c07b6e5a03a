"""The held-out test split (``benchmarks/test_split.json``): its schema, its conditions as
environment arguments, and a law's evaluation on every condition through the engine (designed
once per Mach number and frozen, or redesigned per condition for the oracle rows)."""

from __future__ import annotations

import json
from pathlib import Path

from agents.controllers.registry import make_controller
from flutter_env._validate import FlutterInputError
from flutter_env.config import ACTUATOR_DRAWS, EnvConfig
from flutter_env.engine import run_batch
from flutter_env.episodes import Cell, summarise
from flutter_env.wings import get_wing

SPLIT_PATH = Path(__file__).resolve().parent / "test_split.json"


SPLIT_VERSIONS = (1, 2, 3)


def load_split(path: str | Path = SPLIT_PATH) -> dict:
    """The test split, checked against its schema (versions 1-3 share it; 3 raised the episodes
    to the protocol's 100; 2 gives the
    reduced-authority condition as ``authority`` instead of smaller ``limits``, so that a
    learned law's action asks for the same deflection): a clear error names what is wrong."""
    p = Path(path)
    try:
        d = json.loads(p.read_text())
    except (OSError, ValueError) as exc:
        raise FlutterInputError(f"test split {p}: cannot read it as JSON ({exc})") from None
    if not isinstance(d, dict) or d.get("version") not in SPLIT_VERSIONS:
        got = d.get("version") if isinstance(d, dict) else d
        raise FlutterInputError(f"test split {p}: 'version' must be 1, 2 or 3, got {got!r}")
    for key, kind in (("episodes", int), ("duration_s", (int, float)), ("seed", int), ("conditions", list)):
        if not isinstance(d.get(key), kind) or isinstance(d.get(key), bool):
            raise FlutterInputError(f"test split {p}: {key!r} must be {getattr(kind, '__name__', 'a number')}, "
                                    f"got {d.get(key)!r}")
    if d["episodes"] < 1 or d["duration_s"] <= 0 or not d["conditions"]:
        raise FlutterInputError(f"test split {p}: episodes >= 1, duration_s > 0 and at least one condition needed")
    names = set()
    for i, c in enumerate(d["conditions"]):
        where = f"test split {p}, condition {i}"
        if not isinstance(c, dict) or set(c) - {"name", "mach", "qbar_ratio", "gust_intensity", "env"}:
            raise FlutterInputError(f"{where}: keys must be name, mach, qbar_ratio, gust_intensity, env; got {c!r}")
        if not 0 < float(c.get("mach", -1)) < 1:
            raise FlutterInputError(f"{where}: mach must lie in (0, 1), got {c.get('mach')!r}")
        if not 0 < float(c.get("qbar_ratio", -1)) <= 50:
            raise FlutterInputError(f"{where}: qbar_ratio must lie in (0, 50], got {c.get('qbar_ratio')!r}")
        if not float(c.get("gust_intensity", -1)) >= 0:
            raise FlutterInputError(f"{where}: gust_intensity must be >= 0 m/s, got {c.get('gust_intensity')!r}")
        if c.get("name") in names or not c.get("name"):
            raise FlutterInputError(f"{where}: each condition needs a unique name, got {c.get('name')!r}")
        names.add(c["name"])
        if not isinstance(c.get("env", {}), dict):
            raise FlutterInputError(f"{where}: env must be a mapping of environment arguments")
    return d


def condition_kwargs(c: dict, observation: str) -> dict:
    """Environment arguments of one test condition for a law reading ``observation``."""
    env = {k: (tuple(v) if isinstance(v, list) else v) for k, v in (c.get("env") or {}).items()}
    return {"mach": float(c["mach"]), "qbar_ratio": float(c["qbar_ratio"]),
            "gust_intensity": float(c["gust_intensity"]), "observation": observation, **env}


def evaluate_on_split(policy, observation: str, split: dict, wing: str = "newsom",
                      episodes: int | None = None, duration: float | None = None, progress: bool = False,
                      oracle: bool = False) -> dict:
    """Survival and rms δ, δ̇ per m/s of one law at every condition of the split, through the
    engine: one batch per Mach number (and per set of other environment arguments) holding
    every condition's episodes, the law designed (bound) once on that Mach number's nominal
    environment and frozen, each condition's actuator and sensors per copy.  A classical law
    is given as its name (designed at each Mach number's design point).  ``oracle``: the law
    redesigned on each condition's own environment (actuator and sensors as its nominal), one
    batch a condition: the "oracle redesign" row."""
    if oracle:
        return _oracle_on_split(policy, observation, split, wing, episodes, duration)

    E = int(episodes or split["episodes"])
    D = float(duration or split["duration_s"])
    groups: dict[tuple, list[int]] = {}
    for j, c in enumerate(split["conditions"]):
        kw = {"wing": wing, **condition_kwargs(c, observation)}
        EnvConfig.from_kwargs(**kw)  # a bad condition fails here, named
        other = {k: v for k, v in (c.get("env") or {}).items() if k not in ACTUATOR_DRAWS}
        groups.setdefault((float(c["mach"]), json.dumps(other, sort_keys=True)), []).append(j)
    rows: list[dict | None] = [None] * len(split["conditions"])
    for (mach, other), idx in groups.items():
        law = make_controller(policy, get_wing(wing), mach) if isinstance(policy, str) else policy
        conds = [split["conditions"][j] for j in idx]
        extra = {k: (tuple(v) if isinstance(v, list) else v) for k, v in json.loads(other).items()}
        cfg = EnvConfig.from_kwargs(wing=wing, mach=mach, observation=observation,
                                    qbar_ratio=float(conds[0]["qbar_ratio"]), **extra)
        cells = [Cell(float(c["qbar_ratio"]), float(c["gust_intensity"]),
                      **{k: (float(c["env"][k]) if k in (c.get("env") or {}) else None) for k in ACTUATOR_DRAWS})
                 for c in conds]
        eps, _ = run_batch(law, cfg, cells, E, D, int(split["seed"]))
        for j, c, ep in zip(idx, conds, eps):
            rows[j] = _split_row(c, ep)
    return {"observation": observation, "episodes": E, "duration_s": D, "rows": rows}


def _split_row(c: dict, ep) -> dict:
    r = summarise(ep)
    return {"condition": c["name"], "survival_rate": r.survival_rate,
            "td_rms_delta_deg_per_mps": r.td_rms_delta_deg_per_mps,
            "td_rms_delta_rate_deg_s_per_mps": r.td_rms_delta_rate_deg_s_per_mps,
            "limit_fraction": r.limit_fraction, "episode_data": ep.to_json()}


def _oracle_on_split(name: str, observation: str, split: dict, wing: str, episodes, duration) -> dict:
    """:func:`evaluate_on_split` with the classical law ``name`` redesigned on each condition's
    own environment (its actuator and sensors as nominal), one batch a condition."""

    E = int(episodes or split["episodes"])
    D = float(duration or split["duration_s"])
    rows = []
    for c in split["conditions"]:
        cfg = EnvConfig.from_kwargs(wing=wing, **condition_kwargs(c, observation))
        law = make_controller(name, get_wing(wing), float(c["mach"]))
        eps, _ = run_batch(law, cfg, [Cell(float(c["qbar_ratio"]), float(c["gust_intensity"]))], E, D,
                           int(split["seed"]))
        rows.append(_split_row(c, eps[0]))
    return {"observation": observation, "episodes": E, "duration_s": D, "rows": rows, "oracle_redesign": True}


def check_reusable(ev: dict, job: dict, path: Path) -> None:
    """An evaluation found on disk is reused only where it was made with the job's settings
    (observation, episodes, duration, the split's conditions and first seed); otherwise a
    one-line error names the difference (never a silent reuse)."""
    split = job["split"]
    want = {"observation": job["obs"], "episodes": int(job["episodes"] or split["episodes"]),
            "duration_s": float(job["duration"] or split["duration_s"]),
            "conditions": [c["name"] for c in split["conditions"]], "seed": int(split["seed"])}
    rows = ev.get("rows") or []
    have = {"observation": ev.get("observation"), "episodes": ev.get("episodes"), "duration_s": ev.get("duration_s"),
            "conditions": [r.get("condition") for r in rows],
            "seed": (rows[0].get("episode_data") or {}).get("seed") if rows else None}
    diff = [f"{k} {have[k]!r} (this run: {want[k]!r})" for k in want if have[k] != want[k]]
    if diff:
        raise FlutterInputError(f"{path} was made with other settings: {'; '.join(diff)}; use a new --out folder "
                                "or remove the file")
