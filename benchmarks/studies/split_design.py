"""Test split v4: conditions that discriminate, chosen on validation records before any law
they judge is trained (``flutter-bench split-design``).

Candidates (:data:`CANDIDATES`) vary one or two factors of the design point at a time — q̄
ratio, σ_w, Mach number, authority, actuator lag, accelerometer noise — inside the train
split's ranges (Mach 0.7 | 0.9, q̄ ratio 1.0-2.0, σ_w 1 m/s, authority 0.8-1.2, lag 0-10 ms,
noise 0-0.05 m/s²) and outside them.  Each reference law of :data:`REFERENCE_LAWS` (the
non-oracle laws the issue names: ``lqr-partial``, ``lqg-gust``, the shipped ``ppo-partial``)
runs ``episodes`` × the split's 20 s at every candidate on validation records (seeds from
:data:`VALIDATION_SEED`; no reported figure uses them).

Rule, fixed before the evaluations: a candidate is eligible where every reference law survives
within :data:`BAND` (5-95 %) of its validation episodes; from each factor group
(:data:`GROUPS`) the eligible candidate that discriminates most — the largest smallest
min(p, 1 - p) over the three laws, ties to the earlier candidate — is taken, so that the split
spans inside and outside the training ranges.  A group without an eligible candidate is
reported and left out (never filled with an ineligible one).

Episodes per condition (:func:`episodes_for_power`): the exact-McNemar design of a paired
comparison of two laws on common records, normal approximation (Connor 1987): n = ((z_{α'} √ψ
+ z_β √(ψ - Δ²)) / Δ)² for a difference Δ = 0.10 in survival at power 80 %, two-sided α' =
0.05 / m (Bonferroni, the most stringent step of Holm's correction over the m tests the
verdict runs) and ψ the discordant share of the records, taken as the median over the chosen
conditions and the reference-law pairs of the validation data.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy import stats

from benchmarks.measure.split import SPLIT_SCHEMA, Split, SplitCondition, evaluate_on_split
from flutter_env._validate import FlutterInputError, check_count
from flutter_env.evaluation.protocol import PROTOCOL
from flutter_env.records.files import read_json, write_record

#: the reference laws and the observation each reads
REFERENCE_LAWS = (("lqr-partial", "partial"), ("lqg-gust", "sensors"), ("ppo-partial", "partial"))
#: validation records of the candidates: seeds from here (validation range, apart from the
#: design choices' 20 000 on and training's periodic evaluation's 10 000 on)
VALIDATION_SEED = 30_000
BAND = (0.05, 0.95)
#: the v4 split's own records (reporting range, apart from v3's 70 000 on and the suite's 100 000 on)
REPORTING_SEED = 80_000
DURATION_S = 20.0


def _c(name: str, group: str, inside: bool, mach: float, q: float, gust: float = 1.0, **env) -> dict:
    return {"name": name, "group": group, "inside": inside, "mach": mach, "qbar_ratio": q, "gust_intensity": gust,
            "env": env}


CANDIDATES: tuple[dict, ...] = (
    _c("M0.9 q1.6", "q̄ inside", True, 0.9, 1.6),
    _c("M0.9 q1.65", "q̄ inside", True, 0.9, 1.65),
    _c("M0.9 q1.75", "q̄ inside", True, 0.9, 1.75),
    _c("M0.9 q2.0", "q̄ inside", True, 0.9, 2.0),
    _c("M0.7 q1.6", "q̄ inside", True, 0.7, 1.6),
    _c("M0.7 q1.75", "q̄ inside", True, 0.7, 1.75),
    _c("M0.7 q2.0", "q̄ inside", True, 0.7, 2.0),
    _c("M0.95 q2.25 (outside Mach and q)", "q̄ outside", False, 0.95, 2.25),
    _c("M0.95 q2.5 (outside Mach and q)", "q̄ outside", False, 0.95, 2.5),
    _c("M0.9 q2.25 (outside q)", "q̄ outside", False, 0.9, 2.25),
    _c("M0.7 q2.25 (outside q)", "q̄ outside", False, 0.7, 2.25),
    _c("M0.9 q1.5 gust 1.1 m/s", "gust outside", False, 0.9, 1.5, 1.1),
    _c("M0.9 q1.5 gust 1.2 m/s", "gust outside", False, 0.9, 1.5, 1.2),
    _c("M0.9 q1.5 gust 1.5 m/s", "gust outside", False, 0.9, 1.5, 1.5),
    _c("M0.9 q1.25 gust 1.5 m/s", "gust outside", False, 0.9, 1.25, 1.5),
    _c("M0.95 q1.5 gust 1.5 m/s (outside Mach)", "Mach outside", False, 0.95, 1.5, 1.5),
    _c("M0.9 q1.5 gust 1.83 m/s", "gust outside", False, 0.9, 1.5, 1.83),
    _c("M0.8 q1.5 (between Mach)", "Mach between", False, 0.8, 1.5),
    _c("M0.8 q1.6 (between Mach)", "Mach between", False, 0.8, 1.6),
    _c("M0.8 q1.75 (between Mach)", "Mach between", False, 0.8, 1.75),
    _c("M0.95 q1.5 (outside Mach)", "Mach outside", False, 0.95, 1.5),
    _c("M0.95 q1.75 (outside Mach)", "Mach outside", False, 0.95, 1.75),
    _c("M0.95 q2.0 (outside Mach)", "Mach outside", False, 0.95, 2.0),
    _c("M0.95 q1.6 (outside Mach)", "Mach outside", False, 0.95, 1.6),
    _c("M0.95 q1.65 (outside Mach)", "Mach outside", False, 0.95, 1.65),
    _c("M0.95 q1.7 (outside Mach)", "Mach outside", False, 0.95, 1.7),
    _c("M0.95 q1.5 gust 1.25 m/s (outside Mach)", "Mach outside", False, 0.95, 1.5, 1.25),
    _c("M0.9 q1.5 authority 0.8", "actuator inside", True, 0.9, 1.5, authority=0.8),
    _c("M0.9 q1.5 lag 5 ms", "actuator inside", True, 0.9, 1.5, actuator_lag=0.005),
    _c("M0.9 q1.5 lag 7.5 ms", "actuator inside", True, 0.9, 1.5, actuator_lag=0.0075),
    _c("M0.9 q1.5 authority 0.75", "actuator outside", False, 0.9, 1.5, authority=0.75),
    _c("M0.9 q1.5 authority 0.7", "actuator outside", False, 0.9, 1.5, authority=0.7),
    _c("M0.9 q1.25 authority 0.7", "actuator outside", False, 0.9, 1.25, authority=0.7),
    _c("M0.9 q1.25 lag 15 ms", "actuator outside", False, 0.9, 1.25, actuator_lag=0.015),
    _c("M0.9 q1.5 lag 12.5 ms", "actuator outside", False, 0.9, 1.5, actuator_lag=0.0125),
    _c("M0.9 q1.4 authority 0.75", "actuator outside", False, 0.9, 1.4, authority=0.75),
    _c("M0.9 q1.4 authority 0.7", "actuator outside", False, 0.9, 1.4, authority=0.7),
    _c("M0.9 q1.25 authority 0.6", "actuator outside", False, 0.9, 1.25, authority=0.6),
    _c("M0.9 q1.25 lag 12.5 ms", "actuator outside", False, 0.9, 1.25, actuator_lag=0.0125),
    _c("M0.7 q1.5 noise 0.05", "sensors inside", True, 0.7, 1.5, sensor_noise=0.05),
    _c("M0.9 q1.5 noise 0.05", "sensors inside", True, 0.9, 1.5, sensor_noise=0.05),
    _c("M0.7 q1.5 noise 0.1", "sensors outside", False, 0.7, 1.5, sensor_noise=0.1),
    _c("M0.8 q1.5 noise 0.1 (between Mach)", "sensors outside", False, 0.8, 1.5, sensor_noise=0.1),
)
#: factor groups, each giving at most one condition, in the split's order
GROUPS = tuple(dict.fromkeys(c["group"] for c in CANDIDATES))


def candidate_split(episodes: int, seed: int = VALIDATION_SEED, candidates=CANDIDATES) -> Split:
    """The candidates as a split on validation records (not a test split: never reported)."""
    conds = tuple(SplitCondition.from_json({k: c[k] for k in ("name", "mach", "qbar_ratio", "gust_intensity", "env")},
                                           f"candidate {c['name']}") for c in candidates)
    return Split(4, int(episodes), DURATION_S, int(seed), conds)


def evaluate_candidates(episodes: int = 100, progress: bool = True, candidates=CANDIDATES) -> dict:
    """Each reference law's per-episode survival at every candidate (validation records)."""
    from tqdm import tqdm

    check_count("episodes", episodes)
    split = candidate_split(episodes, candidates=candidates)
    out = {}
    for law, obs in tqdm(REFERENCE_LAWS, desc="candidate conditions", unit="law", disable=not progress):
        ev = evaluate_on_split(law, obs, split)
        out[law] = {r["condition"]: r["episode_data"]["survived"] for r in ev["rows"]}
    return out


def _key(c: dict) -> str:
    return json.dumps({k: c[k] for k in ("name", "mach", "qbar_ratio", "gust_intensity", "env")}, sort_keys=True)


def choose(survived: dict) -> dict:
    """The rule of the module docstring over per-episode survival ``survived[law][condition]``."""
    rows = []
    for c in CANDIDATES:
        p = {law: float(np.mean(survived[law][c["name"]])) for law, _ in REFERENCE_LAWS}
        eligible = all(BAND[0] <= v <= BAND[1] for v in p.values())
        rows.append({**c, "validation_survival": p, "eligible": eligible,
                     "discrimination": min(min(v, 1 - v) for v in p.values())})
    chosen, missing = [], []
    for g in GROUPS:
        ok = [r for r in rows if r["group"] == g and r["eligible"]]
        if ok:
            chosen.append(max(ok, key=lambda r: (r["discrimination"], -rows.index(r)))["name"])
        else:
            missing.append(g)
    return {"candidates": rows, "chosen": chosen, "groups_without_eligible": missing}


def discordance(survived: dict, names) -> list[float]:
    """The discordant share of the records for every reference-law pair at every named condition."""
    laws = [law for law, _ in REFERENCE_LAWS]
    out = []
    for n in names:
        for i, a in enumerate(laws):
            for b in laws[i + 1:]:
                x, y = np.asarray(survived[a][n], bool), np.asarray(survived[b][n], bool)
                out.append(float(np.mean(x != y)))
    return out


def episodes_for_power(psi: float, tests: int, delta: float = 0.10, alpha: float = 0.05, power: float = 0.8) -> int:
    """Records a paired comparison needs (module docstring's formula)."""
    if not 0 < delta < 1 or not delta**2 < psi <= 1:
        raise FlutterInputError(f"power: need 0 < delta² < psi <= 1, got delta {delta}, psi {psi}")
    check_count("tests", tests)
    za = stats.norm.ppf(1 - alpha / tests / 2)
    zb = stats.norm.ppf(power)
    return int(math.ceil(((za * math.sqrt(psi) + zb * math.sqrt(psi - delta**2)) / delta) ** 2))


def design_split(survived: dict, tests: int, episodes: int | None = None) -> tuple[dict, dict]:
    """(the v4 split as JSON, the design record) from the candidates' validation survival;
    ``tests``: the m of the power calculation; ``episodes`` overrides its result."""
    pick = choose(survived)
    if not pick["chosen"]:
        raise FlutterInputError("no candidate condition is within the band for every reference law")
    psi = float(np.median(discordance(survived, pick["chosen"])))
    n = episodes_for_power(max(psi, 0.0101), tests)
    by = {c["name"]: c for c in CANDIDATES}
    conds = [{k: by[nm][k] for k in ("name", "mach", "qbar_ratio", "gust_intensity", "env")} for nm in pick["chosen"]]
    E = int(episodes or n)
    n_val = len(next(iter(survived.values()))[pick["chosen"][0]])
    split = {"schema": SPLIT_SCHEMA, "version": 4,
             "description": ("Held-out evaluation conditions chosen on validation records "
                             "(benchmarks/studies/split_design.py: "
                             f"every reference law {', '.join(law for law, _ in REFERENCE_LAWS)} survives "
                             f"{BAND[0]:.0%}-{BAND[1]:.0%} of {n_val} validation episodes from seed "
                             f"{VALIDATION_SEED}), one a factor group, inside and outside the training ranges; "
                             "episodes from a power calculation (a 10-point survival "
                             f"difference at power 80 %, Holm over {tests} tests). Version 3 is kept as "
                             "benchmarks/test_split.json."),
             "episodes": E, "duration_s": DURATION_S, "seed": REPORTING_SEED, "conditions": conds}
    Split.from_json(split, "test split v4")
    record = {"schema_version": 1, "rule": __doc__.split("Rule, fixed before the evaluations: ")[1].split("\n\n")[0]
              .replace("\n", " "), "band": list(BAND), "validation_seed": VALIDATION_SEED,
              "validation_episodes": n_val, "validation_seed_range": PROTOCOL.seed_range(VALIDATION_SEED, n_val),
              "power": {"delta": 0.10, "power": 0.8, "alpha": 0.05, "tests": tests, "discordance_median": psi,
                        "discordance": discordance(survived, pick["chosen"]), "episodes_needed": n,
                        "episodes_used": E},
              **pick}
    return split, record


def main_run(out: str | Path, episodes: int, tests: int, use: int | None, progress: bool = True) -> dict:
    """``flutter-bench split-design``: evaluate, choose, write ``split.json`` and ``design.json``."""
    out = Path(out)
    surv_path = out / "validation.json"
    old = read_json(surv_path) if surv_path.is_file() else {}
    same = old.get("episodes") == episodes and old.get("seed") == VALIDATION_SEED
    kept = {k: v for k, v in (old.get("by_candidate") or {}).items() if same}  # the same definition, records
    todo = [c for c in CANDIDATES if _key(c) not in kept]
    if todo:
        new = evaluate_candidates(episodes, progress, tuple(todo))
        kept.update({_key(c): {law: new[law][c["name"]] for law, _ in REFERENCE_LAWS} for c in todo})
        write_record(surv_path, {"episodes": episodes, "seed": VALIDATION_SEED, "by_candidate": kept}, indent=None)
    survived = {law: {c["name"]: kept[_key(c)][law] for c in CANDIDATES} for law, _ in REFERENCE_LAWS}
    split, record = design_split(survived, tests, use)
    write_record(out / "split.json", split)
    write_record(out / "design.json", record)
    return record


__all__ = ["CANDIDATES", "choose", "design_split", "episodes_for_power", "evaluate_candidates"]
