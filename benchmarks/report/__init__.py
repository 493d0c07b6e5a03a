"""Every report in one package, each a function of the data its command wrote (a ``results.json``,
``ladder.json``, ``stability.json``, ``tasks.json`` or a sweep's ``aggregate.json``), never of the
command itself: number formatting (:mod:`~benchmarks.report.format`), the suite's report and
figures (:mod:`~benchmarks.report.suite`, :mod:`~benchmarks.report.figures`), the ladder's
(:mod:`~benchmarks.report.ladder`), the stability study's (:mod:`~benchmarks.report.stability`),
the tasks' (:mod:`~benchmarks.report.task_scores`), the verdict's, a sweep's and a submission card's
(:mod:`~benchmarks.report.verdict`) and the paper's study (:mod:`~benchmarks.report.paper`).
Tables go through :func:`flutter_env.records.markdown.table`."""
