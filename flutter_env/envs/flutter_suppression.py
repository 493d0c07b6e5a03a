"""``FlutterSuppression-v0``: the gymnasium environment."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from flutter_env._validate import FlutterInputError, FlutterStateError, FlutterTypeError
from flutter_env.config import UNLIMITED_STEPS, EnvConfig, env_config
from flutter_env.envs.core import OBS_BOUND, FlutterCore
from flutter_env.envs.dynamics import check_action
from flutter_env.envs.render import HUMAN_EVERY, RENDER_FPS, FrameRenderer, show


class FlutterSuppressionEnv(gym.Env):
    """
    ## Description

    A cantilever high-aspect-ratio wing above its open-loop flutter dynamic pressure (default
    1.5 × q̄_F, the design point of Newsom 1979: 50 % above flutter) in vertical turbulence: one
    trailing-edge surface must keep the flutter mode from diverging with little δ and δ̇.

    The default wing ``newsom`` is the paper's, reconstructed by the project to its published
    modes, flutter points and roots (not its structural data); its dynamics are the paper's
    state X = [q, q̇, q̈] (five modes, doublet-lattice aerodynamics, Roger fit with one lag),
    sampled exactly with the actuator and the gust forming filter.

    ## Action space

    ``Box(-1, 1, (1,), float32)``: the commanded deflection over the position limit; clipped
    (and counted in ``info``) outside it; NaN or infinite actions raise ``ValueError``.

    ## Observation space

    ``Box(-1e9, 1e9, (n,), float32)``, SI units, modal coordinates of unit generalised mass:

    | mode | entries | n |
    |---|---|---|
    | ``full`` | q (5), q̇ (5, 1/s), q̈ (5, 1/s²), δ (rad), δ̇ (rad/s) | 17 |
    | ``partial`` (default) | q̇ (5), q̈ (5), δ, δ̇ — what the partial-state LQR law reads | 12 |
    | ``sensors`` | vertical accelerations (m/s²) at ``sensors`` points, δ, δ̇ | 4 + 2 |

    ``info`` holds the true state, δ, δ̇, w_g, the tip deflection and the flight condition.

    ## Rewards

    ``default``: r = 1 - min(1, (z_tip/z_div)² + ½(δ/δ_max)² + ½(δ̇/δ̇_max)²) a step, and
    -``divergence_penalty`` on the diverging step.  ``lqr``: -(Xᵀ Q X + R δ²)/(R δ_max²), the
    LQR stage cost, so learned and LQR laws are scored on one objective.

    ## Starting state

    Stationary gust filter and the wing in static equilibrium under the first gust sample
    (A X* + H w_g = 0), δ = δ̇ = 0; with ``initial_tip`` > 0 (5 mm when there is no gust) the
    wing is released from a random modal displacement of that root-sum-square tip deflection.

    ## Episode end

    Terminated when |tip deflection| exceeds ``divergence_tip`` (default 0.25 m, 11 % of the
    semispan) or the state stops being finite; truncated at ``max_episode_steps`` = 5000 (10 s).

    ## Arguments

    | argument | default | meaning |
    |---|---|---|
    | ``wing`` | ``"newsom"`` | a wing name or object |
    | ``rfa`` | ``""`` | the plant's rational fit: ``""`` the wing's own (one lag), ``"roger-N"`` N optimised lags |
    | ``mach`` | 0.9 | value, ``Uniform(lo, hi)`` or ``Choice(...)``, drawn per episode |
    | ``qbar_ratio`` | 1.5 | q̄ / open-loop flutter q̄; value, ``Uniform`` or ``Choice`` |
    | ``qbar`` | None | absolute q̄ (Pa) instead of the ratio |
    | ``gust`` | ``"von_karman"`` | ``von_karman`` (L = ``gust_scale``), ``dryden``, ``white``, ``none`` |
    | ``gust_intensity`` | 1.0 | σ_w, m/s |
    | ``gust_scale`` | 762.0 | L, m |
    | ``dt`` | 0.002 | control step, s (error if it samples the fastest root < 4 times a period) |
    | ``actuator`` | ``"limited"`` | ``ideal`` or ``limited`` (below) |
    | ``limits`` | ``"auto"`` | ``auto``, ``scaled``, ``paper`` or (deg, deg/s) (below); ±90 deg for ``ideal`` |
    | ``authority`` | 1.0 | factor on both limits, the command scale kept (below); drawable |
    | ``actuator_lag`` | 0.0 | first-order lag time constant, s (0: none); drawable |
    | ``observation`` | ``"partial"`` | ``full``, ``partial``, ``sensors`` |
    | ``obs_scale`` | ``"si"`` | ``si`` (SI units) or ``unit``: each entry over its rms under ``lqr-partial`` |
    | ``sensors`` | 4 points | (chord fraction, span fraction) of each accelerometer |
    | ``sensor_noise`` | 0 | accelerometer white noise rms, m/s², once a step (``sensors``; 0.05 realistic); drawable |
    | ``loop_gain`` | 1.0 | the action × it before the actuator (0.01–100); drawable (robust training) |
    | ``loop_delay`` | 0 | the action this many steps late (0–100); a choice ``0|1|2`` drawn per episode |
    | ``reward`` | ``"default"`` | ``default`` or ``lqr`` |
    | ``divergence_tip`` | 0.25 | m |
    | ``divergence_penalty`` | 100.0 | |
    | ``initial_tip`` | None | m; None: 0 with a gust, 0.005 without |
    | ``lqr_Q``, ``lqr_R`` | 0, 1 | weights of the ``lqr`` reward |
    | ``render_mode`` | None | ``rgb_array`` or ``human`` |
    | ``config`` | None | an :class:`flutter_env.config.EnvConfig` instead of the arguments above |

    ``ideal``: δ is the command, held over the step; ``limited``: δ follows it at no more than
    the rate limit.  ``authority`` scales both limits, the command scale kept.  Drawable:
    ``Uniform``/``Choice`` per episode, the draws in ``info``.  ``limits="auto"``: the paper's
    12 deg and 1200 deg/s where the wing's control activity is the paper's within [0.8, 1.25],
    else scaled.  Each in full: ``docs/environment.md``.

    ``reset(options={"qbar_ratio": r, "mach": m})`` fixes the condition of one episode
    (the fixed evaluation value under domain randomisation).

    ## Version history

    * v0: first release.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": RENDER_FPS}

    def __init__(self, render_mode: str | None = None, **kwargs: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise FlutterInputError(f"render_mode must be one of {self.metadata['render_modes']} or None, "
                                    f"got {render_mode!r}")
        self.render_mode = render_mode
        # the time limit is gymnasium's TimeLimit (max_episode_steps), not the core's
        config = kwargs.pop("config", None)
        if config is not None:
            config = env_config(config, **kwargs).replace(max_steps=UNLIMITED_STEPS)
        else:
            config = EnvConfig.from_kwargs(**{"max_steps": UNLIMITED_STEPS, **kwargs})
        self.core = FlutterCore(1, config)
        d = self.core.obs_dim
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (d,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.clipped_actions = 0
        self._ended = False  # a step after termination or truncation is refused until reset
        self._history: list[tuple[float, float]] = []
        self._renderer = None
        self._renderer_key = None
        self._fig = None

    @property
    def activity_scale(self):
        return self.core.activity_scale()

    @property
    def position_limit(self) -> float:
        return self.core.position_limit

    @property
    def command_scale(self) -> float:
        """The deflection (rad) an action of 1 commands."""
        return self.core.command_scale

    @property
    def rate_limit(self) -> float:
        return self.core.rate_limit

    def observation_layout(self) -> list[int | None]:
        return self.core.observation_layout()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options is not None and not isinstance(options, dict):
            raise FlutterTypeError(f"options must be a mapping (mach, qbar_ratio) or None, "
                                   f"got {type(options).__name__}")
        self.core.reset_one(0, self.np_random, options)
        self._ended = False
        self.clipped_actions = 0
        self._history = []
        return self.core.observe1(), self.core.info(0)

    def step(self, action):
        if self._ended:
            raise FlutterStateError("step() after the episode ended (terminated or truncated); call reset() first")
        core = self.core
        reward, terminated, truncated, clipped, pos_sat, rate_sat, tip = core.step1(check_action(action))
        self._ended = terminated or truncated
        self.clipped_actions += clipped
        info = core.info(0, (clipped, pos_sat, rate_sat, terminated), tip)
        info["clipped_actions"] = self.clipped_actions
        if self.render_mode is not None:
            self._history.append((tip, info["delta"]))
            if self.render_mode == "human" and len(self._history) % HUMAN_EVERY == 0:
                self.render()
        return core.observe1(), reward, terminated, truncated, info

    def render(self):
        """The planform coloured by deflection, a δ gauge and the last second of tip
        deflection and δ (:class:`flutter_env.envs.render.FrameRenderer`, about 1 ms a frame)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None

        key = self.core.cond[0].key if self.core.cond[0] is not None else None
        if self._renderer is None or self._renderer_key != key:  # the title names the condition
            self._renderer = FrameRenderer(self.core)
            self._renderer_key = key
        frame = self._renderer.frame(0, self._history)
        if self.render_mode == "rgb_array":
            return frame

        self._fig = show(frame, self._fig)
        return None

    def close(self):
        if self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
            self._fig = None
