"""Reports: number formatting (:mod:`~benchmarks.report.format`) and the suite's figures
(:mod:`~benchmarks.report.figures`); the tables that read them live beside the commands that
make their data."""
