"""Where suite tasks run: the seam a cluster backend plugs into.

An executor has ``map(fn, items)``, yielding ``(item, result)`` pairs as each finishes (in any
order); the suite writes each result to disk as it arrives.  :class:`SerialExecutor` runs
in this process, :class:`ProcessExecutor` in a local pool of spawned processes (the
default with more than one job).  Each worker sets torch to one thread, once, in its
initializer (several single-threaded workers beat one multi-threaded one on these small
networks, and the counts stay deterministic).
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Callable, Iterable, Iterator


def init_worker() -> None:
    """Per-process set-up of a suite worker."""
    import torch

    torch.set_num_threads(1)


class SerialExecutor:
    """Run every task here, in order."""

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        import torch

        old = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            for it in items:
                yield it, fn(it)
        finally:
            torch.set_num_threads(old)


class ProcessExecutor:
    """Run tasks in ``jobs`` spawned local processes."""

    def __init__(self, jobs: int):
        self.jobs = int(jobs)

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        import multiprocessing as mp

        with ProcessPoolExecutor(max_workers=self.jobs, mp_context=mp.get_context("spawn"),
                                 initializer=init_worker) as ex:
            futs = {ex.submit(fn, it): it for it in items}
            for f in as_completed(futs):
                yield futs[f], f.result()


def local_executor(jobs: int):
    """The default executor for ``jobs`` local processes."""
    return SerialExecutor() if jobs <= 1 else ProcessExecutor(jobs)
