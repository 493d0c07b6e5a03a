"""The house: layers, the import graph, file sizes, one pass, one record, data outside the code."""

import argparse
import ast
import inspect
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from agents.controllers.linear import design_law
from flutter_env.envs.core import FlutterCore
from flutter_env.evaluation.distributions import Choice
from flutter_env.wings import NEWSOM

ROOT = Path(__file__).resolve().parents[2]


def _imports(path: Path) -> list[tuple[str, list[str]]]:
    """(module, imported names) of every import in a file, function-local ones included."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.module, [a.name for a in node.names]))
    return out


@pytest.mark.parametrize("package, forbidden", [("flutter_env", ("agents", "benchmarks")), ("agents", ("benchmarks",))])
def test_layers_point_down(package, forbidden):
    # Reference: the layer order flutter_env < agents < benchmarks (DEVELOPERS' guide);
    # every import, function-local ones included
    bad = []
    for f in sorted((ROOT / package).rglob("*.py")):
        for mod, _ in _imports(f):
            if mod.split(".")[0] in forbidden:
                bad.append(f"{f.relative_to(ROOT)} imports {mod}")
    assert not bad, bad


def test_no_private_names_imported_across_packages():
    bad = []
    for pkg in ("flutter_env", "agents", "benchmarks", "scripts"):
        for f in sorted((ROOT / pkg).rglob("*.py")):
            for mod, names_ in _imports(f):
                top = mod.split(".")[0]
                if top in ("flutter_env", "agents", "benchmarks") and top != pkg:
                    bad += [f"{f.relative_to(ROOT)}: {mod}.{n}" for n in names_ if n.startswith("_")]
    assert not bad, bad


def test_module_names_are_unique_across_packages():
    seen: dict[str, str] = {}
    dup = []
    for pkg in ("flutter_env", "agents", "benchmarks"):
        for f in (ROOT / pkg).rglob("*.py"):
            if f.name == "__init__.py":
                continue
            if f.stem in seen and seen[f.stem] != pkg:
                dup.append(f"{f.relative_to(ROOT)} and a module of {seen[f.stem]}")
            seen.setdefault(f.stem, pkg)
    assert not dup, dup


# -- the import graph ---------------------------------------------------------------------------

#: the only function-local imports of the project's own modules, each with the cycle it breaks
LOCAL_IMPORTS = {
    "agents/controllers/registry.py": "plug-ins: a law's module (torch, OSQP, SLICOT) loads when the law is made",
    "flutter_env/config.py": "flutter_env.wings imports flutter_env.config (the wings' argument checks)",
    "benchmarks/cli/__init__.py": "the entry point loads the commands when called: the studies' configs import "
                                  "benchmarks.cli.args, and the commands import the studies",
    "benchmarks/studies/reproduce.py": "benchmarks.cli's commands run reproduce; its cli-options block reads "
                                       "cli's parser",
}


def _project_imports(path: Path, local: bool) -> set[str]:
    """Project modules imported by a file: at module level (``local`` False) or in functions."""
    tree = ast.parse(path.read_text())
    funcs = [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]
    inner = {id(s) for f in funcs for s in ast.walk(f)}
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 and \
                node.module.split(".")[0] in ("flutter_env", "agents", "benchmarks") and (id(node) in inner) == local:
            out.add(node.module)
    return out


def test_function_local_imports_only_where_a_cycle_forces_one():
    # Reference: the listed cycles (LOCAL_IMPORTS); every other import is at module level, so the
    # import graph is the one the reader sees
    bad = []
    for pkg in ("flutter_env", "agents", "benchmarks"):
        for f in sorted((ROOT / pkg).rglob("*.py")):
            rel = str(f.relative_to(ROOT))
            if _project_imports(f, local=True) and rel not in LOCAL_IMPORTS:
                bad.append(rel)
    assert not bad, f"function-local imports of project modules in {bad}; hoist them or list the cycle"


def test_no_circle_between_suite_and_report_or_learned_and_learners():
    # Reference: the module-level import graph, closed transitively
    graph: dict[str, set[str]] = {}
    for pkg in ("flutter_env", "agents", "benchmarks"):
        for f in (ROOT / pkg).rglob("*.py"):
            mod = ".".join(f.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
            graph[mod] = _project_imports(f, local=False) | _project_imports(f, local=True)

    def reach(a: str) -> set[str]:
        seen, todo = set(), [a]
        while todo:
            for b in graph.get(todo.pop(), ()):
                if b not in seen:
                    seen.add(b)
                    todo.append(b)
        return seen

    assert "benchmarks.studies.suite" not in reach("benchmarks.report.suite")
    learners = [m for m in graph if m.startswith("agents.learners")]
    assert not any(m in reach("agents.controllers.learned") for m in learners if m != "agents.learners.algorithms")


#: the functions over 60 lines that are left (docs/decisions.md, "What the upper floors' redesign left")
LONG_FUNCTIONS: set[str] = set()  # none left; a function that must stay longer is listed here with why


def test_no_file_over_400_lines_and_no_new_long_function():
    # Reference: the upper floors' figures (no function over 60 lines, no file over 400) with
    # the long functions still left listed
    big, long = [], []
    for pkg in ("flutter_env", "agents", "benchmarks"):
        for f in sorted((ROOT / pkg).rglob("*.py")):
            text = f.read_text()
            rel = str(f.relative_to(ROOT))
            if len(text.splitlines()) > 400:
                big.append(rel)
            for node in ast.walk(ast.parse(text)):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and \
                        node.end_lineno - node.lineno + 1 > 60 and f"{rel}:{node.name}" not in LONG_FUNCTIONS:
                    long.append(f"{rel}:{node.name}")
    assert not big and not long, (big, long)


def test_reports_read_data_not_the_commands_that_made_it():
    # Reference: the layout (benchmarks/report/ holds every report; a report is a function of the
    # data its command wrote); the paper's study is the one report that computes its own numbers
    # (``flutter-bench paper`` is a report of the model, with no data file between)
    allowed = {"benchmarks.measure.statistics"}
    bad = []
    for f in sorted((ROOT / "benchmarks" / "report").glob("*.py")):
        for mod, _ in _imports(f):
            if mod.startswith("benchmarks.") and not mod.startswith("benchmarks.report") and mod not in allowed \
                    and not (f.name == "paper.py" and mod == "benchmarks.measure.evaluate"):
                bad.append(f"{f.name} imports {mod}")
    assert not bad, bad


def test_tables_are_rendered_by_the_one_helper():
    # Reference: GitHub's pipe-table syntax (header, rule, one line per row) written by hand;
    # no module outside flutter_env.records.markdown writes a table's rule itself
    import re

    from flutter_env.records import markdown

    assert markdown.table(("a", "b"), [(1, "x"), ("", 2.5)]) == ["| a | b |", "|---|---|", "| 1 | x |", "|  | 2.5 |"]
    with pytest.raises(ValueError, match="row 1 has 1 cells, expected 2"):
        markdown.table(("a", "b"), [(1, 2), (3,)])
    bad = [f"{f.relative_to(ROOT)}:{i + 1}" for pkg in ("flutter_env", "agents", "benchmarks")
           for f in sorted((ROOT / pkg).rglob("*.py")) if f.name != "markdown.py"
           for i, line in enumerate(f.read_text().splitlines()) if re.search(r"[\"']\|-{3}", line)]
    assert not bad, bad


def test_classical_laws_bind_through_the_law_view():
    # Reference: flutter_env.envs.view (one frozen object a law reads); no law module reaches
    # for an environment's core
    import re

    bad = [f"{f.name}:{i + 1}" for f in sorted((ROOT / "agents" / "controllers").glob("*.py"))
           for i, line in enumerate(f.read_text().splitlines())
           if re.search(r'\.core\b|"core"', line) and not line.startswith("from ")]
    assert not bad, bad
    from flutter_env.envs.view import law_view

    env = gym.make("FlutterSuppression-v0")
    v = law_view(env)
    assert law_view(v) is v and v.obs_dim == 12 and v.layout[:5] == (None,) * 5
    law = design_law("lqr-partial", NEWSOM.model(0.9))
    venv = gym.make_vec("FlutterSuppression-v0", num_envs=2, vectorization_mode="vector_entry_point")
    np.testing.assert_array_equal(law.for_env(env).predict(np.ones(12, np.float32))[0],
                                  law.for_env(venv).predict(np.ones(12, np.float32))[0])


def test_train_and_run_options_are_generated_from_their_dataclasses():
    # Reference: the dataclass itself (one place for each option's help, unit, range, default)
    import dataclasses

    from agents.learners.run_config import TrainConfig
    from benchmarks.cli import build_parser
    from benchmarks.studies.grid import Grid

    parsers = build_parser()._subparsers._group_actions[0].choices
    for command, cls in (("train", TrainConfig), ("run", Grid)):
        dests = {a.dest: a for a in parsers[command]._actions if a.help != argparse.SUPPRESS}  # not the old names
        for f in dataclasses.fields(cls):
            if not f.metadata or f.metadata.get("cli") is False:
                continue
            a = dests[f.name]
            assert f.metadata["help"] in a.help, (command, f.name)
            assert a.default == (f.default if cls is TrainConfig else None), (command, f.name)  # run: --quick's too


@pytest.mark.parametrize("kwargs", [{}, {"observation": "sensors", "sensor_noise": (0.0, 0.05)},
                                    {"loop_gain": (0.8, 1.2), "loop_delay": [0, 1]}])
def test_the_cores_per_copy_state_is_one_record(kwargs):
    # Reference: the core's own attributes — no array whose first axis is the copies and no
    # per-copy list lies outside its CopyState record, and every field of the record has the
    # copies on its first axis (what select, extend and bytes_per_copy walk); 13 copies, a count
    # no other axis has.  select and extend keep every field.
    import numpy as np

    from flutter_env.envs.copy_state import CopyState
    from flutter_env.envs.core import FlutterCore

    core = FlutterCore(13, **kwargs)
    stray = {k for k, v in vars(core).items() if (isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == 13)
             or (isinstance(v, list) and len(v) == 13)}
    assert stray == set()
    rec = core.per_copy
    assert all(getattr(rec, k).shape[0] == 13 for k in CopyState.array_names())
    assert all(len(getattr(rec, k)) == 13 for k in CopyState.list_names())
    kept = rec.select(np.array([4, 2]))
    assert kept.n == 2 and all(getattr(kept, k).shape[0] == 2 for k in CopyState.array_names())
    np.testing.assert_array_equal(kept.WT[1], rec.WT[2])
    both = kept.extend(rec)
    assert both.n == 15 and all(len(getattr(both, k)) == 15 for k in CopyState.array_names() + CopyState.list_names())
    assert core.bytes_per_copy() == sum(getattr(rec, k).nbytes // 13 for k in CopyState.array_names())


def test_the_core_is_composed_of_parts_that_hold_no_core():
    # Reference: the core's design (docs/decisions.md, "The core's parts as composition"): the
    # core inherits from nothing, and each of its parts (per-copy record, condition cache,
    # product layout, readout) is a plain object that holds no reference back to a core, so a
    # part reads only what it was given
    core = FlutterCore(3, observation="sensors", sensor_noise=(0.0, 0.05))
    assert FlutterCore.__bases__ == (object,)
    parts = [core.per_copy, core.conditions, core.products, core.readout]
    held = [type(v).__name__ for p in parts for v in vars(p).values() if isinstance(v, FlutterCore)]
    assert held == []
    # and each part's class reads only the attributes it defines (its fields, what its methods
    # assign, its own methods and properties): the AST of every ``self.X`` read
    for part in parts:
        cls = type(part)
        tree = ast.parse(inspect.getsource(cls))
        own = set(getattr(cls, "__dataclass_fields__", {})) | set(vars(cls))
        own |= {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute) and isinstance(n.ctx, ast.Store)
                and isinstance(n.value, ast.Name) and n.value.id == "self"}
        read = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name)
                and n.value.id == "self"}
        assert read - own == set(), (cls.__name__, read - own)


def test_the_shipped_results_live_outside_the_code_packages():
    # Reference: pyproject.toml's package-data (the runtime data a command reads from an installed
    # package, declared); every other file of the three packages is code, and the studies' results
    # are in the checkout's results/ folder, which no package holds
    import fnmatch

    import tomllib

    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    stray = []
    for pkg in ("flutter_env", "agents", "benchmarks"):
        for f in (ROOT / pkg).rglob("*"):
            if not f.is_file() or f.suffix in (".py", ".pyc") or "__pycache__" in f.parts:
                continue
            rel = f.relative_to(ROOT / pkg).as_posix()
            if not any(fnmatch.fnmatch(rel, g) for g in declared.get(pkg, ())):
                stray.append(f"{pkg}/{rel}")
    assert not stray, stray[:10]
    assert (ROOT / "results" / "ladder" / "ladder.json").is_file()


def test_the_core_is_built_in_one_pass_visiting_each_module_once():
    # Reference: the build's order (flutter_env/envs/build.py's docstring): the calls made
    # directly by build_parts, by the library module they enter, never return to a module
    # already left; the core reads its parts from the one record (no second build)
    import sys

    from flutter_env.config import env_config
    from flutter_env.envs import build

    own = [build.build_parts.__code__]  # its frame and those of its comprehensions
    own += [c for c in own[0].co_consts if hasattr(c, "co_code")]
    for kwargs in ({}, {"observation": "sensors", "mach": Choice((0.7, 0.9))}, {"obs_scale": "unit"}):
        cfg = env_config(None, **kwargs)
        visits: list[str] = []

        def profile(frame, event, arg, visits=visits):
            if event == "call" and frame.f_back is not None and any(frame.f_back.f_code is c for c in own):
                module = frame.f_globals.get("__name__", "")
                if module.startswith("flutter_env") and module != "flutter_env.envs.build" and \
                        (not visits or visits[-1] != module):
                    visits.append(module)

        sys.setprofile(profile)
        try:
            build.build_parts(cfg)
        finally:
            sys.setprofile(None)
        assert len(visits) == len(set(visits)) >= 3, (kwargs, visits)
    calls = []
    real = build.build_parts
    try:
        build.build_parts = lambda cfg: calls.append(cfg) or real(cfg)
        import flutter_env.envs.core as core

        core.build_parts, saved = build.build_parts, core.build_parts
        FlutterCore(2)
    finally:
        build.build_parts = real
        core.build_parts = saved
    assert len(calls) == 1
