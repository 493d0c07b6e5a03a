"""The application layer, by room: ``cli`` (the command line, ``flutter-bench``), ``studies``
(each study's configuration, run and records), ``measure`` (the evaluation path, the statistics,
the test split), ``running`` (executors, cells, their memory budget), ``report`` (the records
rendered), ``timing`` (speed and memory scripts, never asserted in tests), ``data`` (what a
command reads from an installed package: the shipped verdict's evaluations; the test splits lie
beside the rooms).  The studies' shipped results are not code: they live in the checkout's
``results/`` folder, outside every package."""

from pathlib import Path

#: the package's folder: its runtime data (``data/``, ``test_split*.json``) lie here, installed or not
BENCHMARKS_DIR = Path(__file__).resolve().parent
#: the runtime data a command reads from the package (declared package data)
DATA_DIR = BENCHMARKS_DIR / "data"
#: the checkout's root (a folder with pyproject.toml and README.md; in an installed package, none)
CHECKOUT = BENCHMARKS_DIR.parent
#: the studies' shipped results, in the checkout (``flutter-bench reproduce`` renders the pages from them)
RESULTS_DIR = CHECKOUT / "results"
