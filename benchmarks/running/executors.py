"""Where suite tasks run: the seam a cluster backend plugs into.

An executor has ``map(fn, items)``, yielding ``(item, result, error)`` as each task finishes
(in any order): ``error`` is None, or the text of the exception the task raised — one
failing task never stops the others.  :class:`SerialExecutor` runs in this process,
:class:`ProcessExecutor` in a local pool of spawned processes (the default with more than
one job), :class:`RayExecutor` as Ray tasks on a cluster (``--backend ray``, the ``ray``
extra).

Every task runs torch and the BLAS under numpy on one thread
(:func:`agents.learners.threads.single_threaded`), whatever the backend: several
single-threaded workers beat one multi-threaded one on these small problems, and a result does
not depend on where it was computed.  Workers ignore Ctrl-C (the parent
handles it and terminates the pool at once) and, on Linux, are sent SIGTERM when their
parent dies, so that no worker outlives a killed run.
"""

from __future__ import annotations

import sys
import traceback
from typing import Any, Callable, Iterable, Iterator

from agents.learners.threads import single_threaded
from flutter_env._validate import FlutterInputError


def _blas_single_thread():
    """Limit the BLAS and OpenMP pools of this process to one thread (returns the limiter:
    a context manager that restores them)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1)


def init_worker() -> None:
    """Per-process set-up of a suite worker (module docstring)."""
    import signal

    import torch

    torch.set_num_threads(1)
    _blas_single_thread()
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
        guarded = Guarded(fn)
        with single_threaded():
            for it in items:
                yield guarded(it)


def _kill_pool(pool) -> None:
    """Kill a pool's workers at once.  ``Pool.terminate`` first takes the task queue's read lock,
    which a worker idle on the queue holds until it gets a task, so with one task still running
    elsewhere it waits for that task to end; killing the workers and dropping the pool's exit
    finaliser (which would take the same lock) returns at once."""
    from multiprocessing import pool as mp_pool

    # first stop the pool's threads: its worker handler would start a new worker for each killed one
    for name in ("_worker_handler", "_task_handler", "_result_handler"):
        thread = getattr(pool, name, None)
        if thread is not None:
            thread._state = mp_pool.TERMINATE
    handler = getattr(pool, "_worker_handler", None)
    if handler is not None:
        notifier = getattr(pool, "_change_notifier", None)
        if notifier is not None:
            notifier.put(None)  # wake it: it sees the state and ends
        handler.join(2)
    workers = list(getattr(pool, "_pool", []))
    for p in workers:
        if p.exitcode is None:
            p.kill()
    for p in workers:
        p.join(5)
    finaliser = getattr(pool, "_terminate", None)
    if finaliser is not None and hasattr(finaliser, "cancel"):
        finaliser.cancel()
    pool._state = mp_pool.TERMINATE


class _Indexed:
    """(index, guarded result) of an (index, item) pair: the driver knows which tasks are done."""

    def __init__(self, guarded: Guarded):
        self.guarded = guarded

    def __call__(self, pair):
        i, item = pair
        return i, self.guarded(item)


#: times the pool is rebuilt after a worker dies mid-task before the unfinished tasks fail
WORKER_RESTARTS = 2


def _lost_worker(pool, known: set[int]) -> int | None:
    """The pid of a worker that has gone (its task lost: workers never exit on their own), else None."""
    alive = {p.pid for p in getattr(pool, "_pool", [])}
    gone = known - alive
    known |= alive
    return min(gone) if gone else None


class ProcessExecutor:
    """Run tasks in ``jobs`` spawned local processes.  A worker that dies mid-task (killed, out of
    memory) loses its task: the pool is rebuilt and the unfinished tasks run again (up to
    :data:`WORKER_RESTARTS` times), then each is reported as failed — never a hang."""

    def __init__(self, jobs: int):
        self.jobs = int(jobs)

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any, str | None]]:
        import multiprocessing as mp

        items = list(items)
        pending = set(range(len(items)))
        restarts = 0
        while pending:
            pool = mp.get_context("spawn").Pool(self.jobs, initializer=init_worker)
            known = {p.pid for p in pool._pool}
            lost = None
            try:
                results = pool.imap_unordered(_Indexed(Guarded(fn)), [(i, items[i]) for i in sorted(pending)])
                while True:
                    # wait in short slices: a Ctrl-C delivered to another thread of this process
                    # (torch's, the pool's) only wakes the main thread when it next checks signals
                    try:
                        i, res = results.next(timeout=0.2)
                    except StopIteration:
                        break
                    except mp.TimeoutError:
                        lost = _lost_worker(pool, known)
                        if lost is not None:
                            break
                        continue
                    pending.discard(i)
                    yield res
            except BaseException:  # Ctrl-C, or the caller stopped early: stop the workers now
                _kill_pool(pool)
                raise
            if lost is None:
                pool.close()
                pool.join()
                return
            _kill_pool(pool)
            restarts += 1
            if restarts > WORKER_RESTARTS:
                for i in sorted(pending):
                    yield items[i], None, (f"WorkerLost: a worker process died {restarts} times while this task "
                                           "was unfinished (killed or out of memory)")
                return
            print(f"warning: worker {lost} died mid-task; rerunning the {len(pending)} unfinished task(s)",
                  file=sys.stderr, flush=True)


def _require_ray():
    try:
        import ray
    except ImportError:
        raise FlutterInputError("--backend ray needs Ray: pip install -e \".[ray]\" (the 'ray' extra)") from None
    return ray


def _ray_task(guarded: Guarded, item: Any) -> tuple[Any, Any, str | None]:
    import torch

    torch.set_num_threads(1)
    with _blas_single_thread():
        return guarded(item)


class RayExecutor:
    """Run tasks as Ray tasks (one CPU each) on the cluster at ``address`` (or ``RAY_ADDRESS``,
    else a local Ray of ``num_cpus``).  Results come back to the driver, which writes every
    cell into the same ``--out`` layout as the local backend, so no shared folder is needed and
    nothing is written partially by a worker.  A worker killed mid-task is retried
    (``max_retries``) by Ray; a task that raises is reported like a local one."""

    def __init__(self, address: str | None = None, num_cpus: int | None = None, max_retries: int = 3):
        self.address = address
        self.num_cpus = num_cpus
        self.max_retries = int(max_retries)

    def _init(self):
        import os

        ray = _require_ray()
        if not ray.is_initialized():
            address = self.address or os.environ.get("RAY_ADDRESS")
            kw = {"address": address} if address else {"num_cpus": self.num_cpus}
            ray.init(include_dashboard=False, log_to_driver=False, ignore_reinit_error=True, **kw)
        return ray

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any, str | None]]:
        items = list(items)
        if not items:
            return
        ray = self._init()
        remote = ray.remote(num_cpus=1, max_retries=self.max_retries, retry_exceptions=False)(_ray_task)
        guarded = ray.put(Guarded(fn))
        refs = {remote.remote(guarded, it): it for it in items}
        pending = list(refs)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for r in done:
                    try:
                        yield ray.get(r)
                    except Exception as exc:  # noqa: BLE001 - a task lost beyond its retries
                        yield refs[r], None, f"{type(exc).__name__}: {exc}"
        finally:
            for r in pending:
                ray.cancel(r, force=True)


def local_executor(jobs: int):
    """The default executor for ``jobs`` local processes."""
    return SerialExecutor() if jobs <= 1 else ProcessExecutor(jobs)
