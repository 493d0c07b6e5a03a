"""``flutter-bench reproduce [--quick] [--check]``: regenerate every generated table of the README
and ``docs/`` from the result files that produce them.

A generated table sits between two markers naming its block,

    <!-- begin: NAME -->
    ...
    <!-- end: NAME -->

and :data:`BLOCKS` maps each name to its renderer (a function of the shipped result files) and
the command that makes those files.  The full form reruns every command into
``results/`` first (hours: the verdict trains three PPO seeds), then renders; ``--quick``
renders from the shipped files only (seconds); ``--check`` writes nothing and fails, naming
each stale block, where a page differs from what its files render (the CI runs
``--quick --check``).  Prose that quotes a number is not generated: it cites the table above it.
"""

from __future__ import annotations

import argparse
import json
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from benchmarks import CHECKOUT, DATA_DIR, RESULTS_DIR
from benchmarks.measure.statistics import kaplan_meier
from benchmarks.report.format import ci as _ci
from benchmarks.report.format import episode_key, fmt
from benchmarks.report.split_design import split_design_table
from benchmarks.report.stability import margins_table
from benchmarks.report.suite import design_ranking, design_rows, headline
from benchmarks.report.task_scores import tasks_report
from benchmarks.studies.compare import contest_report
from benchmarks.studies.compare import report as compare_report
from benchmarks.studies.grid import SCHEMA_VERSION as GRID_SCHEMA_VERSION
from flutter_env._validate import FlutterInputError
from flutter_env.aeroelastic.calibration import compare_with_paper, residual_table
from flutter_env.evaluation.runs import wilson_interval
from flutter_env.records import markdown
from flutter_env.records.files import SCHEMA_VERSION, read_json, read_record, today_keys, write_text
from flutter_env.wings import NEWSOM

ROOT = CHECKOUT
RESULTS = RESULTS_DIR
PAGES = ("README.md", "docs/results.md", "docs/tasks.md", "docs/reference.md", "docs/model.md", "docs/cli.md")
MARK = re.compile(r"(<!-- begin: (?P<name>[a-z0-9-]+) -->\n)(?P<body>.*?)(<!-- end: (?P=name) -->)", re.S)


def _json(rel: str, version: int = SCHEMA_VERSION, base: Path = RESULTS) -> dict:
    p = base / rel
    if not p.is_file():
        raise FlutterInputError(f"reproduce: {p} is missing; run its command first (flutter-bench reproduce)")
    return read_record(p, version)


def ladder_table() -> str:
    """Survival and rms at each Mach number's design point (``ladder.json``)."""
    lad = _json("ladder/ladder.json")
    rows = {(r["controller"], r["mach"]): r for r in lad["rows"]}
    laws = list(dict.fromkeys(r["controller"] for r in lad["rows"]))
    table = []
    for law in laws:
        cells = [law]
        for mach in (0.9, 0.7):
            r = rows.get((law, mach), {})
            d, v = r.get("td_rms_delta_deg_per_mps"), r.get("td_rms_delta_rate_deg_s_per_mps")
            cells += [fmt(r.get("survival_rate"), ".1%"), fmt(d, ".3f"), fmt(v, ".0f")]
        table.append(cells)
    lines = markdown.table(("law", "survival, Mach 0.9", "rms δ", "rms δ̇", "survival, Mach 0.7", "rms δ", "rms δ̇"),
                           table)
    rec = lad["records"]
    lines += ["", f"Records: seeds {rec['seed']} on ({rec['seed_range']} range), {rec['episodes']} × "
                  f"{rec['duration_s']:g} s a law (`results/ladder/ladder.json`)."]
    return "\n".join(lines)


def verdict_table(rel: str = "verdict/aggregate.json") -> str:
    """The aggregate over every test condition (a sweep's ``aggregate.json``)."""
    agg = _json(rel)
    rows = [(name.replace("|oracle", " (oracle redesign)"), e["kind"], e["seeds"], _ci(e["survival_mean"]),
             _ci(e["survival_iqm"]), _ci(e["score_mean"], False))
            for name, e in sorted(agg["laws"].items(), key=lambda kv: -kv[1]["survival_mean"]["value"])]
    lines = markdown.table(("law", "kind", "seeds", "survival, mean over the conditions [95 % CI]",
                            "survival IQM [95 % CI]", "rms δ score, mean [95 % CI]"), rows)
    s = agg["split"]
    lines += ["", f"Records: `{s['path']}` version {s['version']}, {len(agg['conditions'])} conditions × "
                  f"{agg['episodes']} episodes, seeds from {s['seed']} ({s['seed_range']} range); "
                  f"`results/{rel}`."]
    return "\n".join(lines)


def shipped_table() -> str:
    """The shipped learned laws on the test split against ``lqg-gust``."""
    agg = _json("verdict-shipped/aggregate.json", base=DATA_DIR)
    fams = sorted(agg["families"].items(), key=lambda kv: -kv[1]["survival_mean"]["value"])
    rows = [(name, _ci(e["survival_mean"]), "–" if (poi := e["probability_of_improvement"].get("lqg-gust")) is None
             else _ci(poi, False)) for name, e in fams]
    return "\n".join(markdown.table(("shipped law (one seed)", "survival, mean [95 % CI, records]",
                                     "P(survives more than `lqg-gust` at a condition) [95 % CI]"), rows))


def split_v4_block() -> str:
    """Test split v4's conditions and power calculation (``split-design/design.json``)."""
    return split_design_table(_json("split-design/design.json"))


def stability_block() -> str:
    """Linearised against empirical margins at Mach 0.9 (``stability.json``)."""
    res = _json("stability/stability.json")
    return margins_table([r for r in res["rows"] if r["mach"] == 0.9], res["protocol"], res["gain_grid_db"],
                         res["delay_grid_steps"])


def memory_block() -> str:
    """The memory and hybrid comparisons (``memory-study/compare.json``: flutter-bench compare)."""
    return compare_report(_json("memory-study/compare.json")).rstrip("\n")


def contest_block() -> str:
    """The best classical law against the best learned one at each condition
    (``contest/contest.json``: flutter-bench compare --contest)."""
    return contest_report(_json("contest/contest.json")).rstrip("\n")


def tasks_block(folder: str = "tasks") -> str:
    """The tasks' reference scores (``tasks/tasks.json``; ``tasks-60s/``: at the 60-s horizon)."""
    return tasks_report(_json(f"{folder}/tasks.json")).split("\n", 2)[2].rstrip("\n")


def _episode_rows(name: str, sets: list[tuple[str, dict]]) -> list[tuple]:
    out = []
    for label, ep in sets:
        s = ep["survived"]
        n, k = len(s), int(sum(s))
        lo, hi = wilson_interval(k, n)
        t = [ep["failure_time_s"][i] if not ok else ep["duration_s"] for i, ok in enumerate(s)]
        med = kaplan_meier(t, [not ok for ok in s], ep["duration_s"])["median_time_to_failure_s"] if k < n else None
        rms = [v for v in ep["rms_delta_deg_per_mps"] if v is not None]
        q = (sum(v * v for v in rms) / len(rms)) ** 0.5 if rms else None
        out.append((name, label, f"{k}/{n}", f"[{lo:.0%}, {hi:.0%}]",
                    "> " + format(ep["duration_s"], "g") if med is None else format(med, ".3g"),
                    "–" if q is None else format(q, ".3f")))
    return out


def reference_block() -> str:
    """Per-episode reference results: a summary of every shipped law's records."""
    lad = _json("ladder/ladder.json")
    by_law: dict[str, list] = {}
    for key, ep in lad["episodes"].items():
        law, mach = key.split("|")[:2]
        by_law.setdefault(law, []).append((f"ladder {mach} design point", ep))
    ev_dir = DATA_DIR / "verdict-shipped" / "evaluations"
    for f in sorted(ev_dir.glob("*.json")):
        if ".oracle" in f.name:
            continue
        ev = read_record(f)
        for r in ev["rows"]:
            by_law.setdefault(f.stem, []).append((f"split: {r['condition']}", r["episode_data"]))
    rows = [cells for law, sets in by_law.items() for cells in _episode_rows(law, sets)]
    return "\n".join(markdown.table(("law", "records", "survived", "Wilson 95 %", "KM median time to failure (s)",
                                     "rms δ (deg per m/s)"), rows))


SUITE_EXTRACT = "suite/design.json"


def suite_extract(results: dict) -> dict:
    """What the README's and docs' tables of a ``flutter-bench run`` read from its
    ``results.json``: the grid, the protocol, the records, every row, and the per-episode data
    of the design condition's cells only (the whole file is tens of MB)."""
    rows, _ = design_rows(results)
    keys = {episode_key(r["controller"], r["mach"], r["qbar_ratio"], r["gust_intensity_m_s"]) for r in rows}
    return {k: results[k] for k in ("schema_version", "grid", "protocol", "records", "rows", "env_steps")
            if k in results} | {"episodes": {k: v for k, v in results.get("episodes", {}).items() if k in keys}}


def _suite() -> dict:
    return _json(SUITE_EXTRACT, GRID_SCHEMA_VERSION)  # the suite's results.json's own version


def suite_headline() -> str:
    """The design condition's table of the default run (README)."""
    return headline(_suite()).split("\n\nStability at the same condition")[0]


def suite_stability() -> str:
    """The design condition's margins and boundaries of the default run."""
    text = headline(_suite())
    return "Stability at the same condition" + text.split("\n\nStability at the same condition", 1)[1]


def suite_ranking() -> str:
    """The paired ranking at the design condition of the default run."""
    return design_ranking(_suite())


def save_suite_extract(results_json: str | Path = "out/bench/results.json") -> Path:
    """Write :func:`suite_extract` of a run's results.json into ``results/``."""
    return write_text(RESULTS / SUITE_EXTRACT, json.dumps(suite_extract(today_keys(read_json(Path(results_json)))),
                                                          indent=1, sort_keys=True) + "\n")


def calibration_block() -> str:
    """The default wing against every published target (computed: the wing's own model)."""
    rows = compare_with_paper(NEWSOM)
    scored = [r for r in rows if r.met is not None]
    return "\n".join([f"{sum(r.met for r in scored)} of {len(scored)} calibration targets are met "
                       "(`flutter-bench describe --wing newsom`; rows without a tolerance are shown, not scored):",
                       "", *residual_table(rows)])


def cli_block() -> str:
    """Every command's options as its parser declares them (name, value, help with unit, range and
    default): the reference of ``docs/cli.md``, never written by hand."""
    import argparse

    from benchmarks.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    helps = {c.dest: c.help for c in sub._choices_actions}
    out = []
    for name, sp in sub.choices.items():
        out += [f"### `flutter-bench {name}`", "", f"{helps.get(name, '')}", ""]
        rows = []
        for a in sp._actions:
            if isinstance(a, argparse._HelpAction) or a.help == argparse.SUPPRESS:
                continue  # help, and the earlier option names that still parse (hidden from --help)
            flag = ", ".join(f"`{o}`" for o in a.option_strings) or f"`{a.dest}`"
            value = ("" if a.nargs == 0 else " ".join(a.metavar) if isinstance(a.metavar, tuple)
                     else a.metavar or ("{" + ",".join(map(str, a.choices)) + "}" if a.choices else a.dest.upper()))
            text = " ".join(str(a.help or "").split()).replace("|", "\\|")
            rows.append((flag, f"`{value}`" if value else "", text))
        out += markdown.table(("option", "value", "meaning (unit, range, default)"), rows) if rows else ["(no options)"]
        out.append("")
    return "\n".join(out)


@dataclass(frozen=True)
class Block:
    render: Callable[[], str]
    #: the command (argv after the interpreter) that writes the block's result files
    command: tuple[str, ...]
    hours: bool = False  # the full form reruns it only with --all


BLOCKS: dict[str, Block] = {
    "suite-headline": Block(suite_headline, ("-m", "benchmarks.cli", "run", "--out", "out/bench"), hours=False),
    "suite-stability": Block(suite_stability, ()),
    "suite-ranking": Block(suite_ranking, ()),
    "ladder": Block(ladder_table, ("-m", "benchmarks.cli", "ladder", "--out", "results/ladder")),
    "verdict": Block(verdict_table, ("-m", "benchmarks.cli", "sweep", "--families", "ppo:partial", "--seeds", "3",
                                     "--timesteps", "ppo=6000000", "--out", "results/verdict"), hours=True),
    "verdict-shipped": Block(shipped_table, ("-m", "benchmarks.cli", "sweep", "--policies",
                                             "ppo-partial,ppo-partial-design,ppo-full,sac-partial,rppo-sensors,"
                                             "td3-partial,ppo-partial-searched,rppo-partial",
                                             "--out", "benchmarks/data/verdict-shipped")),
    "split-v4": Block(split_v4_block, ("-m", "benchmarks.cli", "split-design", "--out",
                                       "results/split-design")),
    "verdict-v4": Block(lambda: verdict_table("verdict-shipped-v4/aggregate.json"),
                        ("-m", "benchmarks.cli", "sweep", "--policies",
                         "ppo-partial,ppo-partial-design,ppo-full,sac-partial,rppo-sensors,ppo-partial-h4,"
                         "residual-lqg-gust,td3-partial,ppo-partial-searched,rppo-partial", "--split",
                         "benchmarks/test_split_v4.json", "--out", "results/verdict-shipped-v4")),
    "stability": Block(stability_block, ("-m", "benchmarks.cli", "stability", "--out", "results/stability")),
    "tasks": Block(tasks_block, ("-m", "benchmarks.cli", "tasks", "--learned", "FlutterSection-v0=ppo-section",
                                 "--learned", "FlutterGoland-v0=ppo-goland", "--learned",
                                 "FlutterSection-v1=ppo-section", "--learned", "FlutterGoland-v1=ppo-goland-v1",
                                 "--out", "results/tasks")),
    "tasks-60s": Block(lambda: tasks_block("tasks-60s"),
                       ("-m", "benchmarks.cli", "tasks", "--tasks", "FlutterSection-v0,FlutterGoland-v0", "--duration",
                        "60", "--episodes", "200", "--learned", "FlutterSection-v0=ppo-section", "--learned",
                        "FlutterGoland-v0=ppo-goland", "--out", "results/tasks-60s")),
    "reference": Block(reference_block, ()),
    "calibration": Block(calibration_block, ()),
    "cli-options": Block(cli_block, ()),
    "contest": Block(contest_block, ("-m", "benchmarks.cli", "compare", "--contest", "--evaluations",
                                     "results/verdict-shipped-v4", "--ladder", "results/ladder/ladder.json", "--out",
                                     "results/contest")),
    "memory-study": Block(memory_block, ("-m", "benchmarks.cli", "compare", "--pair", "ppo-partial-h4", "ppo-partial",
                                         "--pair", "residual-lqg-gust", "lqg-gust", "--pair", "rppo-partial",
                                         "ppo-partial", "--evaluations",
                                         "results/verdict-shipped-v4", "--ladder",
                                         "results/ladder/ladder.json", "--out",
                                         "results/memory-study")),
}


def render_page(text: str) -> tuple[str, list[str]]:
    """The page with every block re-rendered, and the names of the blocks that changed."""
    changed = []

    def sub(m: re.Match) -> str:
        name = m.group("name")
        if name not in BLOCKS:
            raise FlutterInputError(f"reproduce: unknown block {name!r}; known: {', '.join(BLOCKS)}")
        body = BLOCKS[name].render().rstrip("\n") + "\n"
        if body != m.group("body"):
            changed.append(name)
        return m.group(1) + body + m.group(4)

    begun = re.findall(r"<!-- begin: ([a-z0-9-]+) -->", text)
    ended = set(re.findall(r"<!-- end: ([a-z0-9-]+) -->", text))
    open_ = [n for n in begun if n not in ended]
    if open_ or len(begun) != len(set(begun)):
        bad = open_ or sorted({n for n in begun if begun.count(n) > 1})
        raise FlutterInputError(f"reproduce: block {bad[0]!r} is {'not terminated' if open_ else 'opened twice'} "
                                f"(want <!-- begin: NAME --> ... <!-- end: NAME --> once each)")
    return MARK.sub(sub, text), changed


def reproduce(quick: bool = True, check: bool = False, everything: bool = False, pages=PAGES) -> dict:
    """Rerun the commands (unless ``quick``; the hours-long ones only with ``everything``), then
    render every page; ``check``: write nothing, report the stale blocks."""
    if not (ROOT / "pyproject.toml").is_file() or not (ROOT / "README.md").is_file():
        raise FlutterInputError(f"reproduce rewrites the pages of a checkout (README.md, docs/); {ROOT} is not one "
                                "(an installed package): run it from a clone, after pip install -e .")
    if check and not quick:
        raise FlutterInputError("reproduce: --check writes nothing and runs no study, so it needs --quick (it "
                                "compares the pages with the shipped result files); drop --check to rerun")
    for rel in pages:  # the pages are rewritten in place: each must be a file of the checkout, not a link out
        p = ROOT / rel
        if any(q.is_symlink() for q in (p, *p.parents) if q == ROOT or ROOT in q.parents):
            raise FlutterInputError(f"reproduce: {p} is or lies under a symbolic link: refused (a page is rewritten "
                                    "in place, inside the checkout only)")
    ran = []
    if not quick:
        for b in BLOCKS.values():
            if b.command and (everything or not b.hours):
                subprocess.run([sys.executable, *b.command], cwd=ROOT, check=True)
                ran.append("python " + shlex.join(b.command))
        save_suite_extract(ROOT / "out" / "bench" / "results.json")
    stale = {}
    for rel in pages:
        p = ROOT / rel
        new, changed = render_page(p.read_text())
        if changed:
            stale[rel] = changed
            if not check:
                write_text(p, new)
    return {"ran": ran, "stale" if check else "rewritten": stale}


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--quick", action="store_true", help="render from the shipped result files only (seconds)")
    ap.add_argument("--all", action="store_true", help="also rerun the hours-long commands (the verdict's training)")
    ap.add_argument("--check", action="store_true", help="with --quick: write nothing; exit 1 naming every stale block")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.studies.reproduce", description=__doc__.splitlines()[0])
    add_arguments(ap)
    args = ap.parse_args(argv)
    res = reproduce(args.quick, args.check, args.all)
    print(json.dumps(res, indent=1))
    return 1 if args.check and res["stale"] else 0


if __name__ == "__main__":
    sys.exit(main())
