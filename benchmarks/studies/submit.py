"""``flutter-bench submit PATH --name NAME``: a law from outside the project, judged as every
shipped law is, beside them.

PATH is a law file (``.npz`` / ``.mat``: :mod:`agents.controllers.external`) or a policy
folder (a training run's ``best/`` or any folder ``ppo:PATH`` loads).  The law is frozen as it
comes; a file law must be stabilising at the design point (Mach 0.9, the protocol's design
margin × q̄_F), else it is refused.  It is then evaluated on the reporting records of the test
split (``benchmarks/test_split.json``: every condition, 100 episodes × 20 s, seeds from the
split's) through the engine, and judged with the shipped laws of its observation — the
classical ones (and their oracle-redesign rows) and the learned ones — on those same records,
whose evaluations ship in ``benchmarks/data/verdict-shipped/evaluations`` and are reused
(checked to be of the same records): the aggregate over every condition with its hierarchical
bootstrap interval (records only, one seed) and the paired per-condition tests with Holm's
correction (:mod:`benchmarks.studies.verdict`).  Its loop margins at each Mach number's design point
(linearised, and empirical in the engine) complete the card.

Writes ``card.json`` and ``card.md`` (and ``evaluations/``) to ``--out`` (default
``submissions/NAME``), a new or empty folder.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

from agents.controllers.external import FILE_KINDS, check_stabilising
from agents.controllers.registry import check_controller, entry, make_controller, names
from benchmarks import DATA_DIR
from benchmarks.measure.evaluate import law_core
from benchmarks.measure.split import SPLIT_PATH, load_split
from benchmarks.report.verdict import card_markdown
from benchmarks.studies.stability import DELAY_STEPS, GAIN_DB, MACHS, empirical, linearised
from benchmarks.studies.sweep import CLASSICAL, ORACLE, ORACLE_LAWS, judge
from flutter_env._validate import FlutterInputError
from flutter_env.evaluation.protocol import PROTOCOL
from flutter_env.records.files import read_record, write_record, write_text
from flutter_env.wings import get_wing

SHIPPED = DATA_DIR / "verdict-shipped"
CARD_SCHEMA = "flutter_env submission card"
CARD_VERSION = 1
NAME_PATTERN = re.compile(r"^[a-z0-9][a-z0-9._-]{0,63}$")


def law_spec(path: str | Path) -> str:
    """The controller name of a submitted PATH: ``statespace:PATH`` for a law file, ``ppo:PATH``
    for a policy folder."""
    p = Path(path).expanduser()
    if p.suffix in FILE_KINDS:
        return f"statespace:{p}"
    if p.is_dir():
        return f"ppo:{p}"
    raise FlutterInputError(f"submit: PATH must be a law file ({' or '.join(FILE_KINDS)}) or a policy folder, "
                            f"got {str(path)!r}")


def check_name(name: str) -> str:
    if not NAME_PATTERN.match(name or ""):
        raise FlutterInputError(f"--name must be 1-64 characters of a-z, 0-9, '.', '_', '-' (starting with a letter "
                                f"or digit), got {name!r}")
    if name in names():
        raise FlutterInputError(f"--name {name!r} is a shipped law's name; choose another")
    return name


def shipped_learned(observation: str, results: Path = SHIPPED) -> list[str]:
    """The shipped learned laws on ``observation`` whose split evaluations are in ``results``."""
    out = []
    for f in sorted((Path(results) / "evaluations").glob("*.json")):
        n = f.stem
        if "." in n or n in CLASSICAL.get(observation, ()) or entry(n).kind != "learned":
            continue
        if read_record(f).get("observation") == observation:
            out.append(n)
    return out


def _new_folder(out: Path) -> None:
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise FlutterInputError(f"--out {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()):
        raise FlutterInputError(f"--out {out} is not empty; a card is never written over another")
    (out / "evaluations").mkdir(parents=True, exist_ok=True)


def margins(law, name: str, empirical_too: bool = True) -> list[dict]:
    """The law's loop margins at each Mach number's design point (:mod:`benchmarks.studies.stability`)."""
    rows = []
    for mach in MACHS:
        row = {"controller": name, "mach": mach, "linearised": linearised(name, law, mach)}
        if empirical_too:
            row["empirical"] = empirical(law.for_env(law_core(law, mach)), mach)
        rows.append(row)
    return rows


def submit(path: str | Path, name: str, out: str | Path | None = None, episodes: int | None = None,
           duration: float | None = None, n_resamples: int = 2000, empirical_margins: bool = True,
           split_path: str | Path = SPLIT_PATH, results: str | Path = SHIPPED) -> dict:
    """The card of the module docstring (also written to ``out``); ``split_path``, ``episodes``
    and ``duration`` other than the protocol's evaluate the shipped laws anew; ``results`` the
    folder of the shipped verdict's evaluations (``evaluations/LAW.json``) reused on its records."""
    name = check_name(name)
    results = Path(results)
    if not (results / "evaluations").is_dir():
        raise FlutterInputError(f"--results {results}: no evaluations/ folder of a verdict (the shipped one: "
                                f"{SHIPPED})")
    spec = check_controller(law_spec(path))
    wing = get_wing("newsom")
    law = make_controller(spec, wing, 0.9)
    obs = law.observation
    if spec.startswith("statespace:"):
        check_stabilising(law, wing, 0.9, PROTOCOL.design_margin, PROTOCOL.observation_kwargs(obs))
    out = Path(out or Path("submissions") / name)
    _new_folder(out)
    split = load_split(split_path)
    learned = shipped_learned(obs, results)
    classical = list(CLASSICAL[obs])
    shipped_records = Path(split_path).resolve() == SPLIT_PATH and episodes is None and duration is None
    for n in learned + classical + [c + ORACLE for c in classical if c in ORACLE_LAWS]:
        src = results / "evaluations" / f"{n.replace(ORACLE, '.oracle')}.json"
        if shipped_records and src.is_file():
            shutil.copyfile(src, out / "evaluations" / src.name)
    laws = [(name, "submission", obs, spec)] + [(p, "policy", obs) for p in learned]
    families = {name: [name], **{p: [p] for p in learned}}
    agg = judge(out, laws, families, classical, split, split_path, episodes, duration, None, n_resamples)
    evaluations = agg.pop("_evaluations")
    rows = margins(law, name, empirical_margins)
    card = {"schema": CARD_SCHEMA, "version": CARD_VERSION, "name": name, "law": spec, "observation": obs,
            "protocol": PROTOCOL.to_json(), "records": agg["split"], "verdict": agg, "margins": rows,
            "command": f"flutter-bench submit {path} --name {name}"}
    write_record(out / "card.json", card, default=float)
    write_text(out / "card.md", card_markdown(card, evaluations, GAIN_DB, DELAY_STEPS))
    return card


