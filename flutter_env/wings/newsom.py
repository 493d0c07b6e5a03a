"""The default wing, ``newsom``: the paper's cantilever high-aspect-ratio wind-tunnel wing
(Newsom, active flutter suppression by optimal control), reconstructed by the project.

We do not have the paper's structural data.  This wing is built and calibrated by the
project to every number the paper publishes: the natural modes (5 modes, 5.92 to 59.30 Hz),
the root-locus flutter points at Mach 0.9 and 0.7, every open-loop eigenvalue at the design
point (Table 1), the partial-state law's flutter-mode damping (Table 3) and the rms control
activity of its two Q = 0 laws.  What it reaches and misses is the residual table on its
card (``flutter-bench describe``, computed by :mod:`flutter_env.aeroelastic.calibration`); the
calibration is ``scripts/calibrate_newsom.py``.  Choices, each with its reason:

* **Tunnel gas: Freon-12** (the heavy gas of transonic dynamics tunnels of the paper's era),
  speed of sound a = √(γ R T) = 152.9 m/s (γ = 1.14, R = 68.77 J/(kg K), T = 298 K).  The
  paper: "velocity is fixed by the speed of sound in the wind tunnel".  At a given Mach
  and q̄ the airspeed is half that in air, so the gust angle w_g/U per m/s and the
  aerodynamic damping ρU = 2q̄/U are twice as large: the paper's violent flutter (Table 1,
  ζ = -0.19) and large rms δ per m/s need them.
* **One lag root for both Mach numbers**, β = k_F at Mach 0.9 (``lag_mach=0.9``): the
  paper's Table 1 lag roots scale with the airspeed between Mach 0.9 and 0.7 (-57 → -45
  1/s, ratio 0.78 = 0.7/0.9), which one reduced β at both Mach numbers gives and a β per
  Mach number (lag pole at each one's flutter frequency) does not.
* **Planform**: 30° leading-edge sweep, aspect ratio 10, taper 0.5, semispan 2.27 m
  (chosen, not published).
* **Control surface**: 20 % chord (published), 2 spanwise × 4 chordwise boxes (8, as
  published) on one strip of 15 equal strips split in two, outboard (η 0.600-0.667).  A
  surface this small gives the paper's control activity (rms δ ∝ 1/effectiveness for a Q = 0
  law: the wing's former 8 × 1 surface over the outer 47 % of the span needs 1/50 of the
  paper's δ); its span station barely matters (strips 9 to 12 of 16 move rms δ by 5 %).  The
  split strip and the 4 aft boxes on the surface alone keep every box's aspect ratio ≤ 4
  (largest 3.70).  Mesh: 14 strips × 7 boxes + 2 strips × 10 boxes = 118 boxes (the paper:
  119), 6 boxes ahead of the hinge line everywhere, one aft of it off the surface.
* **Beam**: a swept elastic axis at a constant chord fraction whose stiffness, mass and
  inertia scale with powers of the local chord; rigid chords normal to the axis.  Fitted:
  root stiffnesses and their exponents, mass and its exponent, elastic axis, centre of mass
  and radius of gyration (values and residuals: the card).
* **Aerodynamic tables**: the paper's k = 0, 0.2 … 1.0 plus low-k points below the
  paper's first non-zero k; the one-lag fit weights the rows by exp(-k / 0.2), the k range
  of the five modes at the match points.

The wing before this reconstruction stays available as ``newsom-air`` (tunnel air at
216.65 K, a = 295.07 m/s; 8 × 1 surface boxes on the outer 8 of 17 strips; a β per Mach
number): it meets the flutter dynamic pressures (-0.4 %, +0.2 %) but its flutter is half as
violent and its control activity about 1/50 of the paper's.
"""

from __future__ import annotations

import math

from flutter_env.wings.beam_wing import BeamWing

#: speed of sound of air at 216.65 K: sqrt(1.4 * 287.05 * 216.65)
AIR_SPEED_OF_SOUND = math.sqrt(1.4 * 287.05287 * 216.65)
#: Freon-12 (CCl2F2, M = 120.91 g/mol): sqrt(1.14 * 8.31446/0.12091 * 298.15)
FREON12_SPEED_OF_SOUND = math.sqrt(1.14 * 8.31446 / 0.12091 * 298.15)

NEWSOM_K = (0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.14, 0.2, 0.4, 0.6, 0.8, 1.0)


def split_strip_stations(n_strips: int, split: int, parts: int = 2) -> tuple[float, ...]:
    """Strip edges (fractions of the semispan) of ``n_strips`` equal strips with strip
    ``split`` (0-based) divided into ``parts`` equal strips."""
    edges: list[float] = []
    for j in range(n_strips):
        edges += [(j + p / parts) / n_strips for p in range(parts)] if j == split else [j / n_strips]
    return tuple(edges + [1.0])


N_STRIPS = 15  # equal strips before the surface strip is split
SURFACE_STRIP = 9  # of 15: η 0.6-0.6667

NEWSOM_AIR = BeamWing(
    name="newsom-air",
    description=("the earlier reconstruction of the paper's wing in tunnel air: meets the paper's modes and "
                 "flutter dynamic pressures, not its eigenvalues or control activity (not the paper's data)"),
    semispan=2.27, root_chord=0.6053, tip_chord=0.3027, le_sweep=math.radians(30.0),
    ea_fraction=0.44546947146965205, cg_fraction=0.3000000000340529,
    EI_root=8990.683423040418, GJ_root=2123.7553194250822, mass_root=3.2146445717846053,
    gyration=0.44999972936635235, EI_exp=3.999997133891575, GJ_exp=3.13015088131154, mass_exp=2.0,
    hinge_fraction=0.8, cs_span_start=9.0 / 17.0 - 1e-9, cs_span_end=1.0,
    n_span=17, n_chord=7, n_chord_surface=1, n_elements=30, n_modes=5,
    speed_of_sound=AIR_SPEED_OF_SOUND, mach_numbers=(0.7, 0.9), k_values=NEWSOM_K,
    b_ref=0.0, sweep_mode="density", aero="dlm", fit_k_scale=0.2, paper_targets=True,
)

NEWSOM = BeamWing(
    name="newsom",
    description=("the paper's cantilever wind-tunnel wing in Freon-12, reconstructed by the project to the "
                 "paper's modes, flutter points, Table 1 and 3 eigenvalues and control activity "
                 "(not the paper's structural data)"),
    semispan=2.27, root_chord=0.6053, tip_chord=0.3027, le_sweep=math.radians(30.0),
    ea_fraction=0.3247233539138689, cg_fraction=0.4785913489887666,
    EI_root=42688.6851284228, GJ_root=7646.298838500767, mass_root=5.271513850373273,
    gyration=0.4242612579896508, EI_exp=3.8615414548024285, GJ_exp=3.8772564779206546, mass_exp=0.0,
    hinge_fraction=0.8, cs_span_start=SURFACE_STRIP / N_STRIPS, cs_span_end=(SURFACE_STRIP + 1) / N_STRIPS,
    n_span=N_STRIPS + 1, n_chord=10, n_chord_surface=4, n_chord_aft=1,
    span_stations=split_strip_stations(N_STRIPS, SURFACE_STRIP), n_elements=30, n_modes=5,
    speed_of_sound=FREON12_SPEED_OF_SOUND, mach_numbers=(0.7, 0.9), k_values=NEWSOM_K,
    b_ref=0.0, sweep_mode="density", aero="dlm", fit_k_scale=0.2, lag_mach=0.9, paper_targets=True,
)

#: Targets of :mod:`flutter_env.aeroelastic.calibration` that ``newsom`` misses, with the value it
#: gives (measured by ``scripts/calibrate_newsom.py``; the tests hold the wing to them).
#: The flutter frequency is the main miss: it rises from Mach 0.9 to 0.7 by 1.25 on this
#: wing against the paper's 72.5/70.0 = 1.036 (the earlier air wing: 1.12), and the fit
#: splits the miss between the two Mach numbers; the Mach 0.7 flutter is a little milder
#: than the paper's (ζ -0.226 against -0.261), which the partial-state damping follows.
NEWSOM_MISSES: dict[str, float] = {
    "M0.9 flutter ω": 60.99253,
    "M0.9 Table 1 real root 5": -48.95083,
    "M0.7 flutter ω": 76.0826,
    "M0.7 Table 1 flutter root ζ": -0.22575,
    "M0.7 Table 1 root 2 ζ": 0.56779,
    "M0.7 Table 1 flutter root Re λ": 17.62475,
    "M0.7 Table 1 real root 5": -41.00781,
    "M0.7 Table 3 partial-state flutter-mode ζ": 0.20225,
}
