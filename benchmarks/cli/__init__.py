"""The command line, ``flutter-bench``: the parsers and the entry point (:mod:`parsers`), each
command's body (:mod:`commands`), the checked option types the studies' configurations share
(:mod:`args`).  Importing the package loads none of them, so a study may use :mod:`args`
without a cycle through the commands."""


def main(argv=None) -> int:
    """``flutter-bench``'s entry point (:func:`benchmarks.cli.parsers.main`)."""
    from benchmarks.cli.parsers import main as run

    return run(argv)


def build_parser():
    """The ``flutter-bench`` parser (:func:`benchmarks.cli.parsers.build_parser`)."""
    from benchmarks.cli.parsers import build_parser as build

    return build()
