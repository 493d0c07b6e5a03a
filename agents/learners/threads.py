"""How many threads a computation's torch and BLAS pools run on: one per task of a sweep, a
suite or a search, and the same one in a standalone training, so that a result depends neither on
the machine's core count nor on which executor ran it (a BLAS on two threads rounds some
ill-conditioned eigenvalue problems differently in the tenth digit; the torch pool sums a
minibatch's gradient in another order)."""

from __future__ import annotations

import contextlib


@contextlib.contextmanager
def compute_threads(n: int | None):
    """Run a block with torch and the BLAS under numpy on ``n`` threads each (None: unchanged),
    restored afterwards."""
    import torch
    from threadpoolctl import threadpool_limits

    if n is None:
        yield
        return
    old = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        with threadpool_limits(limits=int(n)):
            yield
    finally:
        torch.set_num_threads(old)


def single_threaded():
    """:func:`compute_threads` of one: a task's threading policy, whatever executor runs it."""
    return compute_threads(1)


__all__ = ["compute_threads", "single_threaded"]
