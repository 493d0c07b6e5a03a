"""How a core's step multiplies its copies' input rows by their transitions: one matrix for
all copies (one condition), one stacked product per stretch of consecutive runs of copies
that share a condition (the evaluation engine orders its copies so), else a batched product
over copies (:class:`Products`)."""

from __future__ import annotations

import numpy as np


def _ids(cond: list, rows=None) -> np.ndarray:
    items = cond if rows is None else [cond[int(i)] for i in rows]
    return np.fromiter((id(c) for c in items), dtype=np.int64, count=len(items))


class Products:
    """The product layout of a core's copies, rebuilt from their conditions when marked stale:
    ``uniform`` (one condition), else ``groups`` (first row, end row, run length) or None (a
    batched product)."""

    def __init__(self):
        self.stale = True
        self.uniform = False
        self.groups: list[tuple[int, int, int]] | None = None

    def refresh(self, cond: list) -> None:
        """The layout of the copies' installed conditions ``cond``."""
        n = len(cond)
        starts = np.flatnonzero(np.diff(_ids(cond))) + 1
        self.uniform = starts.size == 0
        bounds = np.concatenate([[0], starts, [n]])
        self.groups = None
        if not self.uniform and bounds.size - 1 <= max(1, n // 8):
            g: list[tuple[int, int, int]] = []
            for a, b in zip(bounds[:-1].tolist(), bounds[1:].tolist()):
                if g and g[-1][2] == b - a and g[-1][1] == a:
                    g[-1] = (g[-1][0], b, b - a)
                else:
                    g.append((a, b, b - a))
            self.groups = g
        self.stale = False

    def transition(self, v: np.ndarray, WT: np.ndarray, cond: list) -> np.ndarray:
        """Each row of ``v`` times its copy's ``WT``, by the fewest products the layout allows."""
        if self.stale:
            self.refresh(cond)
        if self.uniform:
            return v @ WT[0]
        if self.groups is None:
            return np.matmul(v[:, None, :], WT)[:, 0, :]
        n, k = v.shape[0], WT.shape[2]
        ze = np.empty((n, k))
        for a, b, r in self.groups:
            if b - a == r:
                np.matmul(v[a:b], WT[a], out=ze[a:b])
            else:  # (b - a) / r runs of r copies, each its own matrix
                np.matmul(v[a:b].reshape(-1, r, v.shape[1]), WT[a:b:r], out=ze[a:b].reshape(-1, r, k))
        return ze


def run_order(cond: list, keep: np.ndarray) -> np.ndarray:
    """``keep`` (rows) reordered so that runs of one condition of equal length lie side by side
    (each run's rows in their order): what a core should keep for the step's fewest products."""
    keep = np.asarray(keep, dtype=np.int64)
    _, first, inv, size = np.unique(_ids(cond, keep), return_index=True, return_inverse=True, return_counts=True)
    # runs by (length, first appearance); rows within a run keep their order (stable sort)
    order = np.lexsort((first[inv], size[inv]))
    return keep[order]


__all__ = ["Products", "run_order"]
