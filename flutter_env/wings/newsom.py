"""The default wing, ``newsom``: a representative high-aspect-ratio cantilever wind-tunnel
wing after the paper (Newsom, active flutter suppression by optimal control).

We do not have the paper's structural data.  This wing is built and calibrated by the
project to the paper's published facts: five natural modes from 5.92 Hz to 59.30 Hz (modes
1 and 2 primary bending and torsion, coalescing at flutter), 119 doublet-lattice boxes of
which 8 model one 20 %-chord outboard trailing-edge control surface, and the open-loop
flutter points at Mach 0.9 and 0.7 (root locus 5.003 / 6.368 kPa at 70.0 / 72.5 rad/s;
frequency-domain 4.908 / 6.512 kPa).  The calibration is ``scripts/calibrate_newsom.py``,
which reproduces the parameters below; assumptions:

* Planform: 30° leading-edge sweep, aspect ratio 10, taper 0.5 (chosen, not published).
* Tunnel gas: air at 216.65 K (the ISA tropopause temperature), speed of sound
  295.07 m/s, so that Mach fixes the airspeed (the paper's match point) and density sets q̄.
* Beam: a swept elastic axis at a constant chord fraction whose stiffness, mass and
  inertia scale with powers of the local chord; rigid chords normal to the axis.
* Aerodynamic tables: the paper's k = 0, 0.2 … 1.0 plus low-k points, because the flutter
  reduced frequency (about 0.06) lies below the paper's first non-zero k; the one-lag fit
  weights the rows by exp(-k / 0.2), the k range of the five modes at the match points.

What it reaches (measured, ``flutter-bench describe --wing newsom``): modes 5.921 to
59.305 Hz; root-locus flutter 4.985 kPa at 67.01 rad/s (Mach 0.9) and 6.383 kPa at
74.95 rad/s (Mach 0.7); p-k 4.948 and 6.492 kPa.  Both flutter frequencies miss the 3 %
target (-4.3 %, +3.4 %): no wing of this family found by the calibration gives the paper's
small rise of flutter frequency from Mach 0.9 to 0.7.  The best wing reached puts the
centre of mass ahead of the elastic axis and a large radius of gyration (ballasted model).
"""

from __future__ import annotations

import math

from flutter_env.wings.beam_wing import BeamWing

#: speed of sound of air at 216.65 K: sqrt(1.4 * 287.05 * 216.65)
SPEED_OF_SOUND = math.sqrt(1.4 * 287.05287 * 216.65)

NEWSOM_K = (0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.14, 0.2, 0.4, 0.6, 0.8, 1.0)

NEWSOM = BeamWing(
    name="newsom",
    description=("representative high-aspect-ratio cantilever wind-tunnel wing, calibrated by the project "
                 "to the paper's published modes, mesh and flutter points (not the paper's structural data)"),
    semispan=2.27, root_chord=0.6053, tip_chord=0.3027, le_sweep=math.radians(30.0),
    ea_fraction=0.44546947146965205, cg_fraction=0.3000000000340529,
    EI_root=8990.683423040418, GJ_root=2123.7553194250822, mass_root=3.2146445717846053,
    gyration=0.44999972936635235, EI_exp=3.999997133891575, GJ_exp=3.13015088131154, mass_exp=2.0,
    hinge_fraction=0.8, cs_span_start=9.0 / 17.0 - 1e-9, cs_span_end=1.0,
    n_span=17, n_chord=7, n_chord_surface=1, n_elements=30, n_modes=5,
    speed_of_sound=SPEED_OF_SOUND, mach_numbers=(0.7, 0.9), k_values=NEWSOM_K,
    b_ref=0.0, sweep_mode="density", aero="dlm", fit_k_scale=0.2,
)

#: Calibration targets the shipped wing does not reach within 3 %, with the value it gives
#: (measured by ``scripts/calibrate_newsom.py``; the tests hold the wing to these values).
#: The root-locus flutter frequency rises from Mach 0.9 to 0.7 by a factor
#: 1.119 on this wing against the paper's 72.5/70.0 = 1.036; the fit
#: splits the miss between the two Mach numbers.
NEWSOM_UNREACHED: dict = {(0.9, "omega"): 67.0099, (0.7, "omega"): 74.9513}
