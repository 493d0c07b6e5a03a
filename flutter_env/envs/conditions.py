"""The sampled conditions of a core (part of :class:`flutter_env.envs.core.FlutterCore`):
the aeroelastic model of each Mach number, shared by every core of the process, and the
sampled plant + gust filter of each (Mach, q) it meets, built once and padded to the core's
state size."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from flutter_env._validate import FlutterInputError
from flutter_env.aeroelastic import published
from flutter_env.analysis.discrete import factor_rank
from flutter_env.analysis.regulator import activity_scale
from flutter_env.envs.build import shared_model
from flutter_env.envs.dynamics import Condition, sample_condition


class Conditions:
    """The core's models and sampled conditions (reads the core's ``config``, ``wing``,
    ``nz``, ``nr``; fills ``_models`` and ``_conditions``)."""

    def model(self, mach: float):
        if mach not in self._models:
            self._models[mach] = shared_model(self.wing, mach)
        return self._models[mach]

    def activity_scale(self):
        """The wing's partial-state LQR activity relative to the paper's, at the nominal
        Mach number and the design margin (:func:`flutter_env.analysis.regulator.activity_scale`)."""
        if self._scale is None:
            self._scale = activity_scale(self.model(self.config.nominal_mach), published.DESIGN_MARGIN,
                                         self.config.gust_scale)
        return self._scale

    def condition(self, mach: float, q: float, gust_intensity: float | None = None) -> Condition:
        """The sampled matrices at (Mach, q) (:func:`flutter_env.envs.dynamics.sample_condition`),
        cached; ``gust_intensity`` (m/s) other than the configuration's gives a condition of its
        own (its key then carries it: (Mach, q, σ_w))."""
        sigma = self.config.gust_intensity if gust_intensity is None else float(gust_intensity)
        key = (float(mach), float(q)) if sigma == self.config.gust_intensity else (float(mach), float(q), sigma)
        if key not in self._conditions:
            cfg = self.config if len(key) == 2 else self.config.replace(gust_intensity=sigma)
            c = sample_condition(self.model(mach), cfg, mach, q, self.nz)
            if len(key) == 3:
                c = dataclasses.replace(c, key=key)
            self._conditions[key] = c
        return self._conditions[key]

    def redraw(self, **changes: Any) -> None:
        """Draw the conditions of later episodes from changed ``mach`` / ``qbar_ratio``
        distributions (a training curriculum); episodes under way keep theirs.  Every new
        corner must fit the state size and noise directions sized at construction."""
        bad = sorted(set(changes) - {"mach", "qbar_ratio"})
        if bad:
            raise FlutterInputError(f"redraw changes only mach and qbar_ratio, got {', '.join(bad)}")
        new = self.config.replace(**changes)
        for m, q in new.corner_conditions():
            c = self.condition(m, q)
            if factor_rank(c.L) > self.nr:
                raise FlutterInputError(f"redraw: Mach {m:g}, q {q:g} needs {factor_rank(c.L)} noise directions, "
                                        f"more than the {self.nr} sized at construction")
        self.config = new

    def _draw_condition(self, rng: np.random.Generator, options: dict | None) -> Condition:
        return self.condition(*self.config.draw(rng, options))
