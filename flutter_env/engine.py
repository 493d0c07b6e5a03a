"""The evaluation engine: every episode of a grid as one batch of the twin.

A *batch* is one law at one Mach number over a list of *cells* (q̄ ratio, gust intensity
σ_w and, optionally, the actuator's authority, lag and the sensors' noise), each cell
``episodes`` episodes of ``duration`` s.  Episode e of every cell is seeded ``seed + e``
(common random numbers: the same gust record whatever the cell and whatever else shares
the batch).  All episodes are copies of one :class:`flutter_env.envs.core.FlutterCore`,
ordered by cell so that the step takes one matrix product per cell; the law acts on all
copies with one ``predict`` (linear laws and observers as matrix products with per-copy
states, learned laws as one network forward).  A copy whose episode ends (divergence, or a
non-finite action: a failure of the law, counted) is dropped from the batch.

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

import math
import resource
import sys
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from gymnasium.utils import seeding

from flutter_env._validate import FlutterInputError, check_positive
from flutter_env.config import EnvConfig
from flutter_env.distributions import Uniform
from flutter_env.envs.core import FlutterCore
from flutter_env.episodes import (
    CELL_COLUMNS,
    FAIL_ACTION,
    FAIL_DIVERGED,
    Cell,
    CellResult,
    Episodes,
    summarise,
)

DEFAULT_MEMORY_BUDGET = 2 * 1024**3  # bytes




@dataclass
class BatchStats:
    """What a batch cost: env steps taken, the largest sub-batch, its estimated memory and
    the process's peak resident memory (bytes)."""

    env_steps: int = 0
    copies: int = 0
    largest_batch: int = 0
    memory_estimate_bytes: int = 0
    peak_rss_bytes: int = 0
    sub_batches: int = 0
    histories: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {k: v for k, v in asdict(self).items() if k != "histories"}


def bind_policy(policy: Any, env: Any) -> Any:
    """``policy.for_env(env)`` where the policy has it (linear laws, observers), else the policy."""
    return policy.for_env(env) if hasattr(policy, "for_env") else policy


def bytes_per_copy(core: FlutterCore) -> int:
    """Bytes one copy of ``core`` holds in its per-copy arrays (the engine's accumulators and
    the observation add about 200)."""
    return core.bytes_per_copy() + 200


def _select_state(state, keep: np.ndarray):
    """A policy's per-copy state kept for the copies ``keep``: rows of an array, items of a
    list (one solver a copy), each value of a mapping, or the copy axis (1) of each array of a
    tuple (an LSTM's (h, c))."""
    if state is None:
        return None
    if isinstance(state, tuple):
        return tuple(_select_state_axis1(s, keep) for s in state)
    if isinstance(state, dict):
        return {k: _select_state(v, keep) for k, v in state.items()}
    if isinstance(state, list):
        return [state[i] for i in np.flatnonzero(keep)] if np.asarray(keep).dtype == bool else [state[i] for i in keep]
    return np.asarray(state)[keep]


def _select_state_axis1(s, keep):
    if hasattr(s, "pi"):  # sb3-contrib's RNNStates: actor and critic (h, c)
        return type(s)(tuple(x[:, keep] for x in s.pi), tuple(x[:, keep] for x in s.vf))
    return s[:, keep]


def check_cells(cells: Sequence[Cell], episodes: int, duration: float, dt: float) -> int:
    """Validate a batch before it starts; returns the steps per episode."""
    if not cells:
        raise FlutterInputError("a batch needs at least one cell")
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise FlutterInputError(f"episodes must be an integer >= 1, got {episodes!r}")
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
              progress: Callable[[int], None] | None = None, bound: bool = False) -> tuple[list[Episodes], BatchStats]:
    """Run ``episodes`` episodes of ``duration`` s of every cell (module docstring) with
    ``policy`` on the environment ``config`` (its Mach number fixed; the cells set q̄ ratio,
    σ_w and the actuator).  ``record``: cell indices whose first episode's δ (rad), tip
    deflection (m) and w_g (m/s) are kept, step by step, in ``stats.histories[j]``.
    ``progress(n)`` is called with the env steps of each step taken.  ``bound``: the policy is
    already bound to an environment of ``config`` (``for_env`` is not called again)."""
    if not isinstance(config.mach, float):
        raise FlutterInputError("run_batch: the environment's Mach number must be fixed (one batch per Mach)")
    steps = check_cells(cells, episodes, duration, config.dt)
    seed = int(seed)
    if seed < 0:
        raise FlutterInputError(f"seed must be >= 0, got {seed}")
    stats = BatchStats()
    # a σ_w of 0 has no gust-filter states (another state size): its cells run as their own core
    groups = [[j for j, c in enumerate(cells) if (c.gust_intensity > 0) == g] for g in (True, False)]
    out: list[Episodes | None] = [None] * len(cells)
    probe = None
    for idx in (g for g in groups if g):
        gcfg = config.replace(gust_intensity=max(cells[j].gust_intensity for j in idx) if cells[idx[0]].gust_intensity
                              > 0 else 0.0, qbar_ratio=_ratio_range([cells[j].qbar_ratio for j in idx]),
                              max_steps=2**62)
        custom = any(cells[j].custom_actuator for j in idx)
        probe = FlutterCore(1, gcfg, per_copy_actuators=custom)
        per = bytes_per_copy(probe)
        counts = {j: cells[j].episodes or int(episodes) for j in idx}
        cap = int(check_positive("memory_budget", memory_budget, "bytes") // per)
        for chunk in _chunks(idx, counts, cap):
            res = _run_chunk(policy, bound, gcfg, custom, [cells[j] for j in chunk], int(episodes), steps, seed,
                             [chunk.index(j) for j in record if j in chunk], progress, stats)
            for j, ep in zip(chunk, res[0]):
                out[j] = ep
            for k, h in res[1].items():
                stats.histories[chunk[k]] = h
            m = sum(counts[j] for j in chunk)
            stats.largest_batch = max(stats.largest_batch, m)
            stats.memory_estimate_bytes = max(stats.memory_estimate_bytes, m * per)
            stats.sub_batches += 1
    stats.copies = sum(c.episodes or int(episodes) for c in cells)
    stats.peak_rss_bytes = int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024
    return out, stats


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


def _run_chunk(policy, bound: bool, cfg: EnvConfig, custom: bool, cells: list[Cell], episodes: int, n_steps: int,
               seed: int, record: list[int], progress, stats: BatchStats) -> tuple[list[Episodes], dict]:
    with _OneTorchThread():
        return _step_chunk(policy, bound, cfg, custom, cells, episodes, n_steps, seed, record, progress, stats)


def _step_chunk(policy, bound: bool, cfg: EnvConfig, custom: bool, cells: list[Cell], episodes: int, n_steps: int,
                seed: int, record: list[int], progress, stats: BatchStats) -> tuple[list[Episodes], dict]:

    cell_steps = [n_steps if c.duration_s is None else int(round(c.duration_s / cfg.dt)) for c in cells]
    n_steps = max(cell_steps)
    counts = [c.episodes or episodes for c in cells]
    first = np.concatenate([[0], np.cumsum(counts)]).astype(int)  # each cell's first copy
    n = int(first[-1])
    loops = any(c.custom_loop for c in cells)
    core = FlutterCore(n, cfg, per_copy_actuators=custom, per_copy_loops=loops)
    mach = cfg.mach
    conds = [core.condition(mach, c.qbar_ratio, c.gust_intensity) for c in cells]
    nominal = (cfg.nominal_authority, cfg.nominal_lag, cfg.nominal_sensor_noise)
    act = None
    if custom:
        act = np.array([[c.authority if c.authority is not None else nominal[0],
                         c.actuator_lag if c.actuator_lag is not None else nominal[1],
                         c.sensor_noise if c.sensor_noise is not None else nominal[2]]
                        for c, m in zip(cells, counts) for _ in range(m)], dtype=float)
    rngs = [seeding.np_random((seed if c.seed is None else int(c.seed)) + e)[0]
            for c, m in zip(cells, counts) for e in range(m)]
    core.reset_copies(rngs, [c for c, m in zip(conds, counts) for _ in range(m)], act)
    if loops:
        core.set_loops(np.repeat([cfg.loop_gain if c.loop_gain is None else c.loop_gain for c in cells], counts),
                       np.repeat([cfg.loop_delay if c.loop_delay is None else c.loop_delay for c in cells], counts))
    pol = policy if bound else bind_policy(policy, core)
    # per-episode results by original copy; running sums over the core's rows (`live`: their copies)
    live = np.arange(n)
    sq_all, peak_all = np.zeros((2, n)), np.zeros((2, n))
    lim_all, ret_all = np.zeros(n), np.zeros(n)
    sq, peak = np.zeros((2, n)), np.zeros((2, n))
    at_lim, ret = np.zeros(n), np.zeros(n)
    ended = np.repeat(np.asarray(cell_steps, dtype=np.int64), counts)
    limit = ended.copy()  # each copy's own episode length (steps)
    uneven = len(set(cell_steps)) > 1
    failure = np.zeros(n, dtype=np.int8)
    hist = {k: [] for k in record}
    rec_copy = {int(first[k]): k for k in record}
    obs = core.observe()
    state = None
    starts = np.ones(n, dtype=bool)
    for k in range(n_steps):
        m = live.size
        action, state = pol.predict(obs, state=state, episode_start=starts, deterministic=True)
        if k == 0:
            starts = np.zeros(m, dtype=bool)
        a = np.asarray(action, dtype=float).reshape(m)
        bad = ~np.isfinite(a)
        any_bad = bad.any()
        if any_bad:
            a = np.where(bad, 0.0, a)
        out = core.step(a)
        d, r = core.delta, core.delta_rate
        ret += out["reward"]
        term = out["terminated"] | bad if any_bad else out["terminated"]
        dr = np.stack([d, r])
        lim = core.at_limits()
        if uneven:  # copies whose own episode ends with this step leave the batch, survived
            over = limit[live] == k + 1
            finish = over & ~term
        any_term = term.any() or (uneven and finish.any())
        if any_term:
            ok = ~term
            dr = np.where(ok, dr, 0.0)
            lim &= ok
        sq += dr * dr
        np.maximum(peak, np.abs(dr), out=peak)
        at_lim += lim
        for c0, kk in rec_copy.items():
            if failure[c0] == 0:
                j = np.searchsorted(live, c0)
                if j < m and live[j] == c0:
                    hist[kk].append((float(d[j]), core.tip_deflection(int(j)), core.gust_at(int(j))))
        stats.env_steps += m
        if progress is not None:
            progress(m)
        if any_term:
            gone = live[term]
            ended[gone] = k
            failure[gone] = np.where(bad[term], FAIL_ACTION, FAIL_DIVERGED)
            leaving = term | finish if uneven else term
            left = live[leaving]
            sq_all[:, left], peak_all[:, left], lim_all[left], ret_all[left] = (sq[:, leaving], peak[:, leaving],
                                                                               at_lim[leaving], ret[leaving])
            keep = np.flatnonzero(~leaving)
            live = live[keep]
            if keep.size == 0:
                break
            core.select(keep)
            state = _select_state(state, keep)
            starts = starts[keep]
            sq, peak, at_lim, ret = sq[:, keep], peak[:, keep], at_lim[keep], ret[keep]
        obs = core.observe()
    if live.size:
        sq_all[:, live], peak_all[:, live], lim_all[live], ret_all[live] = sq, peak, at_lim, ret
    sq, peak, at_lim, ret = sq_all, peak_all, lim_all, ret_all
    counted = np.maximum(ended, 0)
    sig = np.repeat([c.gust_intensity if c.gust_intensity > 0 else 1.0 for c in cells], counts)
    rms = np.sqrt(sq / np.maximum(counted, 1)) * (180 / math.pi) / sig
    res = []
    for j, c in enumerate(cells):
        s = slice(first[j], first[j + 1])
        res.append(Episodes(cell=c, seed=seed if c.seed is None else int(c.seed), dt=cfg.dt, n_steps=cell_steps[j],
                            failure=failure[s].copy(),
                            steps=ended[s].copy(), rms_delta_deg_per_mps=rms[0, s].copy(),
                            rms_delta_rate_deg_s_per_mps=rms[1, s].copy(),
                            peak_delta_deg=np.degrees(peak[0, s]), peak_delta_rate_deg_s=np.degrees(peak[1, s]),
                            limit_steps=at_lim[s].copy(), returns=ret[s].copy()))
    histories = {kk: {"dt": cfg.dt, "delta_rad": [h[0] for h in v], "tip_m": [h[1] for h in v],
                      "w_g_m_s": [h[2] for h in v]} for kk, v in hist.items()}
    return res, histories


#: the engine's API: run_batch and its records (re-exported from :mod:`flutter_env.episodes`)
__all__ = ["CELL_COLUMNS", "BatchStats", "Cell", "CellResult", "Episodes", "bind_policy", "check_cells", "run_batch",
           "summarise"]
