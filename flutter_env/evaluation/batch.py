"""One sub-batch of the evaluation engine (:mod:`flutter_env.evaluation.engine`) stepped to its end.

Every episode of the batch's cells is a copy of one :class:`FlutterCore`, ordered by cell; the
law acts on all copies at once.  A copy whose episode ends (divergence, a non-finite action, or
its own shorter length) is rested (:meth:`FlutterCore.rest`, its policy state reset) and
carried until ended copies make up :data:`COMPACT_SHARE` of the rows; then the core, the
policy state and the running sums keep only the running copies, in the order of the core's
fewest products (:meth:`FlutterCore.run_order`).  A follow-up's cells join the running copies
at the step the cells they follow have all ended (:meth:`Batch.join`).

Per copy, over the K steps it ran before its end (a failing step is not counted):

    Σ δ², Σ δ̇²,  max |δ|, max |δ̇|,  steps at a limit,  Σ reward
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from flutter_env._validate import FlutterInputError
from flutter_env.config import EnvConfig
from flutter_env.envs.core import FlutterCore
from flutter_env.envs.products import run_order
from flutter_env.evaluation.episodes import FAIL_ACTION, FAIL_DIVERGED, Cell, Episodes

#: the ended copies a batch carries (rested, their results kept) before it is compacted: at most
#: this share of its rows, so that at most about 1/8 of a step's work is spent on ended episodes
COMPACT_SHARE = 0.125


def bind_policy(policy: Any, env: Any) -> Any:
    """``policy.for_env(env)`` where the policy has it (linear laws, observers), else the policy."""
    return policy.for_env(env) if hasattr(policy, "for_env") else policy


def select_state(state, keep: np.ndarray):
    """A policy's per-copy state kept for the copies ``keep``: rows of an array, items of a
    list (one solver a copy), each value of a mapping, or the copy axis (1) of each array of a
    tuple (an LSTM's (h, c))."""
    if state is None:
        return None
    if isinstance(state, tuple):
        return tuple(_select_axis1(s, keep) for s in state)
    if isinstance(state, dict):
        return {k: select_state(v, keep) for k, v in state.items()}
    if isinstance(state, list):
        return [state[i] for i in np.flatnonzero(keep)] if np.asarray(keep).dtype == bool else [state[i] for i in keep]
    return np.asarray(state)[keep]


def _select_axis1(s, keep):
    if hasattr(s, "pi"):  # sb3-contrib's RNNStates: actor and critic (h, c)
        return type(s)(tuple(x[:, keep] for x in s.pi), tuple(x[:, keep] for x in s.vf))
    return s[:, keep]


def grow_state(state, m: int):
    """A policy's per-copy state with ``m`` rows more (zeros: the new copies start an episode,
    so the policy resets them); None where the state cannot grow (a list of per-copy solvers)."""
    if state is None:
        return None
    if isinstance(state, tuple):
        grown = tuple(grow_state(np.swapaxes(np.asarray(s), 0, 1), m) for s in state)
        return None if any(g is None for g in grown) else tuple(np.swapaxes(g, 0, 1) for g in grown)
    if isinstance(state, dict):
        grown = {k: grow_state(v, m) for k, v in state.items()}
        return None if any(v is None and state[k] is not None for k, v in grown.items()) else grown
    if isinstance(state, list):
        return None
    s = np.asarray(state)
    return np.concatenate([s, np.zeros((m, *s.shape[1:]), dtype=s.dtype)])


def as_slice(ix) -> slice | np.ndarray:
    """Indices as a slice where they are one increasing contiguous run (indexing by it is a
    view, no copy), else as an index array."""
    ix = np.asarray(ix, dtype=np.int64)
    if ix.size and np.all(np.diff(ix) == 1):
        return slice(int(ix[0]), int(ix[-1]) + 1)
    return ix


class RowLaws:
    """One law per Mach number in a batch whose cells lie at several: each row acts by the law
    of its copy's Mach number, with that law's own per-copy state (the rows of a Mach number in
    batch order; its state is the list of the laws' states).  The same episodes as a batch of
    each Mach number's cells alone, for laws that act row by row."""

    def __init__(self, laws: dict):
        self.machs = [float(m) for m in laws]
        self.laws = list(laws.values())
        self._set(np.zeros(0, np.int64))

    def _set(self, group: np.ndarray) -> None:
        self.group = group  # each row's law
        self.rows = [as_slice(np.flatnonzero(group == g)) for g in range(len(self.laws))]

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        state = [None] * len(self.laws) if state is None else list(state)
        a = np.zeros(observation.shape[0])
        for g, (law, rows) in enumerate(zip(self.laws, self.rows)):
            n = rows.stop - rows.start if isinstance(rows, slice) else rows.size
            if n:
                act, state[g] = law.predict(observation[rows], state=state[g], episode_start=episode_start[rows],
                                            deterministic=deterministic)
                a[rows] = np.asarray(act, dtype=float).reshape(n)
        return a, state

    def grow(self, state, machs: list[float], counts: list[int]):
        """The laws' states with the rows of cells at ``machs`` (``counts`` copies each) appended,
        their rows' laws recorded; None where a state cannot grow (nothing recorded then)."""
        unknown = sorted({m for m in machs if m not in self.machs})
        if unknown:
            raise FlutterInputError(f"cells at Mach {unknown} have no law in this batch (laws at {self.machs})")
        new = np.repeat([self.machs.index(m) for m in machs], counts).astype(np.int64)
        state = [None] * len(self.laws) if state is None else list(state)
        grown = [s if not (k := int((new == g).sum())) else grow_state(s, k) for g, s in enumerate(state)]
        if any(gs is None and s is not None for gs, s in zip(grown, state)):
            return None
        self._set(np.concatenate([self.group, new]))
        return grown

    def select(self, state, keep: np.ndarray):
        """The laws' states of the rows ``keep`` (in that order), each law's own rows."""
        old = self.group
        kept = old[keep]
        out = []
        for g, s in enumerate(state):
            position = np.cumsum(old == g) - 1  # each row's place among its law's rows
            out.append(select_state(s, position[keep[kept == g]]))
        self._set(kept)
        return out


class _Running:
    """Running sums over the core's rows: Σδ², Σδ̇² (``sq``), peaks |δ|, |δ̇|, steps at a limit,
    return."""

    def __init__(self, m: int):
        self.sq, self.peak = np.zeros((2, m)), np.zeros((2, m))
        self.at_lim, self.ret = np.zeros(m), np.zeros(m)

    def add(self, dr: np.ndarray, lim: np.ndarray, reward: np.ndarray) -> None:
        self.sq += dr * dr
        np.maximum(self.peak, np.abs(dr), out=self.peak)
        self.at_lim += lim
        self.ret += reward

    def keep(self, rows: np.ndarray) -> None:
        self.sq, self.peak = self.sq[:, rows], self.peak[:, rows]
        self.at_lim, self.ret = self.at_lim[rows], self.ret[rows]

    def grow(self, m: int) -> None:
        self.sq, self.peak = (np.concatenate([a, np.zeros((2, m))], axis=1) for a in (self.sq, self.peak))
        self.at_lim, self.ret = (np.concatenate([a, np.zeros(m)]) for a in (self.at_lim, self.ret))

    def store(self, copies: np.ndarray, into: "_Running", rows: np.ndarray) -> None:
        """Write the sums of ``rows`` into ``into`` at ``copies``."""
        into.sq[:, copies], into.peak[:, copies] = self.sq[:, rows], self.peak[:, rows]
        into.at_lim[copies], into.ret[copies] = self.at_lim[rows], self.ret[rows]


def build_core(cfg: EnvConfig, custom: bool, loops: bool, cells: list[Cell], counts: list[int],
               seed: int, mach: float | None = None) -> FlutterCore:
    """One core of every episode of ``cells`` (``counts`` each), ordered by cell, reset with each
    episode's generator (seed + episode index) and its cell's condition (at its Mach number, else
    ``mach``, else the configuration's), actuator and loop."""
    n = int(sum(counts))
    core = FlutterCore(n, cfg, per_copy_actuators=custom, per_copy_loops=loops)
    mach = cfg.mach if mach is None else mach
    conds = [core.condition(mach if c.mach is None else c.mach, c.qbar_ratio, c.gust_intensity) for c in cells]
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
    if cfg.randomised_loop:
        raise FlutterInputError("the evaluation engine runs each cell at one loop gain and delay: give them per cell "
                                "(Cell.loop_gain, Cell.loop_delay), not as per-episode draws")
    if loops:
        g0, d0 = cfg.nominal_loop
        core.set_loops(np.repeat([g0 if c.loop_gain is None else c.loop_gain for c in cells], counts),
                       np.repeat([d0 if c.loop_delay is None else c.loop_delay for c in cells], counts))
    return core


class Batch:
    """The cells of one sub-batch, their copies and each copy's outcome (module docstring).
    ``policy``: one law, or a mapping Mach number → law already bound (``bound``), each acting
    on the rows of its Mach number's cells (:class:`RowLaws`); ``mach``: the Mach number of
    cells that name none (default the configuration's)."""

    def __init__(self, policy, bound: bool, cfg: EnvConfig, custom: bool, loops: bool, cells: list[Cell],
                 episodes: int, n_steps: int, seed: int, mach: float | None = None):
        self.cfg, self.custom, self.loops, self.episodes, self.n_steps, self.seed = (
            cfg, custom, loops, episodes, n_steps, seed)
        self.mach = cfg.mach if mach is None else mach
        self.laws = RowLaws(policy) if isinstance(policy, dict) else None
        self.cells: list[Cell] = []
        self.first = [0]  # each cell's first copy
        self.core: FlutterCore | None = None
        self.k = 0  # steps taken
        self.watch: dict[int, list] = {}  # copy → its (δ, tip, w_g) after each step it ran
        self.state = None  # the policy's per-copy state
        self.live, self.done, self.starts = np.zeros(0, np.int64), np.zeros(0, bool), np.zeros(0, bool)
        self.run, self.out = _Running(0), _Running(0)
        self.begin, self.limit, self.ended = (np.zeros(0, np.int64) for _ in range(3))
        self.failure = np.zeros(0, np.int8)
        self.n_done = 0  # rows of ended episodes
        self.join(cells)
        if self.laws is not None and not bound:
            raise ValueError("Batch: a mapping of laws must be bound to their Mach numbers' environments")
        self.pol = self.laws if self.laws is not None else policy if bound else bind_policy(policy, self.core)

    def steps_of(self, c: Cell) -> int:
        return self.n_steps if c.duration_s is None else int(round(c.duration_s / self.cfg.dt))

    def join(self, cells: list[Cell]) -> bool:
        """Add ``cells``' episodes to the running copies from the next step on (False where the
        policy's state cannot grow: run them as a batch of their own)."""
        counts = [c.episodes or self.episodes for c in cells]
        m = int(sum(counts))
        if self.laws is not None:
            state = self.laws.grow(self.state, [self.mach if c.mach is None else c.mach for c in cells], counts)
            if state is None:
                return False
        else:
            state = grow_state(self.state, m)
            if state is None and self.state is not None:
                return False
        core = build_core(self.cfg, self.custom, self.loops, cells, counts, self.seed, self.mach)
        if self.core is None:
            self.core = core
        else:
            self.core.extend(core)
        n = self.first[-1]
        self.state = state
        self.live = np.concatenate([self.live, np.arange(n, n + m)])
        self.done = np.concatenate([self.done, np.zeros(m, bool)])
        self.starts = np.concatenate([self.starts, np.ones(m, bool)])  # a new array: not the rows' done
        self.run.grow(m)
        self.out.grow(m)
        self.begin, self.limit, self.ended = (np.concatenate([a, np.zeros(m, dtype=np.int64)])
                                              for a in (self.begin, self.limit, self.ended))
        self.failure = np.concatenate([self.failure, np.zeros(m, dtype=np.int8)])
        own = np.repeat([self.steps_of(c) for c in cells], counts).astype(np.int64)
        self.begin[n:], self.limit[n:], self.ended[n:] = self.k, self.k + own, own
        self.cells += list(cells)
        self.first += [int(x) for x in n + np.cumsum(counts)]
        self.obs = None
        self._schedule()
        return True

    def step(self, progress=None) -> tuple[int, np.ndarray]:
        """One step of every row; returns the env steps of running episodes taken and the
        copies whose episodes ended with it."""
        core, live, done, k = self.core, self.live, self.done, self.k
        m = live.size
        if self.obs is None:
            self.obs = core.observe()
        watched = [(h, j) for c0, h in self.watch.items() if (j := self.row_of(c0)) is not None]
        action, self.state = self.pol.predict(self.obs, state=self.state, episode_start=self.starts,
                                              deterministic=True)
        a = np.asarray(action, dtype=float).reshape(m)
        finite = bool(np.isfinite(a.sum()))
        bad = None if finite else ~np.isfinite(a)
        out = core.step(a if finite else np.where(bad, 0.0, a))
        term, reward = out["terminated"] if finite else out["terminated"] | bad, out["reward"]
        dr, lim = np.stack([core.delta, core.delta_rate]), core.readout.at_limits(core.per_copy)
        any_term = bool(term.any())
        if any_term:
            dr = np.where(term, 0.0, dr)  # a failing step is not counted
            lim &= ~term
        self.run.add(dr, lim, reward)
        for h, j in watched:
            h.append((float(core.delta[j]), core.readout.tip_deflection(core.per_copy, j),
                      core.readout.gust_at(core.per_copy, j)))
        running = m - self.n_done
        ending = None
        if any_term or k + 1 >= self.next_end:  # some episode ends with this step
            ending = (term | (self.limit[live] == k + 1)) & ~done
            gone = term & ending
            if gone.any():
                self.ended[live[gone]] = k - self.begin[live[gone]]
                self.failure[live[gone]] = FAIL_DIVERGED if finite else np.where(bad[gone], FAIL_ACTION, FAIL_DIVERGED)
            self.run.store(live[ending], self.out, np.flatnonzero(ending))
            done |= ending
            self.n_done += int(ending.sum())
            self._schedule()
        if any_term:
            core.per_copy.rest(np.flatnonzero(term))
        self.starts = done  # rested rows start afresh: a policy state never runs through a failure
        self.k += 1
        self.obs = None
        if progress is not None:
            progress(running)
        return running, (live[ending] if ending is not None else live[:0])

    def _schedule(self) -> None:
        """The step with which the next running episode reaches its own length."""
        rest = self.limit[self.live[~self.done]]
        self.next_end = int(rest.min()) if rest.size else 2**62

    @property
    def finished(self) -> bool:
        return self.n_done == self.live.size

    def compact(self) -> None:
        """Keep only the running copies (where ended ones make up more than COMPACT_SHARE)."""
        if self.n_done <= COMPACT_SHARE * self.live.size:
            return
        keep = run_order(self.core.per_copy.cond, np.flatnonzero(~self.done))
        self.live, self.done, self.starts = self.live[keep], self.done[keep], self.starts[keep]
        self.n_done = 0
        self.core.select(keep)
        self.run.keep(keep)
        self.state = self.laws.select(self.state, keep) if self.laws is not None else select_state(self.state, keep)
        self.obs = None

    def finish(self) -> None:
        rest = np.flatnonzero(~self.done)
        self.run.store(self.live[rest], self.out, rest)

    def row_of(self, copy: int) -> int | None:
        """The row of a running copy (None where its episode has ended)."""
        j = np.flatnonzero(self.live == copy)
        return int(j[0]) if j.size and not self.done[j[0]] else None

    def episodes_of(self, j: int) -> Episodes:
        """Cell j's :class:`Episodes` (rms per m/s of σ_w, deg)."""
        c, s = self.cells[j], slice(self.first[j], self.first[j + 1])
        sig = c.gust_intensity if c.gust_intensity > 0 else 1.0
        o = self.out
        rms = np.sqrt(o.sq[:, s] / np.maximum(np.maximum(self.ended[s], 0), 1)) * (180 / math.pi) / sig
        return Episodes(cell=c, seed=self.seed if c.seed is None else int(c.seed), dt=self.cfg.dt,
                        n_steps=self.steps_of(c), failure=self.failure[s].copy(), steps=self.ended[s].copy(),
                        rms_delta_deg_per_mps=rms[0].copy(), rms_delta_rate_deg_s_per_mps=rms[1].copy(),
                        peak_delta_deg=np.degrees(o.peak[0, s]), peak_delta_rate_deg_s=np.degrees(o.peak[1, s]),
                        limit_steps=o.at_lim[s].copy(), returns=o.ret[s].copy())
