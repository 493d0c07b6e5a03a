"""The evaluation engine: every episode of a grid as one batch of the twin.

A *batch* is one law over a list of *cells* (q̄ ratio, gust intensity σ_w and, optionally,
the actuator's authority, lag, the sensors' noise and the Mach number), each cell
``episodes`` episodes of ``duration`` s.  Cells at several Mach numbers share one core where
it holds each Mach number's sizes, limits and scales, each row acting by the law of its Mach
number (:class:`flutter_env.evaluation.batch.RowLaws`; a network: one forward over every row).
Episode e of every cell is seeded ``seed + e`` (common random numbers: the same gust record
whatever the cell and whatever else shares the batch).  All episodes are copies of one
:class:`flutter_env.envs.core.FlutterCore`, ordered by cell so that the step takes one stacked
matrix product per stretch of cells of equal size (:meth:`FlutterCore.run_order`); the law acts
on all copies with one ``predict`` (linear laws and observers as matrix products with per-copy
states, learned laws as one network forward).  A copy whose episode ends (divergence, or a
non-finite action: a failure of the law, counted) is rested and dropped from the batch at
its next compaction (:mod:`flutter_env.evaluation.batch`).  A :class:`FollowUp` adds cells chosen from
the episodes of others (the survival curve's refinement from its coarse ladder) to the same
running batch: its copies are the same episodes as in a batch of their own.

Per episode e of cell j (:class:`Episodes`):

    survived   no divergence in the N = duration / dt steps
    steps      steps run before the failure (N where it survived)
    rms δ, δ̇   √(Σ_k x_k² / K) over the K steps before the end, per m/s of σ_w (deg, deg/s)

and a cell's summary (:class:`CellResult`, :data:`CELL_COLUMNS`): the survival rate, the
rms of the survivors' rms (with a normal 95 % interval over episodes), peaks, the share of
steps at a limit, the mean return.  The law is bound to the batch's nominal environment once
(``for_env``: an observer is designed once and frozen), whatever the cells' actuators.

Memory: a batch needs about :func:`bytes_per_copy` a copy; copies beyond ``memory_budget``
are run in successive sub-batches (cells kept whole where they fit).
"""

from __future__ import annotations

import resource
import sys
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from flutter_env._validate import FlutterInputError, check_count, check_positive
from flutter_env.config import UNLIMITED_STEPS, EnvConfig
from flutter_env.envs.core import FlutterCore
from flutter_env.evaluation.batch import Batch, bind_policy
from flutter_env.evaluation.distributions import Choice, Uniform
from flutter_env.evaluation.episodes import CELL_COLUMNS, Cell, CellResult, Episodes, summarise

DEFAULT_MEMORY_BUDGET = 2 * 1024**3  # bytes


@dataclass
class BatchStats:
    """What a batch cost: env steps taken, the largest sub-batch, its estimated memory and
    the process's peak resident memory (bytes); whether a follow-up's cells joined the running
    batch (True), ran after it (False) or there were none (None)."""

    env_steps: int = 0
    copies: int = 0
    largest_batch: int = 0
    memory_estimate_bytes: int = 0
    peak_rss_bytes: int = 0
    sub_batches: int = 0
    follow_up_joined: bool | None = None
    histories: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {k: v for k, v in asdict(self).items() if k != "histories"}


@dataclass(frozen=True)
class FollowUp:
    """Cells a batch adds once the cells ``after`` (indices into its cells) have all ended:
    ``cells(their Episodes)`` returns them (an empty list: none).  They join the running copies
    where they can (one sub-batch, the same gust group and actuator kind, a policy state that
    can grow), else run as a batch of their own after it: the same episodes either way."""

    after: tuple[int, ...]
    cells: Callable[[list[Episodes]], list[Cell]]


def bytes_per_copy(core: FlutterCore) -> int:
    """Bytes one copy of ``core`` holds in its per-copy arrays (the engine's accumulators and
    the observation add about 200)."""
    return core.bytes_per_copy() + 200


def check_cells(cells: Sequence[Cell], episodes: int, duration: float, dt: float) -> int:
    """Validate a batch before it starts; returns the steps per episode."""
    if not cells:
        raise FlutterInputError("a batch needs at least one cell")
    check_count("episodes", episodes)
    steps = int(round(check_positive("duration", duration, "s") / dt))
    if steps < 1:
        raise FlutterInputError(f"duration must be at least one step ({dt} s), got {duration}")
    for c in cells:
        if not isinstance(c, Cell):
            raise FlutterInputError(f"cells must be Cell objects, got {type(c).__name__}")
        if c.duration_s is not None and int(round(c.duration_s / dt)) < 1:
            raise FlutterInputError(f"duration_s must be at least one step ({dt} s), got {c.duration_s}")
    return steps


def run_batch(policy: Any, config: EnvConfig, cells: Sequence[Cell], episodes: int, duration: float,
              seed: int = 0, record: Sequence[int] = (), memory_budget: int = DEFAULT_MEMORY_BUDGET,
              progress: Callable[[int], None] | None = None, bound: bool = False,
              follow_up: FollowUp | None = None) -> tuple[list[Episodes], BatchStats]:
    """Run ``episodes`` episodes of ``duration`` s of every cell (module docstring) with
    ``policy`` on the environment ``config`` (its Mach number fixed: that of the cells that name
    none; the cells set q̄ ratio, σ_w, the actuator and their own Mach number).  ``policy``: one
    law for every Mach number, or a mapping Mach number → law (a law designed at each).
    ``record``: cell indices whose first episode's δ (rad), tip deflection (m) and w_g (m/s)
    are kept, step by step, in ``stats.histories[j]``.  ``progress(n)`` is called with the env
    steps of each step taken.  ``bound``: the policy is already bound to an environment of
    ``config`` (``for_env`` is not called again).  ``follow_up``: its cells' episodes follow the
    cells' in the list returned."""
    if not isinstance(config.mach, float):
        raise FlutterInputError("run_batch: the environment's Mach number must be fixed (cells name any other)")
    steps = check_cells(cells, episodes, duration, config.dt)
    seed = int(seed)
    if seed < 0:
        raise FlutterInputError(f"seed must be >= 0, got {seed}")
    if follow_up is not None and not all(0 <= j < len(cells) for j in follow_up.after):
        raise FlutterInputError(f"follow_up.after must index the {len(cells)} cells, got {follow_up.after}")
    check_positive("memory_budget", memory_budget, "bytes")
    stats = BatchStats()
    out: list[Episodes | None] = [None] * len(cells)
    plan = _plan(policy, bound, config, cells, episodes, memory_budget)
    # a follow-up joins a batch of one sub-batch, where the rows then running still fit the budget
    joined = follow_up if follow_up is not None and len(plan) == 1 else None
    extra: list[Episodes] = []
    later = None
    for part in plan:
        eps, hist, extra, later = _run_chunk(part, config.mach, [cells[j] for j in part.chunk], int(episodes), steps,
                                             seed, [part.chunk.index(j) for j in record if j in part.chunk],
                                             progress, stats, joined)
        for j, ep in zip(part.chunk, eps):
            out[j] = ep
        for k, h in hist.items():
            stats.histories[part.chunk[k]] = h
        stats.largest_batch = max(stats.largest_batch, part.copies)
        stats.memory_estimate_bytes = max(stats.memory_estimate_bytes, part.copies * part.per)
        stats.sub_batches += 1
    stats.copies = sum(p.copies for p in plan) + sum(e.failure.size for e in extra)
    if follow_up is not None and not extra:  # it did not join: run it after, as a batch of its own
        later = follow_up.cells([out[j] for j in follow_up.after]) if later is None else later
        stats.follow_up_joined = False if later else None
        if later:
            extra, st = run_batch(policy, config, later, episodes, duration, seed, memory_budget=memory_budget,
                                  progress=progress, bound=bound)
            stats.env_steps += st.env_steps
            stats.copies += st.copies
    stats.peak_rss_bytes = int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024
    return out + extra, stats


@dataclass(frozen=True, eq=False)
class _Part:
    """One sub-batch: its core's configuration, the cells (indices), copies, bytes a copy, the
    law (or a mapping Mach number → bound law) and its Mach numbers; ``cap``: the most rows the
    memory budget allows."""

    cfg: EnvConfig
    custom: bool
    chunk: list[int]
    copies: int
    per: int
    policy: Any
    bound: bool
    machs: tuple[float, ...]
    cap: int


def _mach_of(config: EnvConfig, c: Cell) -> float:
    return config.mach if c.mach is None else c.mach


def _plan(policy, bound: bool, config: EnvConfig, cells: Sequence[Cell], episodes: int, budget: int) -> list[_Part]:
    """The sub-batches: a σ_w of 0 has no gust-filter states (another state size), so its cells
    run as their own core; cells at several Mach numbers share one core where it holds each
    Mach number's sizes, limits and scales (:func:`_one_core`), else one core a Mach number."""
    plan = []
    for gidx in ([j for j, c in enumerate(cells) if (c.gust_intensity > 0) == g] for g in (True, False)):
        if not gidx:
            continue
        machs = sorted({_mach_of(config, cells[j]) for j in gidx})
        # each Mach number's own core (built once: compared with the merged one, and bound to)
        own = ({m: FlutterCore(1, _group_config(config, [cells[j] for j in gidx if _mach_of(config, cells[j]) == m],
                                                [m])) for m in machs}
               if len(machs) > 1 or isinstance(policy, Mapping) else {})
        split = len(machs) > 1 and not _one_core(_group_config(config, [cells[j] for j in gidx], machs), own)
        for idx, ms in ([([j for j in gidx if _mach_of(config, cells[j]) == m], [m]) for m in machs] if split
                        else [(gidx, machs)]):
            gcfg = _group_config(config, [cells[j] for j in idx], ms)
            law, is_bound = _laws(policy, bound, ms, own)
            custom = any(cells[j].custom_actuator for j in idx)
            per = bytes_per_copy(FlutterCore(1, gcfg, per_copy_actuators=custom))
            counts = {j: cells[j].episodes or int(episodes) for j in idx}
            cap = int(budget // per)
            plan += [_Part(gcfg, custom, chunk, sum(counts[j] for j in chunk), per, law, is_bound, tuple(ms), cap)
                     for chunk in _chunks(idx, counts, cap)]
    return plan


def _group_config(config: EnvConfig, group: list[Cell], machs: list[float]) -> EnvConfig:
    """The core configuration of cells at ``machs``: their q̄ range and largest σ_w."""
    gust = max(c.gust_intensity for c in group) if group[0].gust_intensity > 0 else 0.0
    return config.replace(mach=machs[0] if len(machs) == 1 else Choice(*machs), gust_intensity=gust,
                          qbar_ratio=_ratio_range([c.qbar_ratio for c in group]), max_steps=UNLIMITED_STEPS)


def _one_core(merged: EnvConfig, own: dict[float, FlutterCore]) -> bool:
    """Whether one core of ``merged`` (all the Mach numbers) holds each Mach number's ``own``:
    state and noise sizes, limits, command scale and observation scale (then every copy steps
    as in its own batch)."""

    def key(core: FlutterCore) -> tuple:
        scale = core.obs_map.scale
        return core.nz, core.nr, core._limits, core.command_scale, None if scale is None else tuple(scale)

    want = key(FlutterCore(1, merged))
    return all(key(core) == want for core in own.values())


def _laws(policy, bound: bool, machs: list[float], own: dict[float, FlutterCore]):
    """(the law of a sub-batch, whether bound): the policy itself at one Mach number or where it
    binds to no environment (a network: one forward over every row), else a mapping Mach number
    → law, each bound to its own Mach number's environment (``own``: their cores)."""
    table = isinstance(policy, Mapping)
    if table:
        missing = [m for m in machs if m not in policy]
        if missing:
            raise FlutterInputError(f"policy has no law at Mach {missing} (it has {sorted(policy)})")
    if not table and (len(machs) == 1 or not hasattr(policy, "for_env")):
        return policy, bound
    laws = {}
    for m in machs:
        law = policy[m] if table else policy
        laws[m] = law if bound else bind_policy(law, own[m])
    return laws, True


def _ratio_range(ratios: list[float]):
    lo, hi = min(ratios), max(ratios)
    return lo if lo == hi else Uniform(lo, hi)


def _chunks(idx: list[int], counts: dict[int, int], cap: int) -> list[list[int]]:
    """Cells in sub-batches of at most ``cap`` copies (a cell is never split: one larger than
    ``cap`` is a sub-batch of its own)."""
    out: list[list[int]] = [[]]
    size = 0
    for j in idx:
        if out[-1] and size + counts[j] > cap:
            out.append([])
            size = 0
        out[-1].append(j)
        size += counts[j]
    return out


class _OneTorchThread:
    """torch at one intra-op thread while a batch runs (where torch is loaded): a policy's small
    matrices gain nothing from threads and lose much to their contention with numpy's."""

    def __enter__(self):
        self.torch = sys.modules.get("torch")
        if self.torch is not None:
            self.before = self.torch.get_num_threads()
            self.torch.set_num_threads(1)
        return self

    def __exit__(self, *exc):
        if self.torch is not None:
            self.torch.set_num_threads(self.before)
        return False


def _run_chunk(part: _Part, mach: float, cells: list[Cell], episodes: int, n_steps: int, seed: int,
               record: list[int], progress, stats: BatchStats, follow_up: FollowUp | None):
    with _OneTorchThread():
        return _step_chunk(part, mach, cells, episodes, n_steps, seed, record, progress, stats, follow_up)


def _fits(part: _Part, loops: bool, cells: list[Cell], gust: bool, mach: float) -> bool:
    """Whether follow-up ``cells`` can join a running sub-batch: inside its q̄ range, Mach
    numbers and σ_w, in its gust group (σ_w > 0 or not), with no per-copy setting it was not
    built for."""
    q = part.cfg.qbar_ratio
    lo, hi = (q.low, q.high) if isinstance(q, Uniform) else (q, q)
    return all(lo <= c.qbar_ratio <= hi and (c.gust_intensity > 0) == gust
               and c.gust_intensity <= part.cfg.gust_intensity and (mach if c.mach is None else c.mach) in part.machs
               and (part.custom or not c.custom_actuator) and (loops or not c.custom_loop) for c in cells)


def _step_chunk(part: _Part, mach: float, cells: list[Cell], episodes: int, n_steps: int, seed: int,
                record: list[int], progress, stats: BatchStats, follow_up: FollowUp | None):
    """Step a sub-batch (:class:`flutter_env.evaluation.batch.Batch`) until every episode has ended, the
    follow-up's cells joining when the cells they follow have ended; returns the cells'
    Episodes, the recorded histories, the follow-up's Episodes and its cells that could not
    join (None: it was not asked or not yet chosen).  ``mach``: that of cells that name none."""
    loops = any(c.custom_loop for c in cells)
    b = Batch(part.policy, part.bound, part.cfg, part.custom, loops, cells, episodes, n_steps, seed, mach)
    hist = {k: b.watch.setdefault(int(b.first[k]), []) for k in record}
    pending, after = 0, np.zeros(b.first[-1], dtype=bool)
    if follow_up is not None:
        for j in follow_up.after:
            after[b.first[j]:b.first[j + 1]] = True
        pending = int(after.sum())
    joined_from, unjoined = None, None
    while not b.finished:
        running, ended = b.step(progress)
        stats.env_steps += running
        if pending and ended.size:
            pending -= int(after[ended[ended < after.size]].sum())
            if pending == 0:
                later = follow_up.cells([b.episodes_of(j) for j in follow_up.after])
                more = sum(c.episodes or episodes for c in later)
                if (later and _fits(part, loops, later, cells[0].gust_intensity > 0, mach) and not b.finished
                        and b.live.size + more <= part.cap):
                    joined_from = len(b.cells)
                    if not b.join(later):
                        joined_from, unjoined = None, later
                else:
                    unjoined = later
                stats.follow_up_joined = True if joined_from is not None else (False if later else None)
        b.compact()
    b.finish()
    eps = [b.episodes_of(j) for j in range(len(b.cells))]
    return (eps[:len(cells)], _histories(hist, part.cfg.dt), eps[joined_from:] if joined_from is not None else [],
            unjoined)


def _histories(hist: dict, dt: float) -> dict:
    return {kk: {"dt": dt, "delta_rad": [h[0] for h in v], "tip_m": [h[1] for h in v],
                 "w_g_m_s": [h[2] for h in v]} for kk, v in hist.items()}


#: the engine's API: run_batch and its records (re-exported from :mod:`flutter_env.evaluation.episodes`)
__all__ = ["CELL_COLUMNS", "BatchStats", "Cell", "CellResult", "Episodes", "FollowUp", "bind_policy", "check_cells",
           "run_batch", "summarise"]
