"""Reports: number formatting (:mod:`~benchmarks.report.format`), the suite's figures
(:mod:`~benchmarks.report.figures`), the suite's report (:mod:`~benchmarks.report.suite`) and
the paper's study (:mod:`~benchmarks.report.paper`); the other tables live beside the commands
that make their data (the ladder, the verdict, the tasks, the stability study)."""
