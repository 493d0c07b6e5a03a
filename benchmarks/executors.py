"""Where suite tasks run: the seam a cluster backend plugs into.

An executor has ``map(fn, items)``, yielding ``(item, result, error)`` as each task finishes
(in any order): ``error`` is None, or the text of the exception the task raised — one
failing task never stops the others.  :class:`SerialExecutor` runs in this process,
:class:`ProcessExecutor` in a local pool of spawned processes (the default with more than
one job).

Workers run torch on one thread (several single-threaded workers beat one multi-threaded one
on these small networks, and the counts stay deterministic), ignore Ctrl-C (the parent
handles it and terminates the pool at once) and, on Linux, are sent SIGTERM when their
parent dies, so that no worker outlives a killed run.
"""

from __future__ import annotations

import traceback
from typing import Any, Callable, Iterable, Iterator


def init_worker() -> None:
    """Per-process set-up of a suite worker (module docstring)."""
    import signal

    import torch

    torch.set_num_threads(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:  # Linux: PR_SET_PDEATHSIG = 1
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


class Guarded:
    """``fn`` returning (result, None), or (None, error text) where it raised."""

    def __init__(self, fn: Callable[[Any], Any]):
        self.fn = fn

    def __call__(self, item: Any) -> tuple[Any, Any, str | None]:
        try:
            return item, self.fn(item), None
        except Exception as exc:  # noqa: BLE001 - reported per task by the caller
            return item, None, f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=4)}"


class SerialExecutor:
    """Run every task here, in order."""

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any, str | None]]:
        import torch

        old = torch.get_num_threads()
        torch.set_num_threads(1)
        guarded = Guarded(fn)
        try:
            for it in items:
                yield guarded(it)
        finally:
            torch.set_num_threads(old)


class ProcessExecutor:
    """Run tasks in ``jobs`` spawned local processes."""

    def __init__(self, jobs: int):
        self.jobs = int(jobs)

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any, str | None]]:
        import multiprocessing as mp

        items = list(items)
        if not items:
            return
        pool = mp.get_context("spawn").Pool(self.jobs, initializer=init_worker)
        try:
            yield from pool.imap_unordered(Guarded(fn), items)
            pool.close()
        finally:
            pool.terminate()
            pool.join()


def local_executor(jobs: int):
    """The default executor for ``jobs`` local processes."""
    return SerialExecutor() if jobs <= 1 else ProcessExecutor(jobs)
