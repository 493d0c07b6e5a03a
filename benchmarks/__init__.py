"""The application layer, by room: ``cli`` (the command line, ``flutter-bench``), ``studies``
(each study's configuration, run and records), ``measure`` (the evaluation path, the statistics,
the test split), ``running`` (executors, cells, their memory budget), ``report`` (the records
rendered), ``timing`` (speed and memory scripts, never asserted in tests); the shipped data beside
them (``results/``, the test splits)."""

from pathlib import Path

#: the package's folder: its data (``results/``, ``test_split*.json``) lie here, installed or not
BENCHMARKS_DIR = Path(__file__).resolve().parent
