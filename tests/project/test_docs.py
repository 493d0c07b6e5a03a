"""The README and docs: the snippet a newcomer runs first works, and every generated table is
what its result files render."""

import re
from pathlib import Path

import numpy as np
import pytest

from benchmarks.studies.reproduce import PAGES, reproduce

ROOT = Path(__file__).resolve().parents[2]


def test_readme_snippet_runs():
    # Reference: the README's "Use it" snippet, executed as written
    text = (ROOT / "README.md").read_text()
    code = re.search(r"## Use it\n\n```python\n(.*?)```", text, re.S).group(1)
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)
    assert scope["action"].shape == (1,) and np.all(np.abs(scope["action"]) <= 1)


def test_readme_is_short_and_names_both_commands():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    assert "flutter-bench run" in text and "python -m pytest -q" in text


def test_generated_tables_are_current():
    # Reference: the shipped result files (flutter-bench reproduce --quick --check)
    res = reproduce(quick=True, check=True)
    assert res["stale"] == {}, f"stale generated blocks (run flutter-bench reproduce --quick): {res['stale']}"
    for rel in PAGES:
        assert (ROOT / rel).is_file()


def test_reproduce_refuses_what_it_cannot_do_safely(tmp_path, monkeypatch):
    # Reference: the command's contract (module docstring): --check writes nothing and runs no
    # study; a page is rewritten in place inside the checkout; every block is terminated
    import benchmarks.studies.reproduce as rep
    from benchmarks.studies.reproduce import render_page
    from flutter_env._validate import FlutterInputError

    with pytest.raises(FlutterInputError, match="--check .* needs --quick"):
        reproduce(quick=False, check=True)
    with pytest.raises(FlutterInputError, match="block 'ladder' is not terminated"):
        render_page("text\n<!-- begin: ladder -->\n| old |\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "results.md").write_text("no blocks\n")
    root = tmp_path / "checkout"
    root.mkdir()
    (root / "pyproject.toml").write_text("")  # a checkout: its project file and README
    (root / "README.md").write_text("")
    (root / "docs").symlink_to(elsewhere)
    monkeypatch.setattr(rep, "ROOT", root)
    with pytest.raises(FlutterInputError, match="under a symbolic link: refused"):
        reproduce(quick=True, pages=("docs/results.md",))
    assert (elsewhere / "results.md").read_text() == "no blocks\n"
