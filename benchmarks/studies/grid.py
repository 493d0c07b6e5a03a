"""The suite's grid: its laws, Mach numbers, q̄ ratios, gusts and counts (``Grid``, a frozen
dataclass validated by :func:`validate_grid` before any work), the defaults, and the columns of
every row of ``results.json`` (one name per quantity)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from agents.controllers.external import check_stabilising
from agents.controllers.registry import check_controller, is_learned, make_controller
from flutter_env._validate import FlutterInputError, check_count, check_positive
from flutter_env.aeroelastic import published
from flutter_env.config import DEFAULT_DT, check_flight_mach, check_qbar_ratio
from flutter_env.evaluation.episodes import CELL_COLUMNS
from flutter_env.evaluation.protocol import PROTOCOL, EvaluationProtocol
from flutter_env.wings import get_wing

DEFAULT_CONTROLLERS = ("open-loop", "lqr-full", "lqr-partial", "lqr-weighted", "lqg-sensors", "hinf-sensors",
                       "lqg-gust", "h2-gust", "ppo-full", "ppo-partial-design", "ppo-partial", "sac-partial",
                       "rppo-sensors")


DEFAULT_MACHS = (0.7, 0.9)


DEFAULT_RATIOS = (0.8, 1.0, 1.25, 1.5, 1.75, 2.0)


DEFAULT_GUSTS = (1.0, 1.83)


SCHEMA_VERSION = 3
#: the env steps a run may take unless ``--max-env-steps`` raises it (the default grid: 7.7e8)
MAX_RUN_ENV_STEPS = 10_000_000_000


MARGIN_COLUMNS = ("gain_margin_up_db", "gain_margin_down_db", "phase_margin_deg", "delay_margin_ms",
                  "disk_margin_alpha")


COLUMNS = {
    "controller": "controller name",
    "mach": "Mach number",
    "qbar_ratio": "dynamic pressure / open-loop flutter q̄ at that Mach",
    "qbar_pa": "dynamic pressure (Pa)",
    "gust_intensity_m_s": "rms gust intensity σ_w (m/s), von Kármán, L = 762 m",
    "actuator": "limited | ideal",
    **{k: v for k, v in CELL_COLUMNS.items()},
    "fd_rms_delta_deg_per_mps": "frequency-domain rms δ: Eq. 17 for linear laws (continuous law, ideal "
                                "actuator), the linearised sampled loop for the others",
    "fd_rms_delta_rate_deg_s_per_mps": "frequency-domain rms δ̇, as above",
    "allowable_delta_deg_per_mps": ("paper-equivalent allowable rms δ (the paper's "
                                    f"{published.ALLOWABLE_RMS_DELTA_DEG:.2f} × activity scale)"),
    "allowable_delta_rate_deg_s_per_mps": f"paper-equivalent allowable rms δ̇ ({published.ALLOWABLE_RMS_RATE_DEG_S:.2f}"
                                          " × activity scale)",
    "within_allowable": "td rms δ and δ̇ both within the paper-equivalent allowables (and survival 100 %)",
    "within_paper_allowable": (f"td rms δ and δ̇ within the paper's own {published.ALLOWABLE_RMS_DELTA_DEG:.2f} deg and "
                               f"{published.ALLOWABLE_RMS_RATE_DEG_S:.2f} deg/s"),
    "closed_loop_max_abs_eig": "largest |μ| of the (linearised) sampled loop",
    "closed_loop_max_real": "its continuous equivalent ln|μ|/dt (1/s)",
    "flutter_mode_damping": "damping ratio of the flutter mode, linearised sampled loop",
    "gain_margin_up_db": "gain margin upward (dB) of the linearised sampled loop broken at the actuator command "
                         "(blank: none, or the loop unstable)",
    "gain_margin_down_db": "gain margin downward (dB, <= 0; an open-loop-unstable loop loses stability below it)",
    "phase_margin_deg": "phase margin (deg) at the command",
    "delay_margin_ms": "delay margin (ms) at the command: the smallest pure delay that destabilises the loop",
    "disk_margin_alpha": "symmetric disk margin α at the command (Seiler et al. 2020); 2/3 is a 6 dB disk gain margin",
    "survival_boundary_ratio": "survival boundary, the same method for every law: the q̄ ratio at which the Wilson 95 % "
                             "lower bound of survival over the boundary episodes is still ≥ the protocol's level, read "
                             "from the survival curve (blank: none found)",
    "survival_boundary_found": "whether the boundary was found below the top of the ladder",
    "survival_boundary_ceiling_ratio": "the top of the q̄ ladder: the boundary lies above it when not found",
    "robust_mil_boundary_ratio": "robust flutter boundary: the largest q̄ ratio up to which the loop at the command "
                                 "meets 6 dB both ways and 45 deg (MIL-F-9490D), design fixed (blank: not even at the "
                                 "ladder's bottom)",
    "robust_disk_boundary_ratio": "the same with a symmetric disk gain margin of 6 dB",
    "robust_mil_status": "what the robust boundary reads: 'met up to R', or 'not met at the design point: ...' with "
                         "the margins the loop misses there",
    "robust_disk_status": "the same for the disk margin",
    "small_signal_boundary_ratio": "small-signal boundary (closed-loop flutter q̄), design fixed, no limit active (LQR "
                                   "laws: continuous loop; others: linearised sampled loop)",
}


@dataclass(frozen=True)
class Grid:
    """The suite's grid (module docstring); the field metadata generate ``flutter-bench run``'s
    options (:func:`benchmarks.cli.args.dataclass_options`)."""

    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS
    machs: tuple[float, ...] = field(default=DEFAULT_MACHS, metadata={"help": "Mach numbers in (0, 1)",
                                                                      "floats": True})
    qbar_ratios: tuple[float, ...] = field(default=DEFAULT_RATIOS, metadata={
        "help": "q̄ / open-loop flutter q̄ (> 0)", "floats": True, "was": "ratios"})
    gust_intensities: tuple[float, ...] = field(default=DEFAULT_GUSTS, metadata={
        "help": "rms gust intensities (m/s, > 0)", "floats": True, "was": "gusts"})
    actuator: str = field(default="limited", metadata={"help": "actuator of every cell: limited (the paper's "
                                                               "limits) | ideal (linear, ±90 deg)",
                                                       "choices": ("limited", "ideal")})
    episodes: int = field(default=PROTOCOL.cell_episodes, metadata={"help": "episodes a cell", "low": 2})
    duration: float = field(default=PROTOCOL.cell_duration_s, metadata={"help": "episode length", "unit": "s"})
    seed: int = field(default=PROTOCOL.reporting_seed, metadata={"help": "first episode seed (the reporting "
                                                                         "records)", "low": 0})
    boundary_episodes: int = PROTOCOL.boundary_episodes
    boundary_duration: float = PROTOCOL.boundary_duration_s
    boundary_step: float = PROTOCOL.boundary_ladder[2]
    wing: str = "newsom"

    #: ``--quick``: every law on a small grid (about a minute on two cores)
    QUICK = {"machs": (0.9,), "qbar_ratios": (1.0, 1.5, 2.0), "gust_intensities": (1.0,), "episodes": 20,
             "duration": 10.0, "boundary_episodes": 16, "boundary_duration": 5.0, "boundary_step": 0.1}

    @classmethod
    def quick(cls, **kw) -> "Grid":
        return cls(**{**cls.QUICK, **kw})

    @property
    def protocol(self) -> EvaluationProtocol:
        """The protocol with this grid's boundary counts and ladder step."""
        lo, hi, _ = PROTOCOL.boundary_ladder
        return replace(PROTOCOL, boundary_episodes=self.boundary_episodes, boundary_duration_s=self.boundary_duration,
                       boundary_ladder=(lo, hi, self.boundary_step),
                       boundary_refine_step=min(PROTOCOL.boundary_refine_step, self.boundary_step / 2))


def validate_grid(g: Grid) -> Grid:
    """Fail at once, before any cell runs: unknown controller, a policy file that is missing
    or does not load, Mach outside (0, 1), ratios outside (0, 50], non-positive intensities
    or durations."""

    if not g.controllers or not g.machs or not g.qbar_ratios or not g.gust_intensities:
        raise FlutterInputError("the grid needs at least one controller, Mach number, q̄ ratio and gust intensity")
    for name, values in (("controllers", g.controllers), ("machs", g.machs), ("qbar-ratios", g.qbar_ratios),
                         ("gust-intensities", g.gust_intensities)):
        twice = sorted({str(v) for v in values if list(values).count(v) > 1})
        if twice:
            raise FlutterInputError(f"--{name} lists {', '.join(twice)} more than once: name each once")
    for c in g.controllers:
        check_controller(c)
    for m in g.machs:
        check_flight_mach(m)
    for r in g.qbar_ratios:
        check_qbar_ratio(r)
    for s in g.gust_intensities:
        check_positive("gust intensity", s, "m/s")
    if g.actuator not in ("limited", "ideal"):
        raise FlutterInputError(f"actuator must be 'limited' or 'ideal', got {g.actuator!r}")
    check_count("episodes (>= 2 for confidence intervals)", g.episodes, 2)
    check_count("boundary_episodes", g.boundary_episodes, 1)
    check_count("seed", g.seed, 0)
    for name, v in (("duration", g.duration), ("boundary_duration", g.boundary_duration)):
        if check_positive(name, v, "s") < DEFAULT_DT:
            raise FlutterInputError(f"{name} must be at least one step ({DEFAULT_DT} s), got {v}")
    lo, hi, _ = PROTOCOL.boundary_ladder
    if not 0.001 <= check_positive("boundary_step", g.boundary_step) <= hi - lo:
        raise FlutterInputError(f"boundary_step must lie in [0.001, {hi - lo:g}], got {g.boundary_step}")
    wing = get_wing(g.wing)
    for c in dict.fromkeys(g.controllers):
        if is_learned(c):  # load once: a damaged policy fails here, not in the middle of the run
            make_controller(c, wing, g.machs[0], PROTOCOL)
        elif c.startswith("statespace:"):  # refused as evaluate and submit refuse it: unstable in the loop
            for m in g.machs:
                law = make_controller(c, wing, m, PROTOCOL)
                check_stabilising(law, wing, m, PROTOCOL.design_margin, PROTOCOL.observation_kwargs(law.observation))
    return g
